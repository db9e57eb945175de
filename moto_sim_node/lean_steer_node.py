"""
Lean-steer test driver: the simplest closed loop around a plant (sim, emulator or the bike).

A bring-up tool: it reads only the sensor topics (``imu/data``, ``joint_states``), steers into
the lean with :func:`moto_control.balance.lean_steer_rate`, and holds a wheel speed for
``speed`` [m/s]. It is not one of the paper's controllers (that is ``controller_node``), and it
has no arming: it drives as soon as it has samples, so on the bike run it only with the
wheels off the ground or someone holding the bike.

Synchronisation (``sync``), as ``controller_node``'s:

- ``exact`` (the default; ``sim_node`` in lockstep): each ``moto/command`` answers one sensor
  sample. Once an IMU sample and a joint-state sample with the same stamp have arrived, it
  publishes the command with that stamp, which is what the lockstep sim waits for. QoS:
  lossless (reliable KEEP_ALL subscriptions and command).
- ``latest`` (hardware drivers, ``driver_emulator``, ``sim_node`` in realtime): a timer on the
  node clock at ``rate_hz`` steps with the newest sample of each topic, whatever their rates;
  the command carries the IMU stamp. A step is skipped while no IMU sample newer than the last
  one answered has arrived, or while either topic has been silent for more than
  ``stale_timeout`` (node clock): then no command goes out, and the motor driver's own
  watchdog stops the bike. QoS: best-effort sensor subscriptions (they match best-effort and
  reliable drivers, REP 2003) and a reliable KEEP_LAST command (:mod:`moto_sim_node.runtime.qos`).

Topic names are relative (``-r __ns:=/bike1`` moves the node with its bike). A reader of
``moto/command`` that stops taking cannot stop the node
(:class:`~moto_sim_node.runtime.publish_guard.PublishGuard`): the failure is reported as a WARN
``lean_steer_node: publish`` status on ``diagnostics``, at once and then every second while it
lasts.

Parameters: ``speed`` [m/s], ``wheel_radius`` [m], ``k_phi`` [1/s], ``k_phidot`` [1],
``k_steer`` [1/s], ``sync`` (``exact`` | ``latest``), ``rate_hz`` [Hz] and ``stale_timeout``
[s] (``latest`` only).
"""

from dataclasses import dataclass
import sys

from diagnostic_msgs.msg import DiagnosticArray
from moto_control.balance import lean_steer_rate, LeanSteerGains
from moto_dynamics import frames
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from .msgs.contract import (TOPIC_COMMAND, TOPIC_DIAGNOSTICS, TOPIC_IMU, TOPIC_JOINT_STATES,
                            TOPIC_ODOM)
from .runtime.declare import declare_table
from .runtime.parameters import LEAN_STEER_PARAMETERS, SYNCS
from .runtime.publish_guard import PublishGuard
from .runtime.qos import command_publisher, DIAGNOSTICS_QOS, sensor_subscription
from .runtime.start import run_node

__all__ = ['LeanSteerConfig', 'LeanSteerNode', 'main', 'SYNCS']

NODE_NAME = 'lean_steer_node'
_NS = 1_000_000_000


@dataclass(frozen=True)
class LeanSteerConfig:
    """Configuration copied once from the node parameters."""

    speed: float
    wheel_radius: float
    gains: LeanSteerGains
    sync: str
    rate_hz: float
    stale_timeout: float


def _stamp(msg) -> tuple:
    return msg.header.stamp.sec, msg.header.stamp.nanosec


class LeanSteerNode(Node):
    """Steer into the lean at a constant wheel speed, per sample (exact) or on a timer."""

    #: the parameters it declares (``declare_table``; ``--help`` lists them)
    PARAMETERS = LEAN_STEER_PARAMETERS

    def __init__(self, **kwargs):
        """Declare parameters, copy them into :class:`LeanSteerConfig`, wire topics."""
        super().__init__(NODE_NAME, **kwargs)
        try:
            self._setup()
        except BaseException:
            self.destroy_node()
            raise

    def _setup(self) -> None:
        v = declare_table(self, self.PARAMETERS)     # sync: one of SYNCS
        sync = v['sync']
        self.cfg = LeanSteerConfig(
            speed=v['speed'], wheel_radius=v['wheel_radius'],
            gains=LeanSteerGains(k_phi=v['k_phi'], k_phidot=v['k_phidot'], k_steer=v['k_steer']),
            sync=sync, rate_hz=v['rate_hz'], stale_timeout=v['stale_timeout'])
        lossless = sync == 'exact'
        self._imu = None
        self._joints = None
        self._arrived = [0, 0]          # node clock at the last IMU / joint-state arrival [ns]
        self._answered = None           # stamp of the last IMU sample answered
        self._stale = False
        qos = sensor_subscription(lossless)
        self.create_subscription(Imu, TOPIC_IMU, self._on_imu, qos)
        self.create_subscription(JointState, TOPIC_JOINT_STATES, self._on_joints, qos)
        # odometry is not used by the law, but it is part of the sensor set the sim serves
        self.create_subscription(Odometry, TOPIC_ODOM, lambda _msg: None, qos)
        self._pub = self.create_publisher(JointState, TOPIC_COMMAND, command_publisher(lossless))
        self._pub_diag = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS,
                                               DIAGNOSTICS_QOS)
        self._guard = PublishGuard(self)
        if not lossless:
            self.create_timer(1.0 / self.cfg.rate_hz, self._on_timer)   # the node's clock

    def _now(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_imu(self, msg: Imu) -> None:
        self._imu = msg
        self._arrived[0] = self._now()
        if self.cfg.sync == 'exact':
            self._answer_exact()

    def _on_joints(self, msg: JointState) -> None:
        self._joints = msg
        self._arrived[1] = self._now()
        if self.cfg.sync == 'exact':
            self._answer_exact()

    def _answer_exact(self) -> None:
        imu, js = self._imu, self._joints
        if imu is None or js is None:
            return
        stamp = _stamp(imu)
        if stamp != _stamp(js) or stamp == self._answered:
            return
        self._command(imu, js)

    def _on_timer(self) -> None:
        imu, js = self._imu, self._joints
        if imu is None or js is None or _stamp(imu) == self._answered:
            return
        now = self._now()
        silent = [name for name, t in zip((TOPIC_IMU, TOPIC_JOINT_STATES), self._arrived)
                  if now - t > self.cfg.stale_timeout * _NS]
        if silent:
            if not self._stale:
                self.get_logger().warn(f"{', '.join(silent)} silent for more than "
                                       f'{self.cfg.stale_timeout:g} s: no command')
            self._stale = True
            return
        if self._stale:
            self.get_logger().info('sensors back: commanding again')
            self._stale = False
        self._command(imu, js)

    def _command(self, imu: Imu, js: JointState) -> None:
        """Publish the lean-steer command answering ``imu`` (its stamp)."""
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
        wheel = self.cfg.speed / self.cfg.wheel_radius
        u_sae = [lean_steer_rate(phi, phi_dot, frames.steer_from_ros(steer_ros), self.cfg.gains),
                 wheel, wheel]
        cmd = frames.command_from_sae(u_sae)
        out = JointState()
        out.header.stamp = imu.header.stamp
        out.name = ['steering', 'front_wheel', 'rear_wheel']
        out.velocity = [float(v) for v in cmd]
        self._guard.publish(self._pub, out)
        self._answered = _stamp(imu)
        self._guard.report(self._pub_diag, f'{NODE_NAME}: publish', self._now(), _NS)


def main(args=None) -> int:
    """Run the node until interrupted; exit 1 after one ``cannot start`` line (run_node)."""
    return run_node(LeanSteerNode, NODE_NAME, args)


if __name__ == '__main__':
    sys.exit(main())
