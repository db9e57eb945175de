"""
Pytest set-up shared by every test module.

DDS isolation: other engineers and CI run DDS tests on this machine at the same time. Unless
``ROS_DOMAIN_ID`` is already set, this picks a random domain in 1..200 at import time, before
any test creates a ROS context, and keeps discovery on this host
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``). Subprocesses started by tests inherit both.

Shared helpers are the package ``test/helpers`` (:mod:`helpers.ros`, :mod:`helpers.bags`, ...),
never another test module: this directory goes on ``sys.path`` here, whatever pytest's import
mode, so a test module imports them as ``from helpers.ros import start_tool``.
"""

import os
from pathlib import Path
import random
import sys

_TEST_DIR = str(Path(__file__).resolve().parent)
if _TEST_DIR not in sys.path:
    sys.path.insert(0, _TEST_DIR)

if 'ROS_DOMAIN_ID' not in os.environ:
    os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(1, 200))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
