"""
ros2_control_bridge and joint_state_broadcaster compatibility.

- The bridge process turns ``/moto/command`` into the ``std_msgs/Float64MultiArray`` of
  ``steering_controller/commands`` and ``wheel_velocity_controller/commands``: position
  interface (the steer rate integrated from the measured angle of ``/joint_states``, clamped
  to ``steer_limit``), velocity interface (the rate as it is), wheels in ``wheel_joints``
  order with 0 for a wheel the command does not name; a bad command is dropped; after
  ``command_timeout`` the steering is held and the wheel speeds ramp down.
- ``controller_node``'s reading of ``/joint_states`` accepts what ``joint_state_broadcaster``
  publishes: every joint with position, velocity and effort, in its own order, with joints
  of its own; the reading is the same as from the contract's message.
"""

import math

from helpers.ros import RosNode, stamp, start_tool, stop_group, wait_for
from moto_sim_node.controller_node import _reading
from nav_msgs.msg import Odometry
import pytest
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

TIMEOUT = 30.0


class _Rig:
    """A test node: publishes commands and joint states, collects the two outputs."""

    def __init__(self, name):
        self.ros = RosNode(name)
        node = self.ros.node
        self.steer, self.wheels = [], []
        self.subs = [
            node.create_subscription(Float64MultiArray, '/steering_controller/commands',
                                     lambda m: self.steer.append(list(m.data)),
                                     QoSProfile(depth=100)),
            node.create_subscription(Float64MultiArray, '/wheel_velocity_controller/commands',
                                     lambda m: self.wheels.append(list(m.data)),
                                     QoSProfile(depth=100))]
        self.cmd = node.create_publisher(JointState, '/moto/command', 10)
        self.js = node.create_publisher(JointState, '/joint_states', 10)

    def command(self, names, velocity):
        self.cmd.publish(JointState(name=list(names), velocity=[float(x) for x in velocity]))

    def until_answered(self, names, velocity, joints=None):
        """Send the command (and joint states) until an output comes (best effort may drop)."""
        n = len(self.wheels)

        def sent():
            if joints is not None:
                self.js.publish(joints)
            self.command(names, velocity)
            return wait_for(lambda: len(self.wheels) > n, 0.2)
        assert wait_for(sent, TIMEOUT)

    def wait_matched(self):
        assert wait_for(lambda: self.cmd.get_subscription_count() > 0
                        and self.js.get_subscription_count() > 0
                        and all(s.get_publisher_count() > 0 for s in self.subs), TIMEOUT)


@pytest.fixture
def bridge(tmp_path, request):
    args = getattr(request, 'param', [])
    proc = start_tool('ros2_control_bridge', '--ros-args', *args, log=tmp_path / 'bridge.log',
                      new_session=True)
    rig = _Rig('bridge_rig')
    try:
        rig.wait_matched()
        yield rig, proc, tmp_path / 'bridge.log'
    finally:
        rig.ros.close()
        stop_group(proc)


@pytest.mark.parametrize('bridge', [['-p', 'steer_limit:=0.3', '-p', 'command_timeout:=0.3',
                                     '-p', 'wheel_decel:=20.0']], indirect=True)
def test_position_interface_integrates_and_clamps_then_times_out(bridge):
    """Angle from the measured 0.1 rad, +0.5 rad/s; clamp at 0.3; timeout ramps wheels down."""
    rig, proc, log = bridge
    js = JointState(name=['rear_wheel', 'steering', 'front_wheel'], position=[0.0, 0.1, 0.0],
                    velocity=[0.0, 0.0, 0.0])
    # zero rate until one gets through: the angle starts at the measured 0.1 and stays there
    rig.until_answered(['steering', 'rear_wheel'], [0.0, 30.0], joints=js)
    assert rig.steer[-1] == pytest.approx([0.1]), log.read_text()
    assert rig.wheels[-1] == pytest.approx([30.0])
    n0 = len(rig.steer)
    for _ in range(20):
        wait_for(lambda: False, 0.05)
        rig.command(['rear_wheel', 'steering'], [30.0, 0.5])
    assert wait_for(lambda: len(rig.steer) >= n0 + 15, TIMEOUT)
    angles = [s[0] for s in rig.steer[n0 - 1:]]
    assert all(b >= a for a, b in zip(angles, angles[1:]))
    assert angles[-1] == pytest.approx(0.3)                     # clamped to steer_limit
    assert 0.1 < angles[2] < 0.2                                # ~0.5 rad/s x 50 ms steps
    assert angles[1] - angles[0] == pytest.approx(0.025, abs=0.02)
    n = len(rig.steer)
    rig.command(['steering', 'rear_wheel'], [math.nan, 30.0])   # dropped
    # no command for > 0.3 s: steering held, wheels ramp down at 20 rad/s^2
    assert wait_for(lambda: len(rig.wheels) > n + 5 and rig.wheels[-1][0] < 29.0, TIMEOUT)
    assert all(s == pytest.approx([0.3]) for s in rig.steer[n:])
    assert proc.poll() is None


@pytest.mark.parametrize('bridge', [['-p', 'steering_interface:=velocity', '-p',
                                     "wheel_joints:=['front_wheel','rear_wheel']"]],
                         indirect=True)
def test_velocity_interface_passes_the_rate_and_orders_the_wheels(bridge):
    """JointGroupVelocityController: rate as is; a passive front (not named) gets 0."""
    rig, _proc, log = bridge
    rig.until_answered(['rear_wheel', 'steering', 'front_wheel'], [31.0, -0.25, 29.0])
    assert rig.steer[-1] == pytest.approx([-0.25]), log.read_text()
    assert rig.wheels[-1] == pytest.approx([29.0, 31.0])
    rig.until_answered(['steering', 'rear_wheel'], [0.125, 32.0])
    assert rig.steer[-1] == pytest.approx([0.125])
    assert rig.wheels[-1] == pytest.approx([0.0, 32.0])


def _sensors():
    imu = Imu()
    imu.orientation.w = 1.0
    imu.header.stamp = stamp(10**9)
    odom = Odometry()
    odom.pose.pose.orientation.w = 1.0
    odom.twist.twist.linear.x = 3.0
    return imu, odom


def test_joint_state_broadcaster_message_reads_as_the_contracts():
    """Broadcaster order, an extra joint, effort values: the same SensorReading."""
    imu, odom = _sensors()
    contract = JointState(name=['steering', 'front_wheel', 'rear_wheel'],
                          position=[0.05, 1.0, 2.0], velocity=[0.2, 10.0, 11.0])
    jsb = JointState(name=['rear_wheel', 'suspension_fork', 'front_wheel', 'steering'],
                     position=[2.0, 0.01, 1.0, 0.05], velocity=[11.0, 0.0, 10.0, 0.2],
                     effort=[3.0, 0.0, 0.0, 0.4])
    assert _reading(imu, odom, jsb) == _reading(imu, odom, contract)
