"""
ros2_control_bridge: ``moto/command`` to ros2_control's forward command controllers.

For a bike whose actuators run under ros2_control: the contract's command
(sensor_msgs/JointState, ``velocity`` = steer rate and wheel-speed commands [rad/s], matched by
name) becomes the ``std_msgs/Float64MultiArray`` that ``forward_command_controller`` and its
specialisations read on ``<controller>/commands``:

- ``steering_controller/commands``: one value, the steering joint's command. With
  ``steering_interface: position`` (a ``forward_command_controller/ForwardCommandController``
  with ``interface_name: position``, or ``position_controllers/JointGroupPositionController``)
  it is an angle [rad]: the steer-rate command integrated over the time between commands,
  starting from the measured angle on ``joint_states`` (until one has come, nothing is
  forwarded), and clamped to ``+-steer_limit``. With ``steering_interface: velocity``
  (``velocity_controllers/JointGroupVelocityController``) it is the steer rate [rad/s] as
  it is.
- ``wheel_velocity_controller/commands``: the wheel speeds [rad/s] of ``wheel_joints``, in
  that order (the order of the controller's ``joints`` parameter), for a
  ``velocity_controllers/JointGroupVelocityController``. The pocket bike drives only
  ``rear_wheel``; a wheel that the command does not name (a passive front) gets 0.

Remap both to the names of your controllers (``-r steering_controller/commands:=
/steer_position_controller/commands``). A command that is not valid (unknown or repeated
names, lengths that disagree, NaN) is dropped and counted. ``forward_command_controller``
has no timeout of its own and holds the last command forever: after ``command_timeout`` of
wall time without a command this node holds the steering (the last angle; steer rate 0) and
ramps the wheel speeds down at ``wheel_decel``, and says so in ``diagnostics``.

``joint_states`` from ``joint_state_broadcaster`` is what ``controller_node`` reads already:
it matches joints by name, so the broadcaster's order, extra joints and its ``effort`` array
change nothing (``test/test_ros2_control_bridge.py`` feeds it one); the broadcaster must
expose the ``position`` and ``velocity`` state interfaces of ``steering`` and both wheels.

QoS: the command subscription keeps the newest command (best effort, depth 1: matches the
controller's reliable publisher); the two outputs are reliable KEEP_LAST 10, the QoS of
``forward_command_controller``'s subscription (``rclcpp::SystemDefaultsQoS``).
"""

import math
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from .errors import StartupError
from .msgs.contract import (TOPIC_COMMAND, TOPIC_DIAGNOSTICS, TOPIC_JOINT_STATES, TOPIC_STEERING,
                            TOPIC_WHEELS)
from .runtime.declare import declare_table
from .runtime.parameters import BRIDGE_PARAMETERS, STEERING_INTERFACES
from .runtime.publish_guard import PublishGuard
from .runtime.qos import COMMAND_NEWEST_QOS, DIAGNOSTICS_QOS, SENSOR_BEST_EFFORT_QOS
from .runtime.start import refuse_undeclared, run_node

__all__ = ['NODE_NAME', 'Ros2ControlBridge', 'main']

NODE_NAME = 'ros2_control_bridge'
INTERFACES = STEERING_INTERFACES
WHEELS = ('front_wheel', 'rear_wheel')
#: forward_command_controller subscribes with rclcpp::SystemDefaultsQoS (reliable, depth 10)
CONTROLLER_COMMAND_QOS = QoSProfile(depth=10)
_NS = 1_000_000_000
_OK, _WARN, _ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


class Ros2ControlBridge(Node):
    """Turn ``moto/command`` into the ``commands`` of two ros2_control command controllers."""

    #: the parameters it declares (``declare_table``; ``--help`` lists them)
    PARAMETERS = BRIDGE_PARAMETERS

    def __init__(self, **kwargs):
        """Declare the parameters (BRIDGE_PARAMETERS) and wire the topics."""
        super().__init__(NODE_NAME, **kwargs)
        try:
            self._setup()
        except BaseException:
            self.destroy_node()
            raise

    def _setup(self) -> None:
        v = declare_table(self, self.PARAMETERS)     # steering_interface: one of INTERFACES
        refuse_undeclared(self)
        wheels = list(v['wheel_joints'])
        if not wheels or any(w not in WHEELS for w in wheels) or len(set(wheels)) < len(wheels):
            raise StartupError('wheel_joints', f'must name front_wheel and/or rear_wheel once '
                                               f'each, got {wheels}')
        self._position = v['steering_interface'] == 'position'
        self._wheels = wheels
        self._steer_limit = v['steer_limit']
        self._timeout_ns = int(v['command_timeout'] * _NS)
        self._decel = v['wheel_decel']
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._guard = PublishGuard(self)
        self._pub_steer = self.create_publisher(Float64MultiArray, TOPIC_STEERING,
                                                CONTROLLER_COMMAND_QOS)
        self._pub_wheels = self.create_publisher(Float64MultiArray, TOPIC_WHEELS,
                                                 CONTROLLER_COMMAND_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS,
                                               DIAGNOSTICS_QOS)
        self.create_subscription(JointState, TOPIC_COMMAND, self._on_command, COMMAND_NEWEST_QOS)
        self.create_subscription(JointState, TOPIC_JOINT_STATES, self._on_joints,
                                 SENSOR_BEST_EFFORT_QOS)
        self._measured_steer = None     # last steering position on joint_states [rad]
        self._angle = None              # integrated steering position command [rad]
        self._last_ns = None            # wall time of the last good command [ns]
        self._wheel_cmd = [0.0] * len(wheels)
        self._timed_out = False
        self._counts = {'commands': 0, 'rejected': 0, 'timeouts': 0}
        self._problem = ''
        self.create_timer(max(v['command_timeout'] / 4.0, 0.005), self._on_timer,
                          clock=self._wall)
        self.create_timer(1.0, self._publish_diag, clock=self._wall)
        self.get_logger().info(
            f'{self.resolve_topic_name(TOPIC_COMMAND)} -> '
            f'{self.resolve_topic_name(TOPIC_STEERING)} ({v["steering_interface"]}), '
            f'{self.resolve_topic_name(TOPIC_WHEELS)} {wheels}')

    def _on_joints(self, msg: JointState) -> None:
        try:
            self._measured_steer = float(msg.position[list(msg.name).index('steering')])
        except (ValueError, IndexError):
            pass

    def _on_command(self, msg: JointState) -> None:
        names, vel = list(msg.name), list(msg.velocity)
        problem = ''
        if len(names) != len(vel):
            problem = f'{len(names)} names but {len(vel)} velocities'
        elif len(set(names)) < len(names) or any(n not in ('steering',) + WHEELS
                                                 for n in names):
            problem = f'unknown or repeated joint names {names}'
        elif 'steering' not in names:
            problem = 'no steering entry'
        elif not all(math.isfinite(x) for x in vel):
            problem = 'a non-finite velocity'
        if problem:
            self._counts['rejected'] += 1
            self._problem = f'command rejected: {problem}'
            self.get_logger().warning(self._problem, throttle_duration_sec=1.0)
            return
        if self._position and self._angle is None and self._measured_steer is None:
            self._problem = ('position interface: no steering angle on joint_states yet; '
                             'nothing forwarded')
            return
        now = self._wall.now().nanoseconds
        cmd = dict(zip(names, vel))
        self._counts['commands'] += 1
        self._timed_out = False
        self._steer(cmd['steering'], now)
        self._wheel_cmd = [float(cmd.get(w, 0.0)) for w in self._wheels]
        self._last_ns = now
        self._publish(cmd['steering'])

    def _steer(self, rate: float, now: int) -> None:
        """Integrate the steer rate into the position command (position interface)."""
        if not self._position:
            return
        if self._angle is None or self._last_ns is None:
            self._angle = self._measured_steer
            return
        dt = min((now - self._last_ns) / _NS, self._timeout_ns / _NS)
        lim = self._steer_limit
        self._angle = min(max(self._angle + rate * dt, -lim), lim)

    def _publish(self, steer_rate: float) -> None:
        steer = self._angle if self._position else steer_rate
        self._guard.publish(self._pub_steer, Float64MultiArray(data=[float(steer)]))
        self._guard.publish(self._pub_wheels, Float64MultiArray(data=list(self._wheel_cmd)))

    def _on_timer(self) -> None:
        """After ``command_timeout`` without a command: hold the steering, ramp wheels down."""
        if self._last_ns is None:
            return
        now = self._wall.now().nanoseconds
        if now - self._last_ns <= self._timeout_ns:
            return
        if not self._timed_out:
            self._timed_out = True
            self._counts['timeouts'] += 1
            self._t_ramp = now
            self.get_logger().warning('no command for the timeout: steering held, wheels '
                                      'ramping down')
        dt = (now - self._t_ramp) / _NS
        self._t_ramp = now
        drop = self._decel * dt
        self._wheel_cmd = [max(w - drop, 0.0) if w >= 0 else min(w + drop, 0.0)
                           for w in self._wheel_cmd]
        self._publish(0.0)

    def _publish_diag(self) -> None:
        st = DiagnosticStatus(name=f'{NODE_NAME}: command', hardware_id='moto')
        if self._timed_out:
            st.level, st.message = _ERROR, ('command timeout: steering held, wheel speeds '
                                            'ramping down')
        elif self._last_ns is None:
            st.level, st.message = _WARN, 'waiting for the first command'
        elif self._problem:
            st.level, st.message = _WARN, self._problem
        else:
            st.level, st.message = _OK, 'forwarding'
        self._problem = ''
        for lv, m in self._guard.conditions():
            st.level = max(st.level, lv)
            st.message += '; ' + m
        st.values = [KeyValue(key=k, value=str(n)) for k, n in self._counts.items()]
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._guard.reported()
        self._guard.publish(self._pub_diag, msg)


def main(args=None) -> int:
    """Run the bridge until interrupted; exit 1 after one ``cannot start`` line."""
    return run_node(Ros2ControlBridge, NODE_NAME, args)


if __name__ == '__main__':
    sys.exit(main())
