"""
QoS by role (docs/qos.md): best-effort drivers heard, stalled readers harmless.

- ``controller_node sync:=latest`` (the hardware mode) gets its sensors from publishers with
  ``rclpy.qos.qos_profile_sensor_data`` (best effort, as most drivers) and commands.
- A reliable KEEP_ALL reader that never takes (a subscription in a node that is never
  spun, in a process of its own) on ``moto/command`` while a lockstep-like feeder drives
  ``controller_node sync:=exact`` through :data:`N_STALL` commands; and on every output of
  ``sim_node mode:=lockstep`` while an answering node drives :data:`N_STALL` samples. Fast
  DDS makes ``publish()`` raise ``RCLError: cannot publish data`` once the writer's history
  and the stalled reader's are both full; the node stays up, goes on delivering to the reader
  that keeps up (every message), and reports the topic in ``/diagnostics``.

The failure is the real one, over real DDS, only sooner: the node under test and the stalled
reader run with a Fast DDS XML profile (:func:`stall_profile_env`) that caps the default data
writer's and data reader's resource limits at :data:`STALL_HISTORY` samples, so ``publish()``
fails at about ``2 * STALL_HISTORY + 1`` messages instead of 10 001 (Fast DDS's defaults:
5000 in the writer's history plus 5000 in the reader's).

The node under test and the stalled reader are subprocesses in their own process groups
(killed as groups at the end); test/conftest.py puts the module on its own ROS domain.
"""

from contextlib import contextmanager
import os
from pathlib import Path
import subprocess
import sys
import threading
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from helpers.controller import sample_set
from helpers.ros import ros_context, spinning, start_node as _start, stop_group, wait_until
from moto_sim_node.controller_node import ControllerNode
from moto_sim_node.runtime import qos
from nav_msgs.msg import Odometry
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

#: the processes it starts run against the wall clock (conftest: realtime)
pytestmark = pytest.mark.realtime

REPO = Path(__file__).resolve().parent.parent
NS = 1_000_000_000
PERIOD_NS = 10_000_000
#: resource limits (max_samples, max_samples_per_instance, allocated_samples) of the default
#: Fast DDS data writer and data reader in the processes of the stalled-reader tests. A
#: reliable KEEP_ALL writer keeps what its reliable KEEP_ALL reader has not acknowledged, and a
#: reader that never takes acknowledges until its own history is full: ``publish()`` fails
#: at the ``2 * STALL_HISTORY + 1``-th message (measured: 401 with 200; 10 001 with Fast DDS's
#: defaults of 5000 each, which took these tests 1-2.5 minutes on this loaded machine)
STALL_HISTORY = 200
#: messages driven past the stalled reader: the failure at about 401, then 299 more to show
#: the node going on (and the guard's KEEP_LAST replacement carrying every message to the
#: reader that keeps up). 1000 took 6-8 s (controller) and 15-22 s (lockstep sim, up to 28 s
#: with start-up) on this loaded machine; the margin covers a stalled reader that matches a
#: few messages late
N_STALL = 700
#: longest wall time a stalled-reader test may take to drive :data:`N_STALL` messages [s]; the
#: slowest runs need about a tenth of it
STALL_DEADLINE = 90.0
SIM_OUTPUTS = ((Imu, 'imu/data'), (Odometry, 'odom'), (JointState, 'joint_states'),
               (Odometry, 'ground_truth/odom'), (JointState, 'ground_truth/state'),
               (Clock, '/clock'))


def _stamp_ns(stamp) -> int:
    return stamp.sec * NS + stamp.nanosec


def _env(extra=None):
    env = dict(os.environ, PYTHONUNBUFFERED='1', **(extra or {}))
    env['PYTHONPATH'] = os.pathsep.join([str(REPO)] + [
        p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p])
    return env


_kill_group = stop_group


_STALL_PROFILE = f"""<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="stall_test_writer" is_default_profile="true">
      <topic>
        <resourceLimitsQos>
          <max_samples>{STALL_HISTORY}</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>{STALL_HISTORY}</max_samples_per_instance>
          <allocated_samples>{STALL_HISTORY}</allocated_samples>
        </resourceLimitsQos>
      </topic>
    </data_writer>
    <data_reader profile_name="stall_test_reader" is_default_profile="true">
      <topic>
        <resourceLimitsQos>
          <max_samples>{STALL_HISTORY}</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>{STALL_HISTORY}</max_samples_per_instance>
          <allocated_samples>{STALL_HISTORY}</allocated_samples>
        </resourceLimitsQos>
      </topic>
    </data_reader>
  </profiles>
</dds>
"""


def stall_profile_env(tmp_path) -> dict:
    """
    Write the Fast DDS profile of :data:`STALL_HISTORY` samples; return the environment for it.

    Fast DDS 2.14 (Jazzy) reads ``FASTRTPS_DEFAULT_PROFILES_FILE`` once per process, when its
    first participant is made, so only a new process (the node under test, the stalled reader)
    gets it, not this pytest process. rmw_fastrtps takes the default profile's resource limits
    and overrides only what the ROS QoS sets (history kind and depth, reliability, durability).
    ``RMW_FASTRTPS_USE_QOS_FROM_XML`` is pinned to 0, the default of every real run (with 1
    the failure came at the 201st message; not looked into). ``FASTDDS_DEFAULT_PROFILES_FILE``
    is the name Fast DDS 3 reads (2.14 ignores it).

    :param tmp_path: the test's directory for the XML file
    """
    path = tmp_path / 'stall_profile.xml'
    path.write_text(_STALL_PROFILE)
    return {'FASTRTPS_DEFAULT_PROFILES_FILE': str(path),
            'FASTDDS_DEFAULT_PROFILES_FILE': str(path),
            'RMW_FASTRTPS_USE_QOS_FROM_XML': '0'}


_STALLED_READER = """
import importlib, sys, time
import rclpy
from rclpy.node import Node
from moto_sim_node.runtime import qos

ready, topics = sys.argv[1], sys.argv[2:]
rclpy.init()
node = Node('stalled_reader')
for arg in topics:
    module, name, topic = arg.split(':')
    typ = getattr(importlib.import_module(module), name)
    node.create_subscription(typ, topic, lambda _m: None, qos.SENSOR_QOS)
end = time.monotonic() + 60.0
while time.monotonic() < end and not all(
        node.count_publishers(a.split(':')[2]) for a in topics):
    time.sleep(0.01)
time.sleep(0.5)                 # let the readers match the writers, not just see them
open(ready, 'w').close()
sys.stdin.read()                # never spun: nothing is ever taken; ends with the test
"""


@contextmanager
def stalled_reader(tmp_path, topics, env):
    """
    Run a process whose node (never spun) has a reliable KEEP_ALL subscription on each topic.

    The block starts once every topic has a publisher and the readers had 0.5 s to match it.

    :param topics: ``(message type, topic name)`` pairs
    :param env: extra environment (:func:`stall_profile_env`)
    """
    ready = tmp_path / 'stalled_reader.ready'
    args = [sys.executable, '-c', _STALLED_READER, str(ready)] + [
        f'{typ.__module__}:{typ.__name__}:{topic}' for typ, topic in topics]
    log = tmp_path / 'stalled_reader.log'
    proc = subprocess.Popen(args, cwd=REPO, env=_env(env), stdin=subprocess.PIPE,
                            stdout=log.open('w'), stderr=subprocess.STDOUT,
                            start_new_session=True)
    try:
        wait_until(lambda: ready.exists() or proc.poll() is not None, 90.0,
                   'the stalled reader to see the publishers')
        assert proc.poll() is None, log.read_text()[-3000:]
        yield proc
    finally:
        _kill_group(proc)


class _Diagnostics:
    """Collects DiagnosticStatus messages of one node (by status-name prefix)."""

    def __init__(self, node, prefix):
        self.prefix = prefix
        self.lock = threading.Lock()
        self.statuses = []
        node.create_subscription(DiagnosticArray, 'diagnostics', self._cb, qos.DIAGNOSTICS_QOS)

    def _cb(self, msg):
        with self.lock:
            self.statuses += [s for s in msg.status if s.name.startswith(self.prefix)]

    def warned(self, topic):
        """Return the WARN statuses that name ``topic`` in their message."""
        with self.lock:
            return [s for s in self.statuses
                    if s.level == DiagnosticStatus.WARN and topic in s.message]


# ---------------------------------------------------------------------------- profiles

def test_profiles_by_role():
    """Lossless runs are reliable KEEP_ALL; realtime ones KEEP_LAST, sensors best effort."""
    from rclpy.qos import HistoryPolicy as H, ReliabilityPolicy as R
    for pick in (qos.sensor_publisher, qos.sensor_subscription, qos.command_publisher,
                 qos.command_subscription, qos.stream_publisher):
        p = pick(True)
        assert (p.history, p.reliability) == (H.KEEP_ALL, R.RELIABLE), pick
        assert pick(False).history == H.KEEP_LAST, pick
    # a realtime consumer matches best-effort and reliable producers
    assert qos.sensor_subscription(False).reliability == R.BEST_EFFORT
    assert qos.command_subscription(False).reliability == R.BEST_EFFORT
    # drained at each take, the newest good command holds (sim_node; a flood cannot overwrite it)
    assert qos.command_subscription(False).depth == qos.COMMAND_DRAIN_DEPTH
    # a realtime producer serves reliable and best-effort consumers
    for p in (qos.sensor_publisher(False), qos.command_publisher(False),
              qos.stream_publisher(False)):
        assert p.reliability == R.RELIABLE and p.depth <= qos.STREAM_DEPTH


# ---------------------------------------------------------------------------- best effort

def test_best_effort_drivers_get_commands_from_sync_latest():
    """Fake drivers with qos_profile_sensor_data (best effort): sync latest commands them."""
    with ros_context() as ctx:
        ctrl = ControllerNode(context=ctx, parameter_overrides=[   # Table 1 bike, eq. (68)
            Parameter('params_file', value='table1_racing'), Parameter('reference', value='eq68'),
            Parameter('sync', value='latest'), Parameter('stale_timeout', value=5.0),
            Parameter('auto_arm', value=True), Parameter('engage_speed', value=0.0)])
        drivers = Node('fake_drivers', context=ctx)
        pubs = [drivers.create_publisher(t, n, qos_profile_sensor_data)
                for t, n in ((Imu, 'imu/data'), (Odometry, 'odom'),
                             (JointState, 'joint_states'))]
        got = []
        drivers.create_subscription(JointState, 'moto/command', got.append,
                                    qos_profile_sensor_data)      # a best-effort motor driver
        with spinning(ctx, ctrl, drivers):
            wait_until(lambda: all(p.get_subscription_count() >= 1 for p in pubs), 10.0,
                       'the controller to match the best-effort drivers')
            t0 = time.monotonic()
            k = 0
            while len(got) < 50 and time.monotonic() - t0 < 10.0:
                for pub, msg in zip(pubs, sample_set(k)):
                    pub.publish(msg)
                k += 1
                time.sleep(0.01)
            assert len(got) >= 50, f'{len(got)} commands in {time.monotonic() - t0:.1f} s'
            assert all(len(c.velocity) == 3 for c in got)


# ---------------------------------------------------------------------------- stalled readers

class _Feeder(Node):
    """Drives controller_node sync exact: sample sets ahead by a window, counts commands."""

    WINDOW = 16

    def __init__(self, context):
        super().__init__('feeder', context=context)
        self.pubs = [self.create_publisher(t, n, qos.SENSOR_QOS)
                     for t, n in ((Imu, 'imu/data'), (Odometry, 'odom'),
                                  (JointState, 'joint_states'))]
        self.received = 0
        self.last_stamp = -1
        self.sent = 0
        self.nan = None
        self.cv = threading.Condition()
        self.create_subscription(JointState, 'moto/command', self._on_cmd, qos.COMMAND_QOS)

    def _on_cmd(self, msg):
        with self.cv:
            self.received += 1
            self.last_stamp = _stamp_ns(msg.header.stamp)
            self.cv.notify_all()

    def run(self, n, timeout):
        """Send ``n`` sets, at most WINDOW unanswered; return when all are answered."""
        end = time.monotonic() + timeout
        while self.sent < n and time.monotonic() < end:
            with self.cv:
                self.cv.wait_for(lambda: self.sent - self.received < self.WINDOW, 2.0)
            for pub, msg in zip(self.pubs, sample_set(self.sent, nan=self.nan)):
                pub.publish(msg)
            self.sent += 1
        with self.cv:
            self.cv.wait_for(lambda: self.received >= n, max(end - time.monotonic(), 0.1))


def test_controller_survives_a_stalled_keep_all_reader_of_its_commands(tmp_path):
    """
    N_STALL commands past a KEEP_ALL reader that never takes: all reach the live reader.

    With :data:`STALL_HISTORY` 200 the command writer fails at about the 401st command; the
    WARN naming ``/moto/command`` shows that the failure did happen.
    """
    env = stall_profile_env(tmp_path)
    proc = _start('controller_node', {'params_file': 'table1_racing', 'reference': 'eq68',
                                      'sync': 'exact', 'stale_timeout': 60.0,
                                      'diagnostics_period': 0.5, 'auto_arm': 'true',
                                      'engage_speed': 0.0}, tmp_path / 'ctrl.log',
                  env=env)
    try:
        with ros_context() as ctx, \
                stalled_reader(tmp_path, [(JointState, 'moto/command')], env):
            feeder = _Feeder(ctx)
            diag = _Diagnostics(feeder, 'controller_node')
            with spinning(ctx, feeder):
                wait_until(lambda: all(p.get_subscription_count() >= 1 for p in feeder.pubs)
                           and feeder.count_publishers('moto/command') >= 1
                           and feeder.count_subscribers('moto/command') >= 2, 30.0,
                           'controller_node and the stalled reader')
                time.sleep(0.5)         # let the feeder match the command writer
                t0 = time.monotonic()
                feeder.run(N_STALL, STALL_DEADLINE)
                wall = time.monotonic() - t0
                wait_until(lambda: diag.warned('/moto/command'), 5.0,
                           'a WARN naming /moto/command (did publish() fail at all?)')
                alive = proc.poll() is None
        print(f'controller: {feeder.received} commands in {wall:.1f} s past a stalled reader')
        assert alive, (tmp_path / 'ctrl.log').read_text()[-3000:]
        assert feeder.received >= N_STALL, (feeder.received, feeder.sent)
        assert feeder.last_stamp == (N_STALL - 1) * PERIOD_NS
        msg = diag.warned('/moto/command')[-1].message
        assert 'a reader does not take' in msg and 'KEEP_LAST' in msg, msg
        assert 'publishing /moto/command failed' in (tmp_path / 'ctrl.log').read_text()
    finally:
        _kill_group(proc)


class _Answerer(Node):
    """Answers each sim sample (IMU stamp) with a command; counts samples."""

    def __init__(self, context):
        super().__init__('answerer', context=context)
        self.samples = 0
        self.last_stamp = -1
        self.pub = self.create_publisher(JointState, 'moto/command', qos.COMMAND_QOS)
        self.cmd = JointState(name=['steering', 'front_wheel', 'rear_wheel'],
                              velocity=[0.0, 20.0, 20.0])
        self.create_subscription(Imu, 'imu/data', self._on_imu, qos.SENSOR_QOS)
        for typ, topic in SIM_OUTPUTS[1:3]:
            self.create_subscription(typ, topic, lambda _m: None, qos.SENSOR_QOS)

    def _on_imu(self, msg):
        self.samples += 1
        self.last_stamp = _stamp_ns(msg.header.stamp)
        self.cmd.header.stamp = Time(sec=msg.header.stamp.sec, nanosec=msg.header.stamp.nanosec)
        self.pub.publish(self.cmd)


def test_sim_node_survives_a_stalled_keep_all_reader_of_its_outputs(tmp_path):
    """
    Lockstep sim, N_STALL samples, a KEEP_ALL reader of every output that never takes.

    The stalled reader is up before the answerer, so the lockstep sim (which waits for two
    subscribers of its outputs) starts with it matched; every output writer fails at about
    the 401st sample, and the WARNs name each of them.

    ``lockstep_wall_timeout`` is 30 s, not 2: here a sample or command now and then arrives
    only after 2-2.3 s (a reliable repair, we think; in 5 of 8 runs here, 250-550 samples
    after the fallback), and the sim's re-publication of the pending sample after 2 s would show as
    a repeated stamp. The check is that nothing is lost or repeated by the guard, not the
    re-publication (test_sim_node tests that).
    """
    env = stall_profile_env(tmp_path)
    proc = _start('sim_node', {'params_file': 'table1_racing', 'mode': 'lockstep',
                               'lockstep_min_subscribers': 2,
                               'lockstep_wall_timeout': 30.0, 'v0': 6.0,
                               'diagnostics_period': 1.0}, tmp_path / 'sim.log', env=env)
    try:
        with ros_context() as ctx, stalled_reader(tmp_path, SIM_OUTPUTS, env):
            ans = _Answerer(ctx)
            diag = _Diagnostics(ans, 'sim_node: publish')
            t0 = time.monotonic()
            with spinning(ctx, ans):
                end = time.monotonic() + STALL_DEADLINE
                while ans.samples < N_STALL and time.monotonic() < end and proc.poll() is None:
                    time.sleep(0.05)
                wall = time.monotonic() - t0
                wait_until(lambda: diag.warned('imu/data'), 5.0,
                           'a WARN naming /imu/data (did publish() fail at all?)')
                alive = proc.poll() is None
        print(f'sim_node: {ans.samples} samples in {wall:.1f} s past a stalled reader')
        assert alive, (tmp_path / 'sim.log').read_text()[-3000:]
        assert ans.samples >= N_STALL
        assert ans.last_stamp == (ans.samples - 1) * PERIOD_NS     # none lost, none repeated
        warned = ' '.join(s.message for s in diag.warned('/'))
        for topic in ('/imu/data', '/odom', '/joint_states', '/ground_truth/odom'):
            assert f'publishing {topic} failed' in warned, warned
    finally:
        _kill_group(proc)


if __name__ == '__main__':        # pragma: no cover
    sys.exit(pytest.main([__file__, '-q', '-s']))
