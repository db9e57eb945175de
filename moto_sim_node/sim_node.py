"""
The plant node ``sim_node``: the riderless bike on the ROS graph (docs/interface.md).

The node is thin: :class:`moto_dynamics.simulator.Simulator` holds the plant (``model``:
``lagrangian``, the default, or ``multibody``, whose steering servo and wheel-speed inner loops
turn ``/moto/command`` into torques: :mod:`moto_dynamics.multibody.sim_plant`), the sensor
models and the command checks (all frame and sign conversions are in
:mod:`moto_dynamics.frames`); this module declares the parameters, turns samples into
messages and paces the simulation.

Topic names are relative (shown here resolved in the root namespace), so ``-r __ns:=/bike1``
moves the whole bike; ``/clock`` is global by ROS convention. QoS by role and mode
(:mod:`moto_sim_node.runtime.qos`, docs/qos.md): lockstep is lossless (reliable KEEP_ALL); realtime
publishes reliable KEEP_LAST (no reader can hold the sim up) and subscribes the command best
effort, drained at each take: the newest command whose stamp is neither older than
``command_max_age`` nor in the future holds; late ones are counted (``commands_late``), as are
superseded and lost ones (``commands_dropped``). A second publisher on the sim's own topics or
two on the command topic is reported (:mod:`~.runtime.liveness`). Every publication goes
through
:class:`~moto_sim_node.runtime.publish_guard.PublishGuard`: a reader that stops taking a KEEP_ALL
stream is reported in a third diagnostic status, ``sim_node: publish`` (WARN naming the
topic), and the stream goes on for the other readers.

Published:

- ``/clock`` (rosgraph_msgs/Clock): the sim is the time source. Sample ``k`` has the stamp
  ``t_k = start_time + k / rate_hz`` (integer nanoseconds); ``/clock`` carries ``t_k`` just
  before the sample's other messages. Other nodes run with ``use_sim_time``.
- ``/imu/data`` (sensor_msgs/Imu, ``imu_link``), ``/odom`` (nav_msgs/Odometry, ``odom`` ->
  ``base_footprint``), ``/joint_states`` (sensor_msgs/JointState: ``steering``,
  ``front_wheel``, ``rear_wheel``), as the contract says, with the seeded noise of
  :mod:`moto_dynamics.sensors`; covariances are the noise variances.
- ``/ground_truth/odom`` (nav_msgs/Odometry, ``odom`` -> ``base_link``): the noise-free pose of
  C2 with the full rear-frame attitude ``Rz(yaw) Rx(roll)`` (``base_link`` has its origin at C2
  and rolls with the rear frame). The twist is the one of ``/odom`` (``base_footprint`` axes:
  linear x = v_rx, linear y = v_ry, angular z = yaw rate), noise-free, plus angular x = roll
  rate.
- ``/ground_truth/state`` (sensor_msgs/JointState, self-describing): ``name[i]`` is
  ``"<quantity> [<unit>]"`` and ``position[i]`` its value; ``velocity`` and ``effort`` are
  empty. Signs are REP 103 (lateral quantities positive left, yaw-like ones counter-clockwise,
  roll and camber positive right side down, longitudinal slip positive braking). The entries
  are :attr:`moto_dynamics.simulator.Simulator.truth_names`. With ``model:=lagrangian``
  (:data:`moto_dynamics.simulator.TRUTH_NAMES`): every plant state (x, y, yaw, roll,
  roll_rate, v_rx, v_ry, steer, steer_rate, wheel speeds, relaxed slip ratios, lagged a_Gx),
  key outputs (yaw rate and accelerations, sigma, slip angles, normal loads, tyre forces,
  saturation flags, front camber, steering moment, servo torque). With ``model:=multibody``
  (:data:`moto_dynamics.multibody.sim_plant.GROUND_TRUTH_NAMES`): pose and rates of the rear body,
  C2 velocity, steer, wheel speeds, suspension travels (front fork, rear shock), shock force,
  slips, cambers, normal loads, wheel lift, tyre forces and moments, saturation flags and the
  inner loops' torques. Both end with ``fallen [1]``, ``plant_status [1]`` (0 ok, 1 fallen,
  2 non-finite), the applied command and ``failsafe [1]``. Read it by name, never by index.
- ``/diagnostics`` (diagnostic_msgs/DiagnosticArray; KEEP_LAST 100): three statuses,
  ``sim_node: plant`` (ERROR fallen / non-finite; WARN tyre saturation or, multibody, wheel
  lift; OK running or paused; the multibody plant adds the values suspension travel, normal
  load and wheel lift of each wheel)
  and ``sim_node: command`` (ERROR command rejected: NaN/Inf, wrong length, unknown or
  repeated names, ``steering`` or ``rear_wheel`` missing; WARN command clamped to the
  actuator limits; WARN, once per node, a ``front_wheel`` entry ignored because the plant's
  front wheel is passive; WARN command timeout with the failsafe active; WARN lockstep
  stalled), and ``sim_node: publish`` (WARN naming each topic a reader stopped taking, see
  above). Published every ``diagnostics_period`` of sim
  time and at once when a status gets worse; stamped with the sample time.

- ``tf`` (every sample: ``odom`` -> ``base_footprint`` -> ``base_link`` and the joint links),
  ``tf_static`` (``base_link`` -> ``imu_link``) and ``robot_description`` (the parameter set's
  URDF): :mod:`moto_sim_node.msgs.tf_publisher`, with tf2_ros's QoS.

Subscribed: ``/moto/command`` (sensor_msgs/JointState): names [``steering``,
``front_wheel``, ``rear_wheel``] or only the actuated [``steering``, ``rear_wheel``] (a bike
with a passive front wheel), in any order and matched by name, never by index; ``velocity``
= the steer rate and wheel speeds of those names, rad/s, ROS signs; ``header.stamp`` = the
stamp of the sample it answers. Without ``front_wheel`` the front brake is released (it rolls
freely). When the plant's front is passive (``front_passive`` of the parameter set, the
pocket bike) a ``front_wheel`` entry is ignored, with a one-time diagnostic
(:func:`moto_dynamics.simulator.check_command`).

Initial state: ``x0``, ``y0``, ``yaw0``, ``v0``, ``roll0`` (rolling freely, upright or leaning)
or, with ``curvature0`` != 0 (``odom`` sign: positive turning left), the plant's own steady
turn of that curvature at ``v0`` (:func:`moto_dynamics.lagrangian.steady_turn.steady_state`;
Lagrangian
plant only), which a scenario's ``start: from_reference`` on a curve asks for.

Services: ``~/reset`` (std_srvs/Trigger) puts the bike back to the initial-state parameters
(``x0``, ``y0``, ``yaw0``, ``v0``, ``roll0``, ``curvature0``; they may be changed with
set_parameters first)
and restarts the noise from ``seed``; time keeps running forward. ``~/pause``
(std_srvs/SetBool) stops (true) or resumes (false) the simulation.

Modes:

- ``realtime``: a steady-clock timer (the one legitimate wall timer: the sim is the time
  source) advances one period per ``1 / (rate_hz * rate_factor)`` wall seconds, catching up on
  stalls of the machine up to ``MAX_CATCHUP_WALL``, with the last good command held. No
  good command for ``command_timeout`` seconds of sim time starts the failsafe (zero steer
  rate, wheel speeds ramping down at ``failsafe_brake_decel``).
- ``lockstep``: sample 0 is published once ``/moto/command`` has a publisher and each sensor
  topic has ``lockstep_min_subscribers`` subscribers. Then each ``/moto/command`` whose stamp
  equals the pending sample's advances one period and publishes the next sample; other stamps
  are ignored (and counted). It runs as fast as the graph allows and is bit-for-bit
  repeatable for the same parameters and seed. If no matching command comes within
  ``lockstep_wall_timeout`` wall seconds, the pending sample is published once more, with a
  warning.

After a fall the node keeps publishing the fallen state (the bike lying still) with an ERROR
diagnostic; in lockstep time still advances with each command.

A bad parameter stops the node at start-up with a message naming it (exit code 1).
"""

from dataclasses import dataclass, fields
import gc
import math
from pathlib import Path
import struct
import sys
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from moto_dynamics.errors import ParameterError
from moto_dynamics.sensors import NoiseConfig
from moto_dynamics.simulator import (COMMAND_NAMES, FailsafeConfig, InitialState, make_plant,
                                     MODELS, SimSample, Simulator, steps_per_period)
from moto_sim_node.errors import StartupError
from moto_sim_node.msgs import cdr
from moto_sim_node.msgs.contract import (FRAME_BASE_FOOTPRINT, FRAME_BASE_LINK, FRAME_IMU,
                                         FRAME_ODOM, TOPIC_CLOCK, TOPIC_COMMAND, TOPIC_DIAGNOSTICS,
                                         TOPIC_GT_ODOM, TOPIC_GT_STATE, TOPIC_IMU,
                                         TOPIC_JOINT_STATES, TOPIC_ODOM)
from moto_sim_node.msgs.tf_publisher import TfPublisher
from moto_sim_node.runtime import qos
from moto_sim_node.runtime.declare import declare_table
from moto_sim_node.runtime.diagnostics import deadline_monitor, deadline_status, log_deadline
from moto_sim_node.runtime.liveness import command_age_problem, extra_publishers
from moto_sim_node.runtime.parameters import DEFAULT_PARAMS, SIM_MODES, SIM_PARAMETERS
from moto_sim_node.runtime.publish_guard import PublishGuard
from moto_sim_node.runtime.start import refuse_undeclared, run_node
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import SetBool, Trigger

__all__ = ['SimNode', 'SimNodeConfig', 'main', 'NODE_NAME', 'TOPIC_IMU', 'TOPIC_ODOM',
           'TOPIC_JOINT_STATES', 'TOPIC_COMMAND', 'TOPIC_CLOCK', 'TOPIC_GT_ODOM',
           'TOPIC_GT_STATE', 'TOPIC_DIAGNOSTICS', 'FRAME_ODOM', 'FRAME_BASE_FOOTPRINT',
           'FRAME_BASE_LINK', 'FRAME_IMU']

NODE_NAME = 'sim_node'
# relative names (resolved in the node's namespace: -r __ns:=/bike1 moves the whole bike);
# /clock is global by ROS convention
SENSOR_TOPICS = (TOPIC_IMU, TOPIC_ODOM, TOPIC_JOINT_STATES)

MODES = SIM_MODES
#: longest stall of the machine that realtime pacing catches up on; beyond it the pacing is
#: re-based (sim time then falls behind the wall clock, and the diagnostics say so) [s wall]
MAX_CATCHUP_WALL = 0.5
#: period of the lockstep start-up / watchdog timer [s wall]
LOCKSTEP_POLL_PERIOD = 0.02
_NS = 1_000_000_000
_OK, _WARN, _ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
_INITIAL_PARAMS = ('x0', 'y0', 'yaw0', 'v0', 'roll0', 'curvature0')


@dataclass(frozen=True)
class SimNodeConfig:
    """The node's parameters, copied once at start-up."""

    model: str
    params_file: str
    mode: str
    rate_factor: float          #: [1]
    rate_hz: float              #: [Hz]
    initial: InitialState
    noise: NoiseConfig
    seed: int
    failsafe: FailsafeConfig
    start_time: float           #: [s]
    lockstep_wall_timeout: float    #: [s wall]
    lockstep_min_subscribers: int
    diagnostics_period: float   #: [s sim]


def _check_value(name: str, value, plant=None) -> str:
    """
    Return why ``value`` is not acceptable for parameter ``name`` ('' when it is).

    :param plant: the plant's limits (``roll_limit``), once known
    """
    if name == 'model':
        if value not in MODELS:
            return f'model must be one of {list(MODELS)}, got {value!r}'
    elif name == 'mode' and value not in MODES:
        return f'mode must be one of {list(MODES)}, got {value!r}'
    elif isinstance(value, float) and not math.isfinite(value):
        return f'{name} must be finite, got {value}'
    elif name == 'roll0' and plant is not None and abs(value) >= plant.roll_limit:
        return f'roll0 = {value} rad is beyond the roll limit {plant.roll_limit} rad'
    return ''


class SimNode(Node):
    """ROS wrapper of :class:`moto_dynamics.simulator.Simulator`."""

    #: the parameters it declares (``declare_table``; ``--help`` lists them)
    PARAMETERS = SIM_PARAMETERS

    def __init__(self, **kwargs):
        """
        Declare and validate the parameters, build the simulator, start publishing.

        :param kwargs: passed to :class:`rclpy.node.Node` (e.g. ``context``,
            ``parameter_overrides``)
        :raises StartupError: a parameter is invalid; the message names it
        """
        super().__init__(NODE_NAME, **kwargs)
        try:
            self._setup()
        except BaseException:
            self.destroy_node()
            raise

    # ------------------------------------------------------------------ set-up
    def _setup(self) -> None:
        """Declare the parameters, build the simulator, the publishers and the timers."""
        self._plant_params = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        declare_table(self, self.PARAMETERS)
        refuse_undeclared(self)     # a typo such as ratehz:=50.0 is not ignored silently
        self.config = self._read_config()
        cfg = self.config
        params_file = cfg.params_file.strip() or DEFAULT_PARAMS[cfg.model]
        try:
            plant = make_plant(cfg.model, params_file)
        except ParameterError as exc:
            raise StartupError('params_file', str(exc)) from None
        self._params_file = params_file
        self._plant_params = plant.params
        try:
            steps_per_period(cfg.rate_hz, self._plant_params.dt)
        except ValueError as exc:
            raise StartupError('rate_hz', str(exc)) from None
        problem = _check_value('roll0', cfg.initial.roll, self._plant_params)
        if problem:
            raise StartupError('roll0', problem)
        try:
            self.sim = Simulator(plant, cfg.initial, cfg.noise, cfg.seed, cfg.rate_hz,
                                 cfg.failsafe, t0_ns=int(round(cfg.start_time * _NS)))
        except ValueError as exc:       # no steady turn at (v0, curvature0) for this plant
            if cfg.initial.curvature == 0.0:
                raise
            raise StartupError('curvature0', str(exc)) from None
        started = time.perf_counter()
        self.sim.warm_up()      # the plant's compiled step, built before sample 0 is due
        if time.perf_counter() - started > 0.5:
            self.get_logger().info(f'compiled the plant in {time.perf_counter() - started:.1f} '
                                   's (the numba cache was empty)')

        # QoS by role (moto_sim_node.runtime.qos, docs/qos.md): lockstep is lossless (reliable
        # KEEP_ALL); realtime publishes KEEP_LAST, so no reader can hold the sim up, and
        # applies the newest command only
        lossless = cfg.mode == 'lockstep'
        stream = qos.stream_publisher(lossless)
        sensor = qos.sensor_publisher(lossless)
        self._guard = PublishGuard(self)
        #: the command topic, fully resolved (named in the diagnostics)
        self.command_topic = self.resolve_topic_name(TOPIC_COMMAND)
        self._pub_clock = self.create_publisher(ClockMsg, TOPIC_CLOCK, stream)
        self._pub_imu = self.create_publisher(Imu, TOPIC_IMU, sensor)
        self._pub_odom = self.create_publisher(Odometry, TOPIC_ODOM, sensor)
        self._pub_joints = self.create_publisher(JointState, TOPIC_JOINT_STATES, sensor)
        self._pub_gt_odom = self.create_publisher(Odometry, TOPIC_GT_ODOM, stream)
        self._pub_gt_state = self.create_publisher(JointState, TOPIC_GT_STATE, stream)
        self._pub_diag = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS,
                                               qos.DIAGNOSTICS_QOS)
        self._sub_cmd = self.create_subscription(JointState, TOPIC_COMMAND,
                                                 self._on_command_serialized,
                                                 qos.command_subscription(lossless), raw=True)
        # tf, tf_static, robot_description (moto_sim_node.msgs.tf_publisher)
        self._tf = TfPublisher(self, self._plant_params, Path(params_file).stem,
                               self.get_parameter('publish_joint_tf').value)
        self._tf.publish_static(self._stamp(int(round(cfg.start_time * _NS))))
        self._srv_reset = self.create_service(Trigger, '~/reset', self._on_reset)
        self._srv_pause = self.create_service(SetBool, '~/pause', self._on_pause)

        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._deadline = deadline_monitor(self, enforce=cfg.mode == 'realtime')
        eval_rate = self.get_parameter('evaluation_rate_hz').value
        self._eval_every = max(1, int(round(cfg.rate_hz / eval_rate))) if eval_rate > 0 else 1
        self._eval_pubs = (self._pub_gt_odom, self._pub_gt_state)
        self._new_messages()
        self._paused = False
        self._last_msgs = []
        self._health = _Health()
        self._health.command_topic = self.command_topic
        self._diag_levels = (_OK, _OK)
        self._diag_last_ns = None
        # lockstep state
        self._started = False
        self._pending = False          # a matching command arrived while paused
        self._publish_on_resume = False    # reset while paused: publish on resume
        self._published_wall_ns = 0
        self._republished = False
        self._last_wait_log_ns = 0
        # realtime pacing
        self._wall_ref_ns = None
        self._k_ref = 0
        self._setup_liveness()

        period = 1.0 / cfg.rate_hz
        if cfg.mode == 'realtime':
            self._timer = self.create_timer(max(period / cfg.rate_factor, 1e-4),
                                            self._on_realtime_tick, clock=self._steady)
        else:
            self._timer = self.create_timer(LOCKSTEP_POLL_PERIOD, self._on_lockstep_poll,
                                            clock=self._steady)
        p = self._plant_params
        self.get_logger().info(
            f'{cfg.mode} at {cfg.rate_hz:g} Hz ({self.sim.steps} plant steps of {p.dt:g} s)'
            + (f', rate factor {cfg.rate_factor:g}' if cfg.mode == 'realtime' else '')
            + f'; model {cfg.model}, parameters {self._params_file!r}, seed {cfg.seed}')

    def _read_config(self) -> SimNodeConfig:
        """Copy the declared parameters once into a SimNodeConfig."""
        g = {n: self.get_parameter(n).value for n, *_ in self.PARAMETERS}
        try:
            noise = NoiseConfig(**{f.name: g[f'noise_{f.name}'] for f in fields(NoiseConfig)})
        except ValueError as exc:  # pragma: no cover - the descriptor ranges catch it first
            raise StartupError('noise_*', str(exc)) from None
        failsafe = FailsafeConfig(timeout=g['command_timeout'],
                                  brake_decel=g['failsafe_brake_decel'])
        try:
            initial = self._initial_from_parameters()
        except ValueError as exc:
            raise StartupError('curvature0', str(exc)) from None
        return SimNodeConfig(
            model=g['model'], params_file=g['params_file'], mode=g['mode'],
            rate_factor=g['rate_factor'], rate_hz=g['rate_hz'],
            initial=initial, noise=noise, seed=g['seed'],
            failsafe=failsafe, start_time=g['start_time'],
            lockstep_wall_timeout=g['lockstep_wall_timeout'],
            lockstep_min_subscribers=g['lockstep_min_subscribers'],
            diagnostics_period=g['diagnostics_period'])

    def _initial_from_parameters(self) -> InitialState:
        """
        Return the initial state of the current x0, y0, yaw0, v0, roll0, curvature0.

        :raises ValueError: roll0 and curvature0 both nonzero
        """
        v = {n: self.get_parameter(n).value for n in _INITIAL_PARAMS}
        return InitialState(x=v['x0'], y=v['y0'], yaw=v['yaw0'], v0=v['v0'], roll=v['roll0'],
                            curvature=v['curvature0'])

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        """Validate parameter values (start-up and set_parameters)."""
        for prm in parameters:
            problem = _check_value(prm.name, prm.value, self._plant_params)
            if problem:
                return SetParametersResult(successful=False, reason=problem)
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ messages
    @staticmethod
    def _stamp(t_ns: int) -> Time:
        """Return the builtin_interfaces/Time of a sim time [ns]."""
        sec, nanosec = divmod(int(t_ns), _NS)
        return Time(sec=sec, nanosec=nanosec)

    def _new_messages(self) -> None:
        """
        Build the sample's messages once, serialized (msgs.cdr); :meth:`_messages` packs.

        Published as bytes: rclpy's conversion of message objects cost more than the delivery
        (same types on the wire; test_cdr.py reads the writers' bytes back with rclpy).
        """
        self._w_clock = cdr.ClockWriter()
        self._w_imu = cdr.ImuWriter(FRAME_IMU)
        self._w_odom = cdr.OdometryWriter(FRAME_ODOM, FRAME_BASE_FOOTPRINT)
        self._w_gt_odom = cdr.OdometryWriter(FRAME_ODOM, FRAME_BASE_LINK)
        self._w_joints = cdr.JointStateWriter('', COMMAND_NAMES)
        self._w_gt_state = cdr.JointStateWriter(FRAME_ODOM, self.sim.truth_names,
                                                velocity=False)

    def _messages(self, s: SimSample) -> list:
        """Pack and return ``[(publisher, serialized message), ...]`` of a sample, /clock first."""
        sec, nanosec = divmod(int(s.t_ns), _NS)
        writers = (self._w_clock, self._w_imu, self._w_odom, self._w_gt_odom, self._w_joints,
                   self._w_gt_state)
        for w in writers:
            w.set_stamp(sec, nanosec)
        i = s.imu
        self._w_imu.pack(i.orientation, i.orientation_covariance, i.angular_velocity,
                         i.angular_velocity_covariance, i.linear_acceleration,
                         i.linear_acceleration_covariance)
        for w, o in ((self._w_odom, s.odom), (self._w_gt_odom, s.truth_odom)):
            w.pack((o.x, o.y, 0.0), o.orientation, o.pose_covariance, (o.v_x, o.v_y, 0.0),
                   (o.roll_rate, 0.0, o.yaw_rate), o.twist_covariance)
        e = s.encoders
        self._w_joints.pack((e.steer, e.front_angle, e.rear_angle),
                            (e.steer_rate, e.front_rate, e.rear_rate))
        self._w_gt_state.pack(s.truth)
        # the controller's inputs right after the clock, the evaluation-only topics after them
        # (they then go out while the controller computes: a shorter lockstep step)
        return [(self._pub_clock, self._w_clock.data()), (self._pub_imu, self._w_imu.data()),
                (self._pub_odom, self._w_odom.data()),
                (self._pub_joints, self._w_joints.data()),
                (self._pub_gt_odom, self._w_gt_odom.data()),
                (self._pub_gt_state, self._w_gt_state.data())]

    def _publish_sample(self) -> None:
        """Publish the current sample (clock first) and any due diagnostics."""
        s = self.sim.sample()
        self._health.observe(s)
        self._last_msgs = self._messages(s)
        if self._eval_every > 1 and self.sim.k % self._eval_every:  # evaluation_rate_hz
            self._last_msgs = [m for m in self._last_msgs if m[0] not in self._eval_pubs]
        self._last_msgs += self._tf.messages(s, self._stamp(s.t_ns))
        publish = self._guard.publish
        for pub, msg in self._last_msgs:
            publish(pub, msg)
        self._published_wall_ns = self._steady.now().nanoseconds
        self._republished = False
        self._stall_graph = None
        self._maybe_publish_diagnostics()

    # ------------------------------------------------------------------ diagnostics
    def _maybe_publish_diagnostics(self, force: bool = False) -> None:
        """Publish /diagnostics if due, if a status got worse or on news."""
        conditions = self._health.conditions(self)
        levels = tuple(_level(c) for c in conditions)
        period_ns = int(round(self.config.diagnostics_period * _NS))
        due = (self._diag_last_ns is None or self.sim.t_ns - self._diag_last_ns >= period_ns)
        worse = any(lv > old for lv, old in zip(levels, self._diag_levels))
        self._diag_levels = levels
        if not (force or due or worse or self._health.fresh or self._guard.fresh
                or self._deadline.fresh):
            return
        msg = DiagnosticArray()
        msg.header.stamp = self._stamp(self.sim.t_ns)
        values = self._health.values(self) + self._guard.values()
        log_deadline(self, 'sim_node: deadline', self._deadline)
        msg.status = [_status('sim_node: plant', conditions[0], 'running', values),
                      _status('sim_node: command', conditions[1], 'ok', values),
                      _status('sim_node: publish', self._guard.conditions(),
                              'every publication accepted', values),
                      deadline_status('sim_node: deadline', self._deadline)]
        self._deadline.published(periodic=due)
        self._guard.reported()
        self._guard.publish(self._pub_diag, msg)
        if due:
            self._diag_last_ns = self.sim.t_ns
        self._health.published(periodic=due)

    # ------------------------------------------------------------------ realtime
    def _on_realtime_tick(self) -> None:
        """Advance the plant to the paced sim time and publish each sample."""
        if self._paused:
            return
        now = self._steady.now().nanoseconds
        if self._wall_ref_ns is None:       # first tick: sample 0
            self._wall_ref_ns, self._k_ref = self._tick_ns(now), self.sim.k
            self._publish_sample()
            return
        period_wall_ns = self.sim.period_ns / self.config.rate_factor
        # the reference is on the timer's grid, so a tick's wake-up latency does not floor the
        # sample it is due for one period back (which had every sample go out a period late);
        # 1e-3 of a period absorbs the rounding of the timer's period to whole nanoseconds
        target = self._k_ref + int((now - self._wall_ref_ns) / period_wall_ns + 1e-3)
        n = target - self.sim.k
        if n > max(2, MAX_CATCHUP_WALL * 1e9 / period_wall_ns):
            self._health.overruns += 1
            n = 1
            self._wall_ref_ns, self._k_ref = self._tick_ns(now), self.sim.k + 1
        for _ in range(max(n, 0)):
            self.sim.advance()
            self._publish_sample()
            # pacing (moto_sim_node.runtime.deadlines): lateness past this sample's wall time, and
            # the samples still due
            done = self._steady.now().nanoseconds
            due = self._wall_ref_ns + (self.sim.k - self._k_ref) * period_wall_ns
            self._deadline.step((done - due) * 1e-9,
                                max(target - self.sim.k, 0) * period_wall_ns * 1e-9)

    def _tick_ns(self, now=None) -> int:
        """
        Return the steady time of the realtime timer's latest grid point [ns] (<= now).

        A timer fires on the grid of its start and period, a wake-up latency after it; pacing
        against the grid point, not against the wake-up, keeps one latency out of the count.
        """
        now = self._steady.now().nanoseconds if now is None else now
        left = self._timer.time_until_next_call()
        if left is None:            # cancelled: no grid
            return now
        return min(now, now + left - self._timer.timer_period_ns)

    # ------------------------------------------------------------------ lockstep
    def _lockstep_ready(self) -> bool:
        """Return True once the command publisher and sensor subscribers are there."""
        if self.count_publishers(TOPIC_COMMAND) < 1:
            return False
        need = self.config.lockstep_min_subscribers
        return all(self.count_subscribers(t) >= need for t in SENSOR_TOPICS)

    def _on_lockstep_poll(self) -> None:
        """Start lockstep when the graph is ready; re-publish once on timeout."""
        now = self._steady.now().nanoseconds
        if not self._started:
            if self._lockstep_ready():
                self._started = True
                self.get_logger().info('lockstep: command publisher and sensor subscribers '
                                       'present; publishing sample 0')
                self._publish_sample()
            elif now - self._last_wait_log_ns > 5 * _NS:
                self._last_wait_log_ns = now
                self.get_logger().info(
                    f'lockstep: waiting for a {self.command_topic} publisher and '
                    f'{self.config.lockstep_min_subscribers} subscriber(s) on each of '
                    f'{", ".join(self.resolve_topic_name(t) for t in SENSOR_TOPICS)}')
            return
        if self._paused:
            return
        if self._republished:
            self._republish_on_rejoin(now)
            return
        if now - self._published_wall_ns > self.config.lockstep_wall_timeout * _NS:
            self._republished = True
            self._health.republished += 1
            self._health.event(_WARN, f'no {self.command_topic} stamped {self.sim.t:.9f} s '
                                      'within '
                                      f'{self.config.lockstep_wall_timeout:g} s wall; '
                                      'sample re-published once, waiting')
            self.get_logger().warning(f'lockstep: no command for t = {self.sim.t:.9f} s; '
                                      're-publishing the sample once')
            for pub, msg in self._last_msgs:
                self._guard.publish(pub, msg)
            self._maybe_publish_diagnostics()

    # ------------------------------------------------------------------ liveness
    def _setup_liveness(self) -> None:
        """Second publishers, late commands, a controller re-joining a stalled lockstep."""
        self._max_age_ns = int(round(self.get_parameter('command_max_age').value * _NS))
        self._cmd_seq = None            # last publication sequence number of a command
        self._last_cmd_ns = None        # stamp of the last applied command (realtime)
        self._stall_graph = None        # lockstep stalled: the graph at the re-publication
        self._graph_changed_ns = None
        self._own_topics = [self.resolve_topic_name(t) for t in (TOPIC_CLOCK,) + SENSOR_TOPICS]
        self._extra = []
        self._graph_timer = self.create_timer(1.0, self._on_graph_check, clock=self._steady)

    def _on_graph_check(self) -> None:
        """Say so when another node publishes on the sim's topics (runtime.liveness)."""
        extra = extra_publishers(self, self._own_topics, self.command_topic)
        for topic, n, what in extra:
            text = (f'{topic} has {n} publishers ({what}?); a second one mixes the streams '
                    '(a process killed in the last ~20 s may still be listed)')
            if (topic, n) not in self._extra:
                self.get_logger().warning(text)
            self._health.event(_WARN if topic == self.command_topic else _ERROR, text)
        self._extra = [(t, n) for t, n, _ in extra]
        if extra:
            self._maybe_publish_diagnostics()

    def _republish_on_rejoin(self, now: int) -> None:
        """
        Lockstep, stalled: re-publish the pending sample once more when a controller joins.

        A controller joined when the command publishers and the subscribers of every sensor
        topic all rose above their fewest since the stall began (a killed process stays
        listed until its lease ends, so a SIGKILLed controller's replacement shows as a rise
        too); the sample goes out 0.3 s later, once its subscriptions have matched.
        """
        graph = (self.count_publishers(TOPIC_COMMAND),) + tuple(
            self.count_subscribers(t) for t in SENSOR_TOPICS)
        if self._stall_graph is None:
            self._stall_graph = graph
            return
        if all(n > m for n, m in zip(graph, self._stall_graph)):
            self._graph_changed_ns = now
            self._stall_graph = graph
        else:
            self._stall_graph = tuple(min(n, m) for n, m in zip(graph, self._stall_graph))
        if self._graph_changed_ns is not None and now - self._graph_changed_ns > 0.3 * _NS:
            self._graph_changed_ns = None
            self._health.republished += 1
            self.get_logger().info(f'lockstep: a controller joined while the sim waited for '
                                   f't = {self.sim.t:.9f} s; re-publishing the sample')
            for pub, msg in self._last_msgs:
                self._guard.publish(pub, msg)

    def _read_command(self, data: bytes):
        """Return the command read from its serialized bytes (moto_sim_node.msgs.cdr), or None."""
        try:
            return cdr.read_joint_state(data)
        except (struct.error, IndexError, UnicodeDecodeError, ValueError) as exc:
            self._health.rejected += 1
            self.get_logger().error(f'a malformed command ({len(data)} bytes: {exc}); '
                                    'dropped', throttle_duration_sec=5.0)
            return None

    def _on_command_serialized(self, data: bytes, info) -> None:
        """Read a command taken serialized, then :meth:`_on_command_info`."""
        msg = self._read_command(data)
        if msg is not None:
            self._on_command_info(msg, info)

    def _on_command_info(self, msg: JointState, info) -> None:
        """Take a command (realtime: with every queued one; the newest good one holds)."""
        if self.config.mode != 'realtime':
            self._count_dropped(info)
            self._on_command(msg)
            return
        batch = [(msg, info)]
        sub = self._sub_cmd
        for _ in range(qos.COMMAND_DRAIN_DEPTH):
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                break
            cmd = self._read_command(taken[0])
            if cmd is not None:
                batch.append((cmd, taken[1]))
        for _, inf in batch:
            self._count_dropped(inf)
        # newest first: the first one with a good stamp that the plant accepts holds; the
        # older ones are superseded (counted as dropped), the late ones counted as late
        applied = False
        last = self._last_cmd_ns
        for m, _ in reversed(batch):
            st = m.header.stamp
            problem = command_age_problem(st.sec, st.nanosec, self.sim.t_ns,
                                          self.sim.period_ns, self._max_age_ns)
            k = st.sec * _NS + st.nanosec
            if not problem and last is not None and k < last:
                problem = (f'stamp {k * 1e-9:.9f} s older than that of the applied '
                           f'command, {last * 1e-9:.9f} s')
            if problem:
                self._health.late_command(problem)
            elif applied:
                self._health.dropped += 1
            else:
                result = self.sim.command(m.name, m.velocity)
                self._health.command(result)
                if result.accepted:
                    applied = True
                    self._last_cmd_ns = k
                    self._log_command(result)
                else:
                    self.get_logger().warning(f'command rejected: {result.reason}',
                                              throttle_duration_sec=1.0)
        self._maybe_publish_diagnostics()

    def _count_dropped(self, info) -> None:
        """Count the commands lost before the take, from the writer's sequence numbers."""
        seq = info.get('publication_sequence_number') if info else None
        if seq is not None:
            if self._cmd_seq is not None and seq > self._cmd_seq + 1:
                self._health.dropped += seq - self._cmd_seq - 1
            self._cmd_seq = seq

    def _log_command(self, result) -> None:
        if result.ignored and self._health.front_ignored == 1:
            self.get_logger().info(f'{", ".join(result.ignored)} command ignored: the '
                                   "plant's front wheel is passive (said once)")

    # ------------------------------------------------------------------ callbacks
    def _on_command(self, msg: JointState) -> None:
        """Hold a /moto/command; in lockstep, advance one period on the matching stamp."""
        t_rx = time.perf_counter()
        lockstep = self.config.mode == 'lockstep'
        if lockstep:
            stamp_ns = msg.header.stamp.sec * _NS + msg.header.stamp.nanosec
            if not self._started or self._pending or stamp_ns != self.sim.t_ns:
                self._health.ignored += 1
                return
        result = self.sim.command(msg.name, msg.velocity)
        self._health.command(result)
        if not result.accepted:
            self.get_logger().warning(f'command rejected: {result.reason}',
                                      throttle_duration_sec=1.0)
        elif result.ignored and self._health.front_ignored == 1:
            self.get_logger().info(f'{", ".join(result.ignored)} command ignored: the '
                                   "plant's front wheel is passive (said once)")
        if lockstep:
            if self._paused:
                self._pending = True
                return
            self.sim.advance()
            self._publish_sample()
            self._deadline.step(time.perf_counter() - t_rx)   # command -> sample [s]
        else:
            self._maybe_publish_diagnostics()

    def _on_reset(self, request, response):
        """Serve ~/reset: back to the initial-state parameters, time runs on."""
        try:
            initial = self._initial_from_parameters()
            problem = _check_value('roll0', initial.roll, self._plant_params)
            if not problem:
                self.sim.reset(initial, seed=self.config.seed)
        except ValueError as exc:       # roll0 with curvature0, or no such steady turn
            problem = f'curvature0: {exc}'
        if problem:
            response.success, response.message = False, problem
            return response
        self._health.reset()
        self._pending = False
        response.success = True
        response.message = (f'reset at t = {self.sim.t:.6f} s to x0={initial.x:g} m, '
                            f'y0={initial.y:g} m, yaw0={initial.yaw:g} rad, '
                            f'v0={initial.v0:g} m/s, roll0={initial.roll:g} rad, '
                            f'curvature0={initial.curvature:g} 1/m')
        self.get_logger().info(response.message)
        if self.config.mode == 'lockstep':
            if self._started:
                self.sim.skip_period()   # a fresh stamp: late answers to the old one are stale
                if self._paused:
                    self._publish_on_resume = True
                else:
                    self._publish_sample()
        else:
            self._wall_ref_ns = None if self._wall_ref_ns is None else self._tick_ns()
            self._k_ref = self.sim.k
        return response

    def _on_pause(self, request, response):
        """Serve ~/pause: true stops the simulation, false resumes it."""
        was = self._paused
        self._paused = bool(request.data)
        response.success = True
        response.message = f'{"paused" if self._paused else "running"} at t = {self.sim.t:.6f} s'
        if was and not self._paused:
            if self.config.mode == 'realtime':
                if self._wall_ref_ns is not None:
                    self._wall_ref_ns, self._k_ref = self._tick_ns(), self.sim.k
            elif self._publish_on_resume:
                self._publish_on_resume = False
                self._publish_sample()
            elif self._pending:
                self._pending = False
                self.sim.advance()
                self._publish_sample()
            elif self._started:
                self._published_wall_ns = self._steady.now().nanoseconds
        self._maybe_publish_diagnostics(force=was != self._paused)
        return response


class _Health:
    """Conditions behind the two diagnostic statuses."""

    def __init__(self):
        """Start with no conditions and zero counters."""
        self.reset()
        self.received = self.rejected = self.clamped = self.ignored = 0
        self.overruns = self.republished = 0
        self.late = self.dropped = self.late_period = 0   # realtime commands not applied
        self.last_late = ''
        self.front_ignored = 0     # commands whose front_wheel entry a passive front ignored
        self.command_topic = '/' + TOPIC_COMMAND    # the node sets the resolved name

    def reset(self) -> None:
        """Forget the conditions of the current run (counters are kept)."""
        self.sample = None
        self.saturated = 0
        self.lifted = 0
        self.samples = 0
        self.events = []           # (level, message) latched until the next publication
        self.reported = set()      # event messages already published in this period
        self.fresh = False         # an event not yet reported in this period is pending
        self.last_reject = ''
        self.last_clamp = ''

    def observe(self, s: SimSample) -> None:
        """Record the conditions of a published sample."""
        self.sample = s
        self.samples += 1
        if s.saturated_front or s.saturated_rear:
            self.saturated += 1
            self.saturated_which = ' and '.join(
                n for n, f in (('front', s.saturated_front), ('rear', s.saturated_rear)) if f)
        values = dict(s.plant_values)
        lift = [n for n in ('front', 'rear') if values.get(f'wheel_lift_{n} [1]', 0.0) > 0.5]
        if lift:
            self.lifted += 1
            self.lifted_which = ' and '.join(lift)

    def command(self, result) -> None:
        """Record the outcome of a command check."""
        self.received += 1
        if not result.accepted:
            self.rejected += 1
            self.last_reject = result.reason
            self.event(_ERROR, f'command rejected ({result.reason}); holding the last good '
                               'command')
        elif result.clamped:
            self.clamped += 1
            self.last_clamp = result.reason
            self.event(_WARN, f'command clamped to the actuator limits ({result.reason})')
        if result.accepted and result.ignored:
            self.front_ignored += 1
            if self.front_ignored == 1:         # said once per node
                self.event(_WARN, f'{self.command_topic}: {", ".join(result.ignored)} ignored: '
                                  'the '
                                  "plant's front wheel is passive (front_passive); name only "
                                  'steering and rear_wheel')

    def late_command(self, reason: str) -> None:
        """Record a realtime command not applied because of its stamp."""
        self.late += 1
        self.late_period += 1
        self.last_late = reason
        if self.late_period == 1:
            self.fresh = True

    def event(self, level, message: str) -> None:
        """Latch a (level, message) event until it is published."""
        if (level, message) not in self.events:
            self.events.append((level, message))
        if message not in self.reported:
            self.fresh = True

    def published(self, periodic: bool) -> None:
        """Forget the reported events; a periodic report starts a new period."""
        if periodic:
            self.reported = set()
        self.reported.update(m for _, m in self.events)
        self.events = []
        self.fresh = False
        self.saturated = 0
        self.lifted = 0
        self.samples = 0
        self.late_period = 0

    def conditions(self, node: SimNode) -> tuple:
        """Return the (level, message) lists of the plant and the command status."""
        s = self.sample
        cfg = node.config
        plant = []
        if s is not None and s.status == 2:
            plant.append((_ERROR, 'integration stopped on a non-finite state'))
        elif s is not None and s.fallen:
            plant.append((_ERROR, 'fallen: |roll| beyond the roll limit; showing the bike '
                                  'lying still'))
        if self.saturated:
            plant.append((_WARN, f'tyre saturation ({self.saturated_which}) in '
                                 f'{self.saturated} of {self.samples} samples'))
        if self.lifted:
            plant.append((_WARN, f'wheel lift ({self.lifted_which}) in {self.lifted} of '
                                 f'{self.samples} samples'))
        if node._paused:
            plant.append((_OK, 'paused'))
        if self.overruns:
            plant.append((_OK, f'realtime pacing re-based {self.overruns} times (machine '
                               'too slow for the rate factor)'))
        command = list(self.events)
        if self.late_period:
            command.append((_WARN, f'{self.late_period} late commands not applied (last: '
                                   f'{self.last_late})'))
        if s is not None and s.failsafe:
            command.append((_WARN, f'command timeout: no good {node.command_topic} for more than '
                                   f'{cfg.failsafe.timeout:g} s; failsafe active (steering '
                                   f'held, braking at {cfg.failsafe.brake_decel:g} m/s^2)'))
        return plant, command

    def values(self, node: SimNode) -> list:
        """Return the key/value pairs of both statuses."""
        sim, cfg = node.sim, node.config
        return [
            ('sim_time [s]', f'{sim.t:.9f}'), ('sample', str(sim.k)), ('mode', cfg.mode),
            ('paused', str(node._paused)), ('fallen', str(sim.fallen)),
            ('failsafe', str(sim.failsafe)), ('commands_received', str(self.received)),
            ('commands_rejected', str(self.rejected)), ('commands_clamped', str(self.clamped)),
            ('commands_ignored_stamp', str(self.ignored)),
            ('commands_front_ignored', str(self.front_ignored)),
            ('lockstep_republished', str(self.republished)),
            ('commands_late', str(self.late)), ('commands_dropped', str(self.dropped)),
            ('last_late', self.last_late),
            ('last_rejection', self.last_reject), ('last_clamp', self.last_clamp),
        ] + [(name, f'{value:.6g}') for name, value in
             (self.sample.plant_values if self.sample is not None else ())]


def _level(conditions: list) -> bytes:
    """Return the worst level of (level, message) conditions (OK if none)."""
    return max((lv for lv, _ in conditions), default=_OK)


def _status(name: str, conditions: list, ok_message: str, values: list) -> DiagnosticStatus:
    """Build one DiagnosticStatus from its conditions."""
    st = DiagnosticStatus()
    st.name = name
    st.hardware_id = 'moto_sim_node'
    if conditions:
        st.level = _level(conditions)
        st.message = '; '.join(m for _, m in conditions)
    else:
        st.level, st.message = _OK, ok_message
    st.values = [KeyValue(key=k, value=v) for k, v in values]
    return st


def main(args=None) -> int:
    """Run the node until shutdown; exit 1 after one ``cannot start`` line (run_node)."""
    # what exists once the node is built lives as long as the process: gc.freeze keeps it out
    # of the cyclic collector's scans, which otherwise cost a good share of each lockstep cycle
    return run_node(SimNode, NODE_NAME, args, before_spin=gc.freeze)


if __name__ == '__main__':
    sys.exit(main())
