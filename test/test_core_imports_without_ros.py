"""
The ROS-free cores import with every ROS module blocked.

``moto_dynamics`` and ``moto_control`` must run on a machine without ROS (a plain virtualenv,
a notebook, the bike's offline tools). A fresh interpreter gets a meta-path finder that refuses
rclpy, the rcl/rmw/rosidl layers, ament_index and every message package, then imports every
module of both packages (found with ``pkgutil.walk_packages``).
"""

import os
from pathlib import Path
import subprocess
import sys
import textwrap

REPO = Path(__file__).resolve().parent.parent
CORE_PACKAGES = ('moto_dynamics', 'moto_control')
# Modules named explicitly so that a packaging slip (e.g. a module that walk_packages cannot
# see) still fails here.
REQUIRED_MODULES = (
    'moto_dynamics', 'moto_dynamics.lagrangian.model', 'moto_dynamics.params',
    'moto_dynamics.lagrangian.tyre', 'moto_dynamics.multibody.model', 'moto_dynamics.simulator',
    'moto_control',
)

_CHILD = textwrap.dedent(r"""
    import importlib
    import importlib.abc
    import pkgutil
    import sys

    BLOCKED_PREFIXES = ('rclpy', 'rcl_', 'rcutils', 'rmw', 'rosidl', 'rpyutils', 'ament_',
                        'launch', 'tf2', 'message_filters', 'ros2', 'rosgraph')
    BLOCKED_SUFFIXES = ('_msgs', '_srvs', '_interfaces', '_actions')
    attempts = []


    def is_blocked(fullname):
        top = fullname.split('.')[0]
        return top.startswith(BLOCKED_PREFIXES) or top.endswith(BLOCKED_SUFFIXES)


    class BlockRos(importlib.abc.MetaPathFinder):
        def find_spec(self, fullname, path=None, target=None):
            if is_blocked(fullname):
                attempts.append(fullname)
                raise ImportError(f'{fullname} is blocked: the core must not need ROS')
            return None


    sys.meta_path.insert(0, BlockRos())
    for name in [m for m in sys.modules if is_blocked(m)]:
        del sys.modules[name]

    # The blocker itself works.
    for probe in ('rclpy', 'rclpy.node', 'sensor_msgs.msg', 'rosidl_runtime_py',
                  'ament_index_python'):
        try:
            importlib.import_module(probe)
        except ImportError:
            pass
        else:
            raise SystemExit(f'blocker failed: {probe} imported')
    del attempts[:]

    required, packages = sys.argv[1].split(','), sys.argv[2].split(',')
    names = list(required)
    for pkg_name in packages:
        pkg = importlib.import_module(pkg_name)
        names += [m.name for m in pkgutil.walk_packages(pkg.__path__, pkg_name + '.')]
    failures = []
    imported = []
    for name in dict.fromkeys(names):
        try:
            importlib.import_module(name)
        except Exception as exc:  # noqa: B902 - report every failure, not only the first
            failures.append(f'{name}: {type(exc).__name__}: {exc}')
        else:
            imported.append(name)
    leaked = sorted(m for m in sys.modules if is_blocked(m))
    print('imported:', ' '.join(imported))
    if attempts:
        print('ROS imports attempted:', ' '.join(sorted(set(attempts))))
    for line in failures:
        print('FAILED', line)
    if leaked:
        print('ROS modules loaded:', ' '.join(leaked))
    sys.exit(1 if failures or leaked else 0)
""")


def test_cores_import_with_ros_blocked(tmp_path):
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(('AMENT_', 'COLCON_', 'ROS_', 'RMW_', 'PYTHON'))}
    env['PYTHONPATH'] = str(REPO)
    result = subprocess.run(
        [sys.executable, '-c', _CHILD, ','.join(REQUIRED_MODULES), ','.join(CORE_PACKAGES)],
        cwd=str(tmp_path), env=env, capture_output=True, text=True, timeout=240)
    print(result.stdout)
    print(result.stderr)
    assert result.returncode == 0, result.stdout + result.stderr
    imported = result.stdout.splitlines()[0].split()[1:]
    for name in REQUIRED_MODULES:
        assert name in imported
