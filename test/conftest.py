"""
Pytest set-up shared by every test module.

DDS isolation: each test runs on its own ``ROS_DOMAIN_ID``, set in the environment before
its fixtures are made, with discovery kept on this host
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) and Fast DDS's participants re-announcing
themselves every 0.25 s (:mod:`moto_sim_node.runtime.dds`, as the demo's); subprocesses
started by a test inherit all three.
The domains come from 1..200, split into one disjoint range per pytest-xdist worker
(``make test`` runs ``-n 2``), taken in turn from a random start: two tests that run at the
same time never share a domain, and other runs on the machine rarely meet this one. A module
whose module-scoped fixtures start ROS processes that its tests talk to is marked
``pytestmark = pytest.mark.ros_domain('module')``: its tests share one domain; such a fixture
that runs two graphs at once puts the second on ``spare_ros_domain``.

Priority: a test marked ``realtime`` (its processes run against the wall clock: the driver
emulator, realtime sims, deadlines) runs at nice ``REALTIME_NICE``, and so does every process
it starts, where the user may lower the nice value (root or ``CAP_SYS_NICE``); the other
tests run at the nice value the suite started with. The other worker's CPU-bound tests then
do not starve a realtime ride, as the other processes of a bike's computer do not starve its
controller (docs/realtime.md).

Shared helpers are the package ``test/helpers`` (:mod:`helpers.ros`, :mod:`helpers.bags`, ...),
never another test module: this directory goes on ``sys.path`` here, whatever pytest's import
mode, so a test module imports them as ``from helpers.ros import start_tool``.
"""

import os
from pathlib import Path
import random
import sys

from moto_sim_node.runtime.dds import local_discovery_env
import pytest

_TEST_DIR = str(Path(__file__).resolve().parent)
if _TEST_DIR not in sys.path:
    sys.path.insert(0, _TEST_DIR)

DOMAINS = range(1, 201)             #: the ROS domains tests use (manual runs: 201..232)
REALTIME_NICE = -10                 #: nice value of a ``realtime`` test and its processes
_BASE_NICE = os.getpriority(os.PRIO_PROCESS, 0)


def _worker_domains():
    """Return this worker's share of :data:`DOMAINS` (all of it without xdist)."""
    worker = os.environ.get('PYTEST_XDIST_WORKER', '')
    count = int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1') or 1)
    index = int(worker[2:]) if worker.startswith('gw') and worker[2:].isdigit() else 0
    size = len(DOMAINS) // max(count, 1)
    return DOMAINS[index * size:(index + 1) * size] if count > 1 else DOMAINS


class _DomainPool:
    """Hand out this worker's domains in turn, one per test (or per marked module)."""

    def __init__(self):
        self.domains = _worker_domains()
        self.next = random.SystemRandom().randrange(len(self.domains))
        self.key = None

    def take(self, key) -> str:
        if key != self.key:
            self.key = key
            self.next = (self.next + 1) % len(self.domains)
        return str(self.domains[self.next])

    def spare(self) -> str:
        """Return the domain handed out next: unused by this worker until the next test."""
        return str(self.domains[(self.next + 1) % len(self.domains)])


_POOL = _DomainPool()
os.environ['ROS_DOMAIN_ID'] = _POOL.take(None)     # for anything made at collection time
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
local_discovery_env()           # Fast DDS re-announcing every 0.25 s, not 3 s


def pytest_configure(config):
    """Register the markers of this suite."""
    config.addinivalue_line(
        'markers', "ros_domain(scope): 'module' makes a module's tests share one ROS domain")
    config.addinivalue_line(
        'markers', 'realtime: runs against the wall clock; runs at a raised priority')


def _set_nice(value: int) -> None:
    """Set this thread's nice value (inherited by the processes it starts) where allowed."""
    try:
        if os.getpriority(os.PRIO_PROCESS, 0) != value:
            os.setpriority(os.PRIO_PROCESS, 0, value)
    except PermissionError:         # not root, no CAP_SYS_NICE: as the suite started
        pass


@pytest.fixture(scope='module')
def spare_ros_domain():
    """
    Return a second domain for a module fixture that runs two graphs at the same time.

    It is the domain this worker hands out next, so the fixture must have stopped every
    process on it before it returns (before the next test starts).
    """
    return _POOL.spare()


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    """Give the test its ROS domain and its priority before any of its fixtures is made."""
    marker = item.get_closest_marker('ros_domain')
    scope = marker.args[0] if marker is not None and marker.args else 'test'
    key = item.module.__name__ if scope == 'module' else item.nodeid
    os.environ['ROS_DOMAIN_ID'] = _POOL.take(key)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    realtime = item.get_closest_marker('realtime') is not None
    _set_nice(min(REALTIME_NICE, _BASE_NICE) if realtime else _BASE_NICE)
