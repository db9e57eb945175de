"""
driver_emulator: what the bike's drivers publish, and controller_node sync:=latest on it.

One emulator process (pocket bike; sensor latency 20 ms so that it can be measured) and one
``controller_node`` (the ``pocket_figure8`` scenario's controller, ``sync: latest``, wall
clock), each in a process group of its own; a probe node in the test:

- each sensor at its own rate (IMU 200 Hz, encoders 50 Hz, odometry 20 Hz; loose bounds: the
  machine is shared), best effort (the publishers' QoS), stamped with the wall clock and
  arriving at least the latency after the stamp; no ``/clock`` in the graph;
- the loop closes: the emulator applies the controller's commands (the bike leaves its
  stand), and its diagnostics give the sensor-to-command age;
- the motor watchdog: with the controller stopped, the emulator says it holds and brakes.
"""

import statistics
import time

from diagnostic_msgs.msg import DiagnosticArray
from helpers.ros import emulator_status, param_args, RosNode, start_tool, stop_group, wait_for
from moto_sim_node.logic.scenario import load_scenario
from nav_msgs.msg import Odometry
import pytest
from rclpy.qos import qos_profile_sensor_data, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState

#: the processes it starts run against the wall clock (conftest: realtime)
pytestmark = pytest.mark.realtime

TIMEOUT = 40.0
LATENCY = 0.02


def test_driver_emulator_rates_qos_clock_and_closed_loop(tmp_path):
    """Rates, best effort, wall stamps with latency, no /clock; loop closes; watchdog."""
    sc = load_scenario('pocket_figure8')
    ctrl = dict(sc.controller_parameters, sync='latest', use_sim_time=False,
                stale_timeout=0.25)
    emu = {k: v for k, v in sc.sim_parameters.items()
           if k in ('params_file', 'x0', 'y0', 'yaw0', 'v0', 'curvature0', 'seed')}
    emu.update(sensor_latency=LATENCY, sensor_jitter=0.002)
    probe = RosNode('emulator_probe')
    arrivals = {'imu/data': [], 'odom': [], 'joint_states': []}
    diags = []

    def on(topic):
        def cb(msg):
            now = time.time_ns()
            arrivals[topic].append((now, msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec))
        return cb

    node = probe.node
    for topic, typ in (('imu/data', Imu), ('odom', Odometry), ('joint_states', JointState)):
        node.create_subscription(typ, '/' + topic, on(topic), qos_profile_sensor_data)
    node.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 100)
    controller = start_tool('controller_node', '--ros-args', *param_args(ctrl),
                            log=tmp_path / 'controller.log', new_session=True)
    emulator = None
    try:
        assert wait_for(lambda: node.count_publishers('/moto/command') > 0, TIMEOUT), \
            (tmp_path / 'controller.log').read_text()
        emulator = start_tool('driver_emulator', '--ros-args', *param_args(emu),
                              log=tmp_path / 'emulator.log', new_session=True)

        def status():
            return emulator_status(diags)

        # the loop closes: commands applied, off the stand
        assert wait_for(lambda: int(status()[1].get('commands_applied', 0)) > 50, TIMEOUT), (
            status(), (tmp_path / 'emulator.log').read_text(),
            (tmp_path / 'controller.log').read_text())
        assert 'on the stand' not in status()[0]
        for v in arrivals.values():
            v.clear()
        t0 = time.monotonic()
        wait_for(lambda: False, 3.0)
        span = time.monotonic() - t0
        rates = {k: len(v) / span for k, v in arrivals.items()}
        assert 100 < rates['imu/data'] < 230, rates
        assert 25 < rates['joint_states'] < 60, rates
        assert 10 < rates['odom'] < 25, rates
        for topic, v in arrivals.items():
            delays = [(a - s) * 1e-9 for a, s in v]
            assert LATENCY <= statistics.median(delays) < 1.0, (topic, statistics.median(delays))
            infos = node.get_publishers_info_by_topic('/' + topic)
            assert infos and all(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
                                 for i in infos), topic
        names = {n for n, _ in node.get_topic_names_and_types()}
        assert '/clock' not in names
        assert '/ground_truth/odom' in names
        age = float(status()[1]['command_age_median [s]'])
        assert LATENCY <= age < 1.0, age
        # the motor watchdog: the controller goes away, the emulator holds and brakes
        stop_group(controller)
        assert wait_for(lambda: 'motor watchdog' in status()[0], TIMEOUT), status()
        assert emulator.poll() is None
    finally:
        probe.close()
        stop_group(controller)
        if emulator is not None:
            stop_group(emulator)


def test_driver_emulator_simulates_ones_own_bike_by_home_path(tmp_path):
    """``params_file:=~/bikes/my.yaml`` is the file under $HOME; a missing one is one line."""
    from moto_dynamics.params import config_dir
    (tmp_path / 'bikes').mkdir()
    text = (config_dir() / 'params' / 'pocket_bike.yaml').read_text()
    (tmp_path / 'bikes' / 'my.yaml').write_text(text.replace('m: 50.0', 'm: 55.0'))
    env = {'HOME': str(tmp_path), 'ROS_LOG_DIR': str(tmp_path / 'ros_log')}
    missing = start_tool('driver_emulator', '--ros-args', '-p',
                         'params_file:=~/bikes/none.yaml', log=tmp_path / 'missing.log',
                         new_session=True, env=env)
    probe = RosNode('emulator_own_bike_probe')
    imu = []
    probe.node.create_subscription(Imu, '/imu/data', imu.append, qos_profile_sensor_data)
    emulator = start_tool('driver_emulator', '--ros-args', '-p', 'params_file:=~/bikes/my.yaml',
                          log=tmp_path / 'emulator.log', new_session=True, env=env)
    try:
        assert missing.wait(timeout=TIMEOUT) == 1
        lines = (tmp_path / 'missing.log').read_text().strip().splitlines()
        assert len(lines) == 1 and lines[0].endswith(
            f"cannot start: parameter 'params_file': {tmp_path}/bikes/none.yaml: parameter "
            'file not found'), lines
        assert wait_for(lambda: len(imu) > 20, TIMEOUT), (tmp_path / 'emulator.log').read_text()
        assert emulator.poll() is None
    finally:
        probe.close()
        stop_group(missing)
        stop_group(emulator)
