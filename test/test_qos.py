"""
QoS by role (issue 9 item 1, docs/qos.md): best-effort drivers heard, stalled readers harmless.

- ``controller_node sync:=latest`` (the hardware mode) gets its sensors from publishers with
  ``rclpy.qos.qos_profile_sensor_data`` (best effort, as most drivers) and commands.
- A reliable KEEP_ALL reader that never takes (a subscription in a context that is never
  spun) on ``moto/command`` while a lockstep-like feeder drives ``controller_node sync:=exact``
  through 10 500 commands (:data:`N_STALL_CTRL` says why not 20 000); and on every output
  of ``sim_node mode:=lockstep`` while an answering node drives 10 500 samples. Fast DDS
  makes ``publish()`` fail after about 10 000 messages to such a reader; the node stays up,
  goes on delivering to the reader that keeps up (every message), and reports the topic in
  ``/diagnostics``.

The node under test is a subprocess in its own process group (killed as a group at the end);
test/conftest.py puts the module on its own ROS domain.
"""

from contextlib import contextmanager
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from moto_sim_node import qos
from moto_sim_node.controller_node import ControllerNode
from nav_msgs.msg import Odometry
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from test_controller_node import sample_set, wait_until

REPO = Path(__file__).resolve().parent.parent
NS = 1_000_000_000
PERIOD_NS = 10_000_000
#: messages driven past the stalled reader: 10 500 commands, 10 500 samples, not 20 000. Fast
#: DDS refuses the 10 001st message to a KEEP_ALL reader that does not take; the 500 after it
#: show the node going on. On these two shared cores under the load of other jobs (load
#: average 7-11) controller_node answers only 150-220 sample sets per second (no faster with a
#: trivial control step: it is the message handling of both processes) and the lockstep sim
#: 130-1000 samples per second, so 20 000 would take 1.5 to 2.5 minutes each; 10 500 take
#: 60-90 s under load, 15-25 s on an idle machine (20 000 samples passed in one run here)
N_STALL = 10_500
N_STALL_CTRL = N_STALL
SIM_OUTPUTS = ((Imu, 'imu/data'), (Odometry, 'odom'), (JointState, 'joint_states'),
               (Odometry, 'ground_truth/odom'), (JointState, 'ground_truth/state'),
               (Clock, '/clock'))


def _stamp_ns(stamp) -> int:
    return stamp.sec * NS + stamp.nanosec


@contextmanager
def ros_context():
    """Yield a fresh initialised context; shut it down afterwards."""
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


@contextmanager
def spinning(ctx, *nodes):
    """Spin ``nodes`` in a thread until the block ends; destroy them afterwards."""
    ex = SingleThreadedExecutor(context=ctx)
    for n in nodes:
        ex.add_node(n)
    thread = threading.Thread(target=ex.spin, daemon=True)
    thread.start()
    try:
        yield
    finally:
        ex.shutdown(timeout_sec=5.0)
        thread.join(5.0)
        for n in nodes:
            n.destroy_node()


def _start(module, params, log, ros_args=()):
    """Start ``python -m moto_sim_node.<module>`` in its own process group."""
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    env['PYTHONPATH'] = os.pathsep.join([str(REPO)] + [
        p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p])
    args = [sys.executable, '-m', f'moto_sim_node.{module}', '--ros-args', *ros_args]
    for k, v in params.items():
        args += ['-p', f'{k}:={v}']
    return subprocess.Popen(args, cwd=REPO, env=env, stdout=log.open('w'),
                            stderr=subprocess.STDOUT, start_new_session=True)


def _kill_group(proc):
    try:
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=10)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        pass
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=10)


def _stalled_reader(ctx, topics):
    """Return a node (never spun) with a reliable KEEP_ALL subscription on each topic."""
    node = Node('stalled_reader', context=ctx)
    for typ, topic in topics:
        node.create_subscription(typ, topic, lambda _m: None, qos.SENSOR_QOS)
    return node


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
    assert qos.command_subscription(False).depth == 1          # the newest command only
    # a realtime producer serves reliable and best-effort consumers
    for p in (qos.sensor_publisher(False), qos.command_publisher(False),
              qos.stream_publisher(False)):
        assert p.reliability == R.RELIABLE and p.depth <= qos.STREAM_DEPTH


# ---------------------------------------------------------------------------- best effort

def test_best_effort_drivers_get_commands_from_sync_latest():
    """Fake drivers with qos_profile_sensor_data (best effort): sync latest commands them."""
    with ros_context() as ctx:
        ctrl = ControllerNode(context=ctx, parameter_overrides=[
            Parameter('sync', value='latest'), Parameter('stale_timeout', value=5.0)])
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
    """10 500 commands with a KEEP_ALL reader that never takes: all reach the live reader."""
    proc = _start('controller_node', {'sync': 'exact', 'stale_timeout': 60.0,
                                      'diagnostics_period': 0.5}, tmp_path / 'ctrl.log')
    try:
        with ros_context() as stalled_ctx, ros_context() as ctx:
            stalled = _stalled_reader(stalled_ctx, [(JointState, 'moto/command')])
            feeder = _Feeder(ctx)
            diag = _Diagnostics(feeder, 'controller_node')
            with spinning(ctx, feeder):
                wait_until(lambda: all(p.get_subscription_count() >= 1 for p in feeder.pubs)
                           and feeder.count_publishers('moto/command') >= 1
                           and stalled.count_publishers('moto/command') >= 1, 30.0,
                           'controller_node')
                time.sleep(0.5)         # let the stalled reader match the command writer
                t0 = time.monotonic()
                feeder.run(N_STALL_CTRL, 120.0)
                wall = time.monotonic() - t0
                wait_until(lambda: diag.warned('/moto/command'), 5.0,
                           'a WARN naming /moto/command')
                alive = proc.poll() is None
            stalled.destroy_node()
        print(f'controller: {feeder.received} commands in {wall:.1f} s past a stalled reader')
        assert alive, (tmp_path / 'ctrl.log').read_text()[-3000:]
        assert feeder.received >= N_STALL_CTRL, (feeder.received, feeder.sent)
        assert feeder.last_stamp == (N_STALL_CTRL - 1) * PERIOD_NS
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
    """Lockstep sim, 10 500 samples, a KEEP_ALL reader of every output that never takes."""
    proc = _start('sim_node', {'mode': 'lockstep', 'lockstep_min_subscribers': 2,
                               'v0': 6.0, 'diagnostics_period': 1.0}, tmp_path / 'sim.log')
    try:
        with ros_context() as stalled_ctx, ros_context() as ctx:
            stalled = _stalled_reader(stalled_ctx, SIM_OUTPUTS)
            ans = _Answerer(ctx)
            diag = _Diagnostics(ans, 'sim_node: publish')
            t0 = time.monotonic()
            with spinning(ctx, ans):
                end = time.monotonic() + 150.0
                while ans.samples < N_STALL and time.monotonic() < end and proc.poll() is None:
                    time.sleep(0.05)
                wall = time.monotonic() - t0
                wait_until(lambda: diag.warned('imu/data'), 5.0, 'a WARN naming /imu/data')
                alive = proc.poll() is None
            stalled.destroy_node()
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
