"""
Lean-steer test driver: the simplest closed loop around ``sim_node`` (or the real bike).

It is the built-in test input of the smoke demo and a bring-up tool for hardware: it reads
only the sensor topics (``imu/data``, ``joint_states``), steers into the lean with
:func:`moto_control.balance.lean_steer_rate`, and holds a wheel speed for ``speed`` [m/s]. It
is not one of the paper's controllers (that is ``controller_node``).

Each ``moto/command`` answers one sensor sample: once an IMU sample and a joint-state sample
with the same stamp have arrived, it publishes the command with that stamp, which is what
``sim_node`` in lockstep mode waits for. Topic names are relative (``-r __ns:=/bike1`` moves
the node with its bike). QoS: lossless (reliable KEEP_ALL, :mod:`moto_sim_node.qos`); a reader
of ``moto/command`` that stops taking cannot stop the node
(:class:`~moto_sim_node.publish_guard.PublishGuard`): the failure is reported as a WARN
``lean_steer_node: publish`` status on ``diagnostics``, at once and then every second while it
lasts.

Parameters: ``speed`` [m/s], ``wheel_radius`` [m], ``k_phi`` [1/s], ``k_phidot`` [1],
``k_steer`` [1/s].
"""

from dataclasses import dataclass
import sys

from diagnostic_msgs.msg import DiagnosticArray
from moto_control.balance import lean_steer_rate, LeanSteerGains
from moto_dynamics import frames
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from .node_main import run_node
from .publish_guard import PublishGuard
from .qos import COMMAND_QOS, DIAGNOSTICS_QOS, SENSOR_QOS

__all__ = ['LeanSteerConfig', 'LeanSteerNode', 'main']


@dataclass(frozen=True)
class LeanSteerConfig:
    """Configuration copied once from the node parameters."""

    speed: float
    wheel_radius: float
    gains: LeanSteerGains


def _float_param(node: Node, name: str, default: float, unit: str, lo: float, hi: float):
    desc = ParameterDescriptor(
        description=f'{name} [{unit}]',
        floating_point_range=[FloatingPointRange(from_value=lo, to_value=hi, step=0.0)])
    return node.declare_parameter(name, default, desc).value


class LeanSteerNode(Node):
    """Answer each sensor sample with a lean-steer steering rate and a constant wheel speed."""

    def __init__(self, **kwargs):
        """Declare parameters, copy them into :class:`LeanSteerConfig`, wire topics."""
        super().__init__('lean_steer_node', **kwargs)
        self.cfg = LeanSteerConfig(
            speed=_float_param(self, 'speed', 6.0, 'm/s', 0.0, 30.0),
            wheel_radius=_float_param(self, 'wheel_radius', 0.3, 'm', 0.05, 1.0),
            gains=LeanSteerGains(
                k_phi=_float_param(self, 'k_phi', 10.0, '1/s', 0.0, 100.0),
                k_phidot=_float_param(self, 'k_phidot', 2.0, '1', 0.0, 100.0),
                k_steer=_float_param(self, 'k_steer', 2.0, '1/s', 0.0, 100.0)))
        self._imu = None
        self._joints = None
        self._answered = None
        self.create_subscription(Imu, 'imu/data', self._on_imu, SENSOR_QOS)
        self.create_subscription(JointState, 'joint_states', self._on_joints, SENSOR_QOS)
        # odometry is not used by the law, but it is part of the sensor set the sim serves
        self.create_subscription(Odometry, 'odom', lambda _msg: None, SENSOR_QOS)
        self._pub = self.create_publisher(JointState, 'moto/command', COMMAND_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', DIAGNOSTICS_QOS)
        self._guard = PublishGuard(self)

    def _on_imu(self, msg: Imu) -> None:
        self._imu = msg
        self._answer()

    def _on_joints(self, msg: JointState) -> None:
        self._joints = msg
        self._answer()

    def _answer(self) -> None:
        imu, js = self._imu, self._joints
        if imu is None or js is None:
            return
        stamp = (imu.header.stamp.sec, imu.header.stamp.nanosec)
        if stamp != (js.header.stamp.sec, js.header.stamp.nanosec) or stamp == self._answered:
            return
        q = imu.orientation
        roll, _ = frames.quaternion_to_roll_yaw((q.x, q.y, q.z, q.w))
        try:
            steer_ros = js.position[list(js.name).index('steering')]
        except (ValueError, IndexError):
            self.get_logger().warn('joint_states has no steering position', once=True)
            return
        phi = frames.roll_from_ros(roll)
        # body x rate is the roll rate up to yaw_rate * pitch terms (pitch is zero)
        phi_dot = frames.roll_from_ros(imu.angular_velocity.x)
        u_sae = [lean_steer_rate(phi, phi_dot, frames.steer_from_ros(steer_ros), self.cfg.gains),
                 self.cfg.speed / self.cfg.wheel_radius, self.cfg.speed / self.cfg.wheel_radius]
        cmd = frames.command_from_sae(u_sae)
        out = JointState()
        out.header.stamp = imu.header.stamp
        out.name = ['steering', 'front_wheel', 'rear_wheel']
        out.velocity = [float(v) for v in cmd]
        self._guard.publish(self._pub, out)
        self._answered = stamp
        self._guard.report(self._pub_diag, 'lean_steer_node: publish',
                           self.get_clock().now().nanoseconds, 1_000_000_000)


def main(args=None) -> int:
    """Run the node until interrupted; exit 1 after one ``cannot start`` line (run_node)."""
    return run_node(LeanSteerNode, 'lean_steer_node', args)


if __name__ == '__main__':
    sys.exit(main())
