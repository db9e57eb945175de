"""
lean_steer_node: one answer per stamp (sync exact), or a timer on the newest samples (latest).

- ``exact``, in this process: a command answers an IMU and a joint-state sample with one
  stamp, once, and carries that stamp; a lone IMU sample is not answered (reliable KEEP_ALL).
- ``latest``, in this process: best-effort sensor subscriptions (a best-effort publisher
  matches), commands on the node's timer with the newest IMU stamp while the topics run at
  rates and stamps of their own; no command once they fall silent.
- ``latest`` against ``driver_emulator`` (two processes, each in its own process group): the
  emulator, best effort at its own rates with its latency, applies the node's commands (its
  ``commands_applied`` count grows and the bike leaves its stand).
"""

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from helpers.ros import emulator_status, param_args, RosNode, start_tool, stop_group, wait_for
from moto_sim_node.lean_steer_node import LeanSteerNode
from moto_sim_node.runtime.qos import COMMAND_QOS, SENSOR_QOS
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState

#: the processes it starts run against the wall clock (conftest: realtime)
pytestmark = pytest.mark.realtime

TIMEOUT = 40.0
JOINTS = ['steering', 'front_wheel', 'rear_wheel']


def _imu(sec, nanosec=0, roll_rate=0.0):
    msg = Imu()
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    msg.orientation.w = 1.0
    msg.angular_velocity.x = roll_rate
    return msg


def _joints(sec, nanosec=0, steer=0.0):
    msg = JointState(name=list(JOINTS), position=[steer, 0.0, 0.0], velocity=[0.0] * 3)
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    return msg


def _stamps(commands):
    return [(c.header.stamp.sec, c.header.stamp.nanosec) for c in commands]


def _nodes(ns, params, sensor_qos, command_qos):
    """Start the node under ``ns`` and a probe that publishes its sensors and hears commands."""
    node = RosNode(None, node_class=LeanSteerNode, cli_args=['--ros-args', '-r', f'__ns:={ns}'],
                   parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
    probe = RosNode('lean_steer_probe')
    got = []
    p = probe.node
    pubs = {'imu': p.create_publisher(Imu, f'{ns}/imu/data', sensor_qos),
            'joints': p.create_publisher(JointState, f'{ns}/joint_states', sensor_qos)}
    p.create_subscription(JointState, f'{ns}/moto/command', got.append, command_qos)
    # matched both ways: the probe's sensor writers and the node's command writer (a volatile
    # writer does not send what it wrote before a reader matched)
    assert wait_for(lambda: all(pub.get_subscription_count() > 0 for pub in pubs.values())
                    and node.node._pub.get_subscription_count() > 0, TIMEOUT)
    return node, probe, pubs, got


def test_exact_answers_each_stamp_once():
    """Sync exact: one command per IMU + joint-state pair with one stamp, carrying it."""
    node, probe, pubs, got = _nodes('/ls_exact', {'sync': 'exact', 'speed': 3.0,
                                                  'wheel_radius': 0.3},
                                    SENSOR_QOS, COMMAND_QOS)
    try:
        pubs['imu'].publish(_imu(1, roll_rate=0.1))
        pubs['joints'].publish(_joints(1))
        assert wait_for(lambda: len(got) == 1, TIMEOUT)
        pubs['joints'].publish(_joints(1))            # the same stamp again: no second answer
        pubs['imu'].publish(_imu(2))                  # no joint state with this stamp yet
        wait_for(lambda: len(got) > 1, 1.0)
        assert _stamps(got) == [(1, 0)]
        pubs['joints'].publish(_joints(2))
        assert wait_for(lambda: len(got) == 2, TIMEOUT)
        assert _stamps(got) == [(1, 0), (2, 0)]
        cmd = got[0]
        assert list(cmd.name) == JOINTS
        assert cmd.velocity[1] == cmd.velocity[2] == 10.0     # speed / wheel_radius [rad/s]
        assert cmd.velocity[0] != 0.0                         # steering into the roll rate
    finally:
        probe.close()
        node.close()


def test_latest_steps_on_a_timer_with_the_newest_samples():
    """Sync latest: best-effort subscriptions, the newest IMU stamp, silence stops it."""
    node, probe, pubs, got = _nodes('/ls_latest', {'sync': 'latest', 'rate_hz': 50.0,
                                                   'stale_timeout': 0.2},
                                    qos_profile_sensor_data, 10)
    try:
        # the graph as the probe sees it (discovery may lag the matching)
        infos = wait_for(lambda: probe.node.get_subscriptions_info_by_topic(
            '/ls_latest/imu/data'), TIMEOUT)
        assert infos and all(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
                             for i in infos)
        infos = wait_for(lambda: probe.node.get_publishers_info_by_topic(
            '/ls_latest/moto/command'), TIMEOUT)
        assert infos and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                             for i in infos)
        sent = []
        for k in range(100):          # IMU 100 Hz, encoders 20 Hz, stamps of their own
            stamp = (10, k * 10_000_000)
            pubs['imu'].publish(_imu(*stamp))
            sent.append(stamp)
            if k % 5 == 0:
                pubs['joints'].publish(_joints(10, k * 10_000_000 + 3_000_000))
            wait_for(lambda: False, 0.01)
        assert wait_for(lambda: len(got) > 20, TIMEOUT), len(got)
        stamps = _stamps(got)
        assert set(stamps) <= set(sent)                        # every one an IMU stamp
        assert len(set(stamps)) == len(stamps)                 # each answered once
        assert stamps == sorted(stamps)
        assert len(got) < len(sent)                            # the timer's 50 Hz, not 100
        n = len(got)
        wait_for(lambda: False, 1.0)                           # silent sensors: no command
        assert len(got) <= n + 1
    finally:
        probe.close()
        node.close()


def test_latest_closes_the_loop_with_driver_emulator(tmp_path):
    """Sync latest against the driver emulator: its diagnostics count the commands applied."""
    probe = RosNode('lean_steer_emulator_probe')
    diags = []
    probe.node.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 100)
    steer = start_tool('lean_steer_node', '--ros-args', *param_args(
        {'sync': 'latest', 'rate_hz': 100.0, 'speed': 2.0, 'wheel_radius': 0.141,
         'stale_timeout': 0.25}), log=tmp_path / 'lean_steer.log', new_session=True)
    emulator = None
    try:
        assert wait_for(lambda: probe.node.count_publishers('/moto/command') > 0, TIMEOUT), \
            (tmp_path / 'lean_steer.log').read_text()
        emulator = start_tool('driver_emulator', '--ros-args', *param_args(
            {'params_file': 'pocket_bike', 'v0': 2.0}), log=tmp_path / 'emulator.log',
            new_session=True)

        def status():
            return emulator_status(diags)

        assert wait_for(lambda: int(status()[1].get('commands_applied', 0)) > 100, TIMEOUT), (
            status(), (tmp_path / 'emulator.log').read_text(),
            (tmp_path / 'lean_steer.log').read_text())
        message, values = status()
        assert 'on the stand' not in message, message
        assert int(values['commands_rejected']) == 0, values
        assert 0.0 < float(values['command_age_median [s]']) < 1.0, values
        assert steer.poll() is None and emulator.poll() is None
    finally:
        probe.close()
        stop_group(steer)
        if emulator is not None:
            stop_group(emulator)
    assert 'Traceback' not in (tmp_path / 'lean_steer.log').read_text()
