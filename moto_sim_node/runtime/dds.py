"""
The middleware settings of the runs this package starts on one computer.

:func:`local_discovery_env` points Fast DDS (ROS 2 Jazzy's default middleware) at
``config/fastdds_local_discovery.xml``: participants re-announce themselves every 0.25 s
instead of every 3 s, so processes started together see each other's topics within a
fraction of a second (with Fast DDS's default, 1 start in 4 waited 2.2-2.5 s for one
process's publishers), and reliable writers ask for acknowledgements every 0.1 s instead of
3 s (a bag player waiting for its readers at the end of a bag). The demo, ``rehearse`` and
the test suite use it; the nodes themselves never change the middleware's settings, so
``ros2 run`` keeps the user's.

Nothing changes when the user has set a profile file of their own
(``FASTRTPS_DEFAULT_PROFILES_FILE`` or ``FASTDDS_DEFAULT_PROFILES_FILE``) or another
middleware (``RMW_IMPLEMENTATION`` not ``rmw_fastrtps_*``).
"""

import os
from pathlib import Path
from typing import MutableMapping

__all__ = ['LOCAL_DISCOVERY_PROFILE', 'local_discovery_env']

#: the profile's file name in ``config/``
LOCAL_DISCOVERY_PROFILE = 'fastdds_local_discovery.xml'

_PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def local_discovery_env(env: MutableMapping = os.environ) -> str:
    """
    Set the fast local discovery profile in ``env`` where nothing else is chosen.

    :param env: the environment to change (default: this process's, which the processes it
        starts inherit)
    :return: the profile file set, or '' (the user's profile or middleware is kept, or the
        file is missing)
    """
    if any(env.get(k) for k in _PROFILE_VARIABLES):
        return ''
    rmw = env.get('RMW_IMPLEMENTATION', '')
    if rmw and not rmw.startswith('rmw_fastrtps'):
        return ''
    from moto_dynamics.params import config_dir
    path = Path(config_dir()) / LOCAL_DISCOVERY_PROFILE
    if not path.is_file():
        return ''
    env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(path)
    return str(path)
