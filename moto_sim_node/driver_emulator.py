"""
driver_emulator: the plant as the bike's hardware drivers present it (wall clock, no /clock).

Where ``sim_node`` publishes every sensor at once, stamped with sim time, this node publishes
what the real bike's drivers would: each sensor at its own rate, late, with jitter, sometimes
not at all, best effort, on the wall clock. It runs the same plant and sensor models
(:class:`moto_dynamics.simulator.Simulator`, :mod:`moto_dynamics.sensors`) paced to the wall
clock, so ``controller_node sync:=latest`` closes the loop against it exactly as against the
drivers (``bench/bench_driver_emulator.py`` compares the errors with lockstep's).

Published (relative names, as the contract's; QoS rclpy ``qos_profile_sensor_data``: best
effort, KEEP_LAST 5, what rclcpp drivers use):

- ``imu/data`` at ``imu_rate`` (200 Hz), ``joint_states`` at ``encoder_rate`` (50 Hz),
  ``odom`` at ``odom_rate`` (20 Hz, a GNSS/INS). Each sample is stamped with the wall-clock
  (system) time at which it was taken and is published ``sensor_latency`` + U(0,
  ``sensor_jitter``) later; with probability ``drop_probability`` it is never published.
- ``ground_truth/odom``, ``ground_truth/state`` (as ``sim_node``'s, at ``odom_rate``, not
  delayed; reliable KEEP_LAST 100): for evaluation only, never on a driver topic.
- ``diagnostics``: ``driver_emulator: drivers`` once a second: fallen (ERROR), the motor
  watchdog active (WARN), the counts per sensor (published, dropped), commands (received,
  applied, rejected), ``command_age`` (median, p99, max over the last 1000 commands: the wall
  time from the stamp of the sensor sample a command answers to its arrival here, the sensor
  to command round trip) and pacing overruns.

No ``/clock``, no ``tf``: on the bike the localisation broadcasts ``odom -> base_footprint``
and robot_state_publisher the rest (``launch/hardware.launch.py``).

Subscribed: ``moto/command`` (best effort, depth 1: the newest only, as a motor driver). A
command reaches the motors ``command_latency`` + U(0, ``command_jitter``) after it arrives
(never before an earlier one) and is checked as ``sim_node`` checks it. The motor driver's
own watchdog: no good command for ``motor_timeout`` and it holds the steering and brakes at
``brake_decel`` (the Simulator's failsafe, in plant time = wall time x ``rate_factor``).
Until the first command the bike is held on its stand (the plant does not integrate; the
drivers already publish), so the controller can come up first.
"""

import heapq
import statistics
import sys

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from moto_dynamics.errors import ParameterError
from moto_dynamics.sensors import NoiseConfig
from moto_dynamics.simulator import (COMMAND_NAMES, FailsafeConfig, InitialState, make_plant,
                                     Simulator)
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState

from .errors import StartupError
from .node_main import refuse_undeclared, run_node
from .node_params import declare_table
from .parameters import DRIVER_EMULATOR_PARAMETERS
from .publish_guard import PublishGuard
from .qos import COMMAND_NEWEST_QOS, DIAGNOSTICS_QOS, STREAM_REALTIME_QOS
from .sim_node import (_fill_odometry, _new_odometry, _set_quat, _set_vec, FRAME_BASE_FOOTPRINT,
                       FRAME_BASE_LINK, FRAME_IMU, FRAME_ODOM)

__all__ = ['DriverEmulator', 'main', 'NODE_NAME']

NODE_NAME = 'driver_emulator'
TOPIC_IMU = 'imu/data'
TOPIC_ODOM = 'odom'
TOPIC_JOINT_STATES = 'joint_states'
TOPIC_COMMAND = 'moto/command'
TOPIC_GT_ODOM = 'ground_truth/odom'
TOPIC_GT_STATE = 'ground_truth/state'
TOPIC_DIAGNOSTICS = 'diagnostics'
SENSORS = ('imu', 'encoders', 'odom')
#: pacing timer period [s wall]; the plant advances in its own steps (dt) to catch up
TICK = 0.001
#: longest stall that pacing catches up on; beyond it the pacing is re-based [s wall]
MAX_CATCHUP = 0.5
_NS = 1_000_000_000
_OK, _WARN, _ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


def _every(base_hz: int, rate: float, name: str) -> int:
    """Return how many plant steps lie between two samples of a sensor at ``rate``."""
    n = base_hz / rate
    if abs(n - round(n)) > 1e-9 or round(n) < 1:
        raise StartupError(name, f'{rate:g} Hz is not the plant rate {base_hz} Hz divided by '
                                 'a whole number')
    return int(round(n))


class DriverEmulator(Node):
    """The Simulator behind driver-like topics: own rates, latency, jitter, drops, watchdog."""

    def __init__(self, **kwargs):
        """Declare the parameters (DRIVER_EMULATOR_PARAMETERS), build the plant, wire topics."""
        super().__init__(NODE_NAME, **kwargs)
        try:
            self._setup()
        except BaseException:
            self.destroy_node()
            raise

    def _setup(self) -> None:
        v = declare_table(self, DRIVER_EMULATOR_PARAMETERS)
        refuse_undeclared(self)
        self.v = v
        try:
            plant = make_plant(v['model'], v['params_file'])
        except (ParameterError, ValueError) as exc:
            raise StartupError('params_file' if isinstance(exc, ParameterError) else 'model',
                               str(exc)) from None
        base_hz = int(round(1.0 / plant.params.dt))
        self._every = {'imu': _every(base_hz, v['imu_rate'], 'imu_rate'),
                       'encoders': _every(base_hz, v['encoder_rate'], 'encoder_rate'),
                       'odom': _every(base_hz, v['odom_rate'], 'odom_rate')}
        noise = NoiseConfig(**{f: v[f'noise_{f}'] for f in NoiseConfig.__dataclass_fields__})
        try:
            initial = InitialState(v['x0'], v['y0'], v['yaw0'], v['v0'], 0.0, v['curvature0'])
            self.sim = Simulator(plant, initial, noise, v['seed'], base_hz,
                                 FailsafeConfig(v['motor_timeout'], v['brake_decel']))
        except ValueError as exc:
            raise StartupError('curvature0', str(exc)) from None
        self.sim.sample()           # compiles the plant's outputs now, not in the first tick
        self._rng = np.random.default_rng(v['seed'] + 1)     # jitter and drops
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._system = Clock(clock_type=ClockType.SYSTEM_TIME)
        self._guard = PublishGuard(self)
        self._pub = {
            'imu': self.create_publisher(Imu, TOPIC_IMU, qos_profile_sensor_data),
            'odom': self.create_publisher(Odometry, TOPIC_ODOM, qos_profile_sensor_data),
            'encoders': self.create_publisher(JointState, TOPIC_JOINT_STATES,
                                              qos_profile_sensor_data)}
        self._pub_gt_odom = self.create_publisher(Odometry, TOPIC_GT_ODOM, STREAM_REALTIME_QOS)
        self._pub_gt_state = self.create_publisher(JointState, TOPIC_GT_STATE,
                                                   STREAM_REALTIME_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS,
                                               DIAGNOSTICS_QOS)
        self.create_subscription(JointState, TOPIC_COMMAND, self._on_command,
                                 COMMAND_NEWEST_QOS)
        self._out = []              # heap of (due steady ns, seq, publisher, message)
        self._cmds = []             # FIFO of (due steady ns, names, velocity)
        self._seq = 0
        self._ref = None            # (steady ns, system ns, k) of the pacing reference
        self._period_wall = self.sim.period_ns / v['rate_factor']   # [ns wall per step]
        self._held = True           # on the stand until the first command
        self._ages = []             # command ages [s]
        self._counts = {f'{s}_published': 0 for s in SENSORS}
        self._counts.update({f'{s}_dropped': 0 for s in SENSORS})
        self._counts.update(commands_received=0, commands_applied=0, commands_rejected=0,
                            overruns=0)
        self._last_reason = ''
        self._fallen = False
        self.create_timer(TICK, self._on_tick, clock=self._steady)
        self.create_timer(1.0, self._publish_diag, clock=self._steady)
        self.get_logger().info(
            f"{v['params_file']}: imu {v['imu_rate']:g} Hz, encoders {v['encoder_rate']:g} Hz, "
            f"odom {v['odom_rate']:g} Hz; latency {v['sensor_latency'] * 1e3:g} ms + "
            f"U(0, {v['sensor_jitter'] * 1e3:g}) ms, drops {v['drop_probability']:g}; "
            f"command latency {v['command_latency'] * 1e3:g} ms + U(0, "
            f"{v['command_jitter'] * 1e3:g}) ms; watchdog {v['motor_timeout']:g} s; held "
            'until the first command')

    # ------------------------------------------------------------------ commands
    def _on_command(self, msg: JointState) -> None:
        now = self._steady.now().nanoseconds
        self._counts['commands_received'] += 1
        age = (self._system.now().nanoseconds
               - (msg.header.stamp.sec * _NS + msg.header.stamp.nanosec)) / _NS
        self._ages.append(age)
        if len(self._ages) > 1000:
            del self._ages[:len(self._ages) - 1000]
        v = self.v
        due = now + int((v['command_latency'] + v['command_jitter'] * self._rng.random()) * _NS)
        if self._cmds:
            due = max(due, self._cmds[-1][0])       # a link keeps the order
        self._cmds.append((due, list(msg.name), list(msg.velocity)))

    def _apply_commands(self, until_ns: float) -> None:
        while self._cmds and self._cmds[0][0] <= until_ns:
            _due, names, velocity = self._cmds.pop(0)
            result = self.sim.command(names, velocity)
            if result.accepted:
                self._counts['commands_applied'] += 1
                if self._held:
                    self._held = False
                    self.get_logger().info('first command: the bike leaves its stand')
            else:
                self._counts['commands_rejected'] += 1
                self._last_reason = result.reason

    # ------------------------------------------------------------------ pacing
    def _on_tick(self) -> None:
        now = self._steady.now().nanoseconds
        if self._ref is None:
            self._ref = (now, self._system.now().nanoseconds, self.sim.k)
            self._emit()
        ref_steady, _ref_sys, ref_k = self._ref
        target = ref_k + int((now - ref_steady) / self._period_wall)
        if target - self.sim.k > MAX_CATCHUP * _NS / self._period_wall:
            self._counts['overruns'] += 1
            self._ref = (now, self._system.now().nanoseconds, self.sim.k)
            target = self.sim.k
        while self.sim.k < target:
            self._apply_commands(self._wall_of(self.sim.k))
            if self._held:
                self.sim.skip_period()      # on the stand: time runs, the plant does not
            else:
                self.sim.advance()
            self._emit()
        publish = self._guard.publish
        out = self._out
        while out and out[0][0] <= now:
            _due, _seq, pub, msg = heapq.heappop(out)
            publish(pub, msg)

    def _wall_of(self, k: int) -> float:
        """Return the steady-clock time of plant step ``k`` [ns]."""
        ref_steady, _ref_sys, ref_k = self._ref
        return ref_steady + (k - ref_k) * self._period_wall

    def _emit(self) -> None:
        """Queue the samples due at the current plant step, each with its delay (or drop)."""
        k = self.sim.k
        due = [s for s in SENSORS if k % self._every[s] == 0]
        if not due:
            return
        _ref_steady, ref_sys, ref_k = self._ref
        stamp_ns = int(ref_sys + (k - ref_k) * self._period_wall)
        stamp = self._stamp(stamp_ns)
        wall = self._wall_of(k)
        v = self.v
        for name in due:
            if self._rng.random() < v['drop_probability']:
                self._counts[f'{name}_dropped'] += 1
                continue
            self._counts[f'{name}_published'] += 1
            delay = v['sensor_latency'] + v['sensor_jitter'] * self._rng.random()
            self._queue(wall + delay * _NS, self._pub[name],
                        self._message(name, self._sample(name), stamp))
        if 'odom' in due:           # ground truth: evaluation only, not delayed
            m = self.sim.model
            gt = _new_odometry(FRAME_BASE_LINK)
            _fill_odometry(gt, m.odom_truth(full_attitude=True), stamp)
            self._queue(wall, self._pub_gt_odom, gt)
            truth = np.concatenate([m.ground_truth(), self.sim.applied_command(),
                                    [1.0 if self.sim.failsafe else 0.0]])
            st = JointState(name=list(self.sim.truth_names), position=truth.tolist())
            st.header.stamp, st.header.frame_id = stamp, FRAME_ODOM
            self._queue(wall, self._pub_gt_state, st)
            self._fallen = self.sim.fallen

    def _sample(self, name: str):
        """Return the noisy sample of one sensor now (only that sensor's plant outputs)."""
        m, noise = self.sim.model, self.sim.sensors
        if name == 'imu':
            return noise.noisy_imu(m.imu_truth())
        if name == 'odom':
            return noise.noisy_odom(m.odom_truth())
        return noise.noisy_encoders(m.encoder_truth())

    def _queue(self, due: float, pub, msg) -> None:
        self._seq += 1
        heapq.heappush(self._out, (due, self._seq, pub, msg))

    @staticmethod
    def _stamp(t_ns: int) -> Time:
        sec, nanosec = divmod(int(t_ns), _NS)
        return Time(sec=sec, nanosec=nanosec)

    @staticmethod
    def _message(name: str, s, stamp):
        if name == 'imu':
            m = Imu()
            m.header.stamp, m.header.frame_id = stamp, FRAME_IMU
            _set_quat(m.orientation, s.orientation)
            m.orientation_covariance = s.orientation_covariance
            _set_vec(m.angular_velocity, s.angular_velocity)
            m.angular_velocity_covariance = s.angular_velocity_covariance
            _set_vec(m.linear_acceleration, s.linear_acceleration)
            m.linear_acceleration_covariance = s.linear_acceleration_covariance
            return m
        if name == 'odom':
            m = _new_odometry(FRAME_BASE_FOOTPRINT)
            _fill_odometry(m, s, stamp)
            return m
        e = s
        m = JointState(name=list(COMMAND_NAMES),
                       position=[float(e.steer), float(e.front_angle), float(e.rear_angle)],
                       velocity=[float(e.steer_rate), float(e.front_rate), float(e.rear_rate)])
        m.header.stamp = stamp
        return m

    # ------------------------------------------------------------------ diagnostics
    def _publish_diag(self) -> None:
        st = DiagnosticStatus(name=f'{NODE_NAME}: drivers', hardware_id='moto')
        parts = []
        level = _OK
        if self._fallen:
            level = _ERROR
            parts.append('fallen')
        if self.sim.failsafe:
            level = max(level, _WARN)
            parts.append(f"motor watchdog: no command for {self.v['motor_timeout']:g} s; "
                         'steering held, braking')
        if self._held:
            level = max(level, _WARN)
            parts.append('on the stand: waiting for the first command')
        if self._last_reason:
            level = max(level, _WARN)
            parts.append(f'command rejected: {self._last_reason}')
            self._last_reason = ''
        for lv, m in self._guard.conditions():
            level = max(level, lv)
            parts.append(m)
        st.level = level
        st.message = '; '.join(parts) or 'running'
        st.values = [KeyValue(key=k, value=str(n)) for k, n in self._counts.items()]
        if self._ages:
            ages = sorted(self._ages)
            st.values += [
                KeyValue(key='command_age_median [s]', value=f'{statistics.median(ages):.6f}'),
                KeyValue(key='command_age_p99 [s]',
                         value=f'{ages[min(len(ages) - 1, int(0.99 * len(ages)))]:.6f}'),
                KeyValue(key='command_age_max [s]', value=f'{ages[-1]:.6f}')]
        st.values += [KeyValue(key='plant_time [s]', value=f'{self.sim.t:.3f}'),
                      KeyValue(key='failsafe', value=str(self.sim.failsafe))]
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = self._system.now().to_msg()
        self._guard.reported()
        self._guard.publish(self._pub_diag, msg)


def main(args=None) -> int:
    """Run the emulator until interrupted; exit 1 after one ``cannot start`` line."""
    return run_node(DriverEmulator, NODE_NAME, args)


if __name__ == '__main__':
    sys.exit(main())
