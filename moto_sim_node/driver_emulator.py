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
- ``diagnostics``: ``driver_emulator: drivers`` once a second and at each start and end of
  an injected fault: fallen (ERROR), the motor watchdog active (WARN), injected faults active
  (WARN ``faults injected: <labels>``), the counts per sensor (published, dropped, withheld
  by a dropout fault), commands (received, applied, rejected), ``command_age`` (median, p99,
  max over the last 1000 commands: the wall time from the stamp of the sensor sample a
  command answers to its arrival here, the sensor to command round trip), pacing overruns,
  ``faults_active`` (the labels, or ``none``) and ``faults_scheduled``.

No ``/clock``, no ``tf``: on the bike the localisation broadcasts ``odom -> base_footprint``
and robot_state_publisher the rest (``launch/hardware.launch.py``).

Subscribed: ``moto/command`` (best effort, depth 1: the newest only, as a motor driver). A
command reaches the motors ``command_latency`` + U(0, ``command_jitter``) after it arrives
(never before an earlier one) and is checked as ``sim_node`` checks it. The motor driver's
own watchdog: no good command for ``motor_timeout`` and it holds the steering and brakes at
``brake_decel`` (the Simulator's failsafe, in plant time = wall time x ``rate_factor``).

The stand. Until the first accepted command the bike is held on its stand: upright, the plant
not integrating (plant time runs, the state does not change), the drivers already publishing
the state it is held in, so the controller can come up first. With ``push_off_speed`` 0 (the
default) that state is the initial one, frozen: rolling at ``v0`` (leaning in the plant's
steady turn if ``curvature0`` is nonzero), and the plant goes on from it when released. With
``push_off_speed`` > 0 the bike stands still on its stand (``v = 0``: the sensors show it at
rest) and, when released, the plant restarts from its initial pose (``x0``, ``y0``, ``yaw0``;
``curvature0``: the plant's steady turn at that speed) at the forward speed
``push_off_speed``, as if a person pushed it off; ``v0`` is then unused.
What releases it: the first command the motor driver accepts (the one log line ``the stand
releases the bike ...``). A fall is logged once (ERROR ``the bike has fallen ...``).

Fault injection (parameter ``faults``, :mod:`moto_sim_node.logic.fault_injection`): a YAML
flow list, e.g. ``"[{kind: dropout, topic: odom, at: 3.0, duration: 3.0}, {kind: stuck,
actuator: steering, at: 4.0, duration: 1.0}]"``, with ``at`` and ``duration`` in plant time
since the stand released the bike (before the release nothing is injected). Sensor faults
(``dropout``, ``freeze``, ``bias`` of ``imu``, ``odom``, ``encoders``) act on what the driver
publishes, before the drops, latency and jitter; the ``ground_truth/*`` topics are never
faulted. Actuator faults (``stuck``, ``slow`` of ``steering``, ``front_wheel``,
``rear_wheel``) act on the accepted command before it reaches the plant, every plant step;
the motor watchdog's hold-and-brake, when it acts, replaces the command as before.
``ground_truth/state``'s ``applied_*`` values are what the plant got (after the actuator
faults). Each fault's start and end is a WARN log line (``fault starts: ...``, ``fault ends:
...``). A bad schedule is refused at start-up: one line ``cannot start: parameter 'faults':
entry N {...}: ...``, exit code 1.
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
from .logic.fault_injection import (active_faults, actuate, ActuatorState, apply_bias,
                                    bias_offsets, FaultScheduleError, parse_faults, sensor_mode)
from .msgs.builders import fill_odometry, new_odometry, set_quat, set_vec
from .msgs.contract import (FRAME_BASE_FOOTPRINT, FRAME_BASE_LINK, FRAME_IMU, FRAME_ODOM,
                            TOPIC_COMMAND, TOPIC_DIAGNOSTICS, TOPIC_GT_ODOM, TOPIC_GT_STATE,
                            TOPIC_IMU, TOPIC_JOINT_STATES, TOPIC_ODOM)
from .runtime.declare import declare_table
from .runtime.parameters import DRIVER_EMULATOR_PARAMETERS
from .runtime.publish_guard import PublishGuard
from .runtime.qos import COMMAND_NEWEST_QOS, DIAGNOSTICS_QOS, STREAM_REALTIME_QOS
from .runtime.start import refuse_undeclared, run_node

__all__ = ['DriverEmulator', 'main', 'NODE_NAME']

NODE_NAME = 'driver_emulator'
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

    #: the parameters it declares (``declare_table``; ``--help`` lists them)
    PARAMETERS = DRIVER_EMULATOR_PARAMETERS

    def __init__(self, **kwargs):
        """Declare the parameters (DRIVER_EMULATOR_PARAMETERS), build the plant, wire topics."""
        super().__init__(NODE_NAME, **kwargs)
        try:
            self._setup()
        except BaseException:
            self.destroy_node()
            raise

    def _setup(self) -> None:
        v = declare_table(self, self.PARAMETERS)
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
            self._faults = parse_faults(v['faults'])
        except FaultScheduleError as exc:
            raise StartupError('faults', str(exc)) from None
        push = v['push_off_speed']
        # the state the stand releases the bike in (built first: a bad one is refused now)
        self._release_initial = InitialState(v['x0'], v['y0'], v['yaw0'],
                                             push if push > 0.0 else v['v0'], 0.0,
                                             v['curvature0'])
        try:
            self.sim = Simulator(plant, self._release_initial, noise, v['seed'], base_hz,
                                 FailsafeConfig(v['motor_timeout'], v['brake_decel']))
        except ValueError as exc:
            raise StartupError('curvature0', str(exc)) from None
        if push > 0.0:              # standing still on the stand until pushed off
            self.sim.reset(InitialState(v['x0'], v['y0'], v['yaw0'], 0.0))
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
        self._release_ns = None     # plant time the stand released the bike [ns]
        self._commanded = None      # the last accepted command triple (before the faults)
        self._active = ()           # the faults active now (schedule order)
        self._active_idx = ()       # their indices in the schedule
        self._actuator_faults = any(f.kind in ('stuck', 'slow') for f in self._faults)
        self._act_state = ActuatorState()
        self._last_sample = {}      # per sensor: the last payload published (for a freeze)
        self._fall_logged = False
        self._ages = []             # command ages [s]
        self._counts = {f'{s}_published': 0 for s in SENSORS}
        self._counts.update({f'{s}_dropped': 0 for s in SENSORS})
        self._counts.update({f'{s}_withheld': 0 for s in SENSORS})   # by a dropout fault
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
            'on its stand until the first command'
            + (f', then pushed off at {push:g} m/s' if push > 0.0 else ''))
        for f in self._faults:
            self.get_logger().warning(f'fault scheduled: {f.describe()} (plant time since '
                                      'the release)')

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
                    self._release(names, velocity)
                self._commanded = self.sim.held.copy()
            else:
                self._counts['commands_rejected'] += 1
                self._last_reason = result.reason

    def _release(self, names, velocity) -> None:
        """Take the bike off its stand (the first accepted command); push it off if set."""
        self._held = False
        push = self.v['push_off_speed']
        if push > 0.0:
            self.sim.reset(self._release_initial)   # keeps the time and the noise stream
            self.sim.command(names, velocity)       # the reset dropped the held command
        self._release_ns = self.sim.t_ns
        how = f'pushed off at {push:g} m/s' if push > 0.0 else \
            f"rolling at v0 {self.v['v0']:g} m/s"
        self.get_logger().info(f'the stand releases the bike (first command) at plant time '
                               f'{self.sim.t:.3f} s: {how}')
        if self._faults:
            self._update_faults()

    # ------------------------------------------------------------------ faults
    def _since_release(self) -> float:
        """Return the plant time since the stand released the bike [s] (None: on it)."""
        if self._release_ns is None:
            return None
        return (self.sim.t_ns - self._release_ns) / _NS

    def _update_faults(self) -> None:
        """Find the faults active now; log each start and end, and report the change."""
        t = self._since_release()
        idx = tuple(i for i, f in enumerate(self._faults) if f.active(t))
        if idx == self._active_idx:
            return
        log = self.get_logger()
        for i in idx:
            if i not in self._active_idx:
                log.warning(f'fault starts: {self._faults[i].describe()} (at {t:.3f} s since '
                            'the release)')
        for i in self._active_idx:
            if i not in idx:
                log.warning(f'fault ends: {self._faults[i].label} (at {t:.3f} s since the '
                            'release)')
        self._active_idx = idx
        self._active = active_faults(self._faults, t)
        self._publish_diag()

    def _actuate(self) -> None:
        """Give the plant the accepted command as the faulty actuators follow it, one step."""
        u, self._act_state = actuate(self._active, self.sim.period, self._commanded,
                                     self._act_state, self.sim.model.wheel_rates())
        self.sim.held = u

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
                if self._actuator_faults:
                    self._actuate()
                self.sim.advance()
                if self._faults:
                    self._update_faults()
                if not self._fall_logged and self.sim.fallen:
                    self._fall_logged = True
                    self.get_logger().error(
                        f'the bike has fallen at plant time {self.sim.t:.3f} s '
                        f'({self._since_release():.3f} s after the release); the plant '
                        'stops integrating')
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
        active = self._active
        for name in due:
            mode = sensor_mode(active, name) if active else ''
            if mode == 'dropout':
                self._counts[f'{name}_withheld'] += 1
                continue
            if self._rng.random() < v['drop_probability']:
                self._counts[f'{name}_dropped'] += 1
                continue
            self._counts[f'{name}_published'] += 1
            delay = v['sensor_latency'] + v['sensor_jitter'] * self._rng.random()
            if mode == 'freeze' and name in self._last_sample:
                sample = self._last_sample[name]    # a hung driver: the last payload again
            else:
                sample = self._sample(name)
                if active:
                    sample = apply_bias(name, sample, bias_offsets(active, name))
                self._last_sample[name] = sample
            self._queue(wall + delay * _NS, self._pub[name],
                        self._message(name, sample, stamp))
        if 'odom' in due:           # ground truth: evaluation only, not delayed
            m = self.sim.model
            gt = new_odometry(FRAME_BASE_LINK)
            fill_odometry(gt, m.odom_truth(full_attitude=True), stamp)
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
            set_quat(m.orientation, s.orientation)
            m.orientation_covariance = s.orientation_covariance
            set_vec(m.angular_velocity, s.angular_velocity)
            m.angular_velocity_covariance = s.angular_velocity_covariance
            set_vec(m.linear_acceleration, s.linear_acceleration)
            m.linear_acceleration_covariance = s.linear_acceleration_covariance
            return m
        if name == 'odom':
            m = new_odometry(FRAME_BASE_FOOTPRINT)
            fill_odometry(m, s, stamp)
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
        if self._active:
            level = max(level, _WARN)
            parts.append('faults injected: ' + ', '.join(f.label for f in self._active))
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
                      KeyValue(key='failsafe', value=str(self.sim.failsafe)),
                      KeyValue(key='faults_active',
                               value=', '.join(f.label for f in self._active) or 'none'),
                      KeyValue(key='faults_scheduled', value=str(len(self._faults)))]
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = self._system.now().to_msg()
        self._guard.reported()
        self._guard.publish(self._pub_diag, msg)


def main(args=None) -> int:
    """Run the emulator until interrupted; exit 1 after one ``cannot start`` line."""
    return run_node(DriverEmulator, NODE_NAME, args)


if __name__ == '__main__':
    sys.exit(main())
