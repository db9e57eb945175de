"""
controller_node: EIC trajectory tracking or velocity-field path following (Yi and Zhang).

Reads only what the real bike has: ``/imu/data``, ``/odom`` and ``/joint_states``. Publishes
``/moto/command`` (sensor_msgs/JointState: steering rate, front and rear wheel-speed commands
in rad/s, stamped with the sensor sample it answers; when the controller's model has a
passive front wheel, ``front_passive`` (the pocket bike), only the actuated joints
``[steering, rear_wheel]`` with two velocities), ``/moto/reference_path``
(nav_msgs/Path in ``odom``, transient local), ``/moto/reference`` (geometry_msgs/PointStamped
in ``odom``: the reference point now), ``/moto/controller_state`` (sensor_msgs/JointState,
self-describing like ``/ground_truth/state``: ``name[i]`` = ``"<quantity> [<unit>]"``,
``position[i]`` its value, REP 103 signs; see :data:`STATE_NAMES`) and ``/diagnostics``.
docs/controller_node.md has the tables. Topic names are relative (``-r __ns:=/bike1`` moves
the controller with its bike). QoS (docs/qos.md): ``sync: exact`` is lossless (reliable
KEEP_ALL subscriptions and command); ``sync: latest``, the hardware mode, subscribes the
sensors best effort (so best-effort and reliable drivers both match) and publishes KEEP_LAST.
A publication that fails (a KEEP_ALL reader that stopped taking) is counted and reported as a
WARN naming the topic (:class:`~.runtime.publish_guard.PublishGuard`); the loop goes on.

The control law is :mod:`moto_control` (no ROS): the sensor-only estimator, the velocity
field (65)-(67) in ``path_following`` mode, and the EIC step (43)-(61), exactly as the
offline loop :func:`moto_control.offline.loop.run_closed_loop` runs them. This node converts
messages through :mod:`moto_dynamics.frames` (the one SAE/REP 103 adapter): the reference is
given in ``odom`` (ENU) numbers as they stand and is mirrored into the controller's SAE axes
(``Y -> -Y``), so the bike drives the curve as written in ``odom``.

Synchronisation (``sync``):

- ``exact`` (default; the simulator, lockstep or realtime): a step runs when an IMU, an
  odometry and a joint-state sample with the same stamp have arrived (in any order), and the
  command carries that stamp. Each complete set is answered exactly once; repeated or older
  stamps are ignored (counted). This is what ``sim_node`` in lockstep waits for.
- ``latest`` (hardware drivers with unsynchronised sensors): a timer on the node clock at
  ``rate_hz`` steps with the latest sample of each; the command carries the IMU stamp.

Faults: until every sensor has delivered a sample the node publishes nothing and says which
are missing (WARN). A sensor silent for more than ``stale_timeout`` (node clock, so sim time
works), a sample with NaN/Inf or a controller error gives a safe command (steering held:
zero steer rate; both wheel speeds ramping down from the last estimated speed at
``brake_decel``) and an ERROR diagnostic; the controller restarts from the estimate with the
next good sample set. An ``/odom`` position step that the measured speed cannot make
(:class:`_JumpCheck`) rejects the set the same way, with a WARN naming the jump. Liveness
(:mod:`moto_sim_node.runtime.liveness`): a steady-clock watchdog reports a plant silent for
``plant_timeout`` wall seconds (also on sim time, whose clock stops with a dead sim); a
sample stamped well before the newest of its topic starts a new epoch (a restarted sim:
restart at once); samples of one topic from two live writers are refused (safe commands, an
ERROR naming the topic and its publisher count). Whenever the controller restarts from a
measurement it re-engages (:mod:`moto_control.reengage`): tau, or the tracking time base,
from the point of the reference nearest the bike, ahead. A reference
that is not C^4 or is infeasible for the bike, or a bad gain, stops the node at start-up
with a message naming the parameter (exit code 1).

Live tuning: the parameters of :data:`~moto_sim_node.runtime.parameters.CONTROLLER_LIVE_PARAMETERS`
(gains, limits, estimator noises, timeouts) can be set while the node runs (``ros2 param
set``); :meth:`ControllerNode._on_set_parameters` validates the set through the start-up
validation (:meth:`ControllerNode._configure`) and the new configuration is swapped in
between two steps. The others are read-only and their descriptors say so.
"""

import dataclasses
from dataclasses import dataclass
import functools
import gc
import math
import struct
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, PoseStamped
from moto_control.eic import BikeState, eic_init, EIC_PRESETS, eic_step, EICConfig, EICFlags
from moto_control.eic import eic_step_function, EICGains
from moto_control.envelope import check_envelope, load_envelope
from moto_control.errors import EnvelopeError, MotoControlError
from moto_control.estimator import (estimator_init, estimator_update, EstimatorConfig,
                                    euler_rates, SensorReading)
from moto_control.identification.excitation import Excitation, excitation_command
from moto_control.identification.model_check import ModelCheck, ModelCheckConfig
from moto_control.reengage import acquire, KEEP_RADIUS
from moto_control.references import anchored, build_reference, check_reference
from moto_control.references import parse_reference_text, ReferenceLimits, StopLine
from moto_control.velocity_field import JERK_SOURCES, VelocityFieldGains, vf_step
from moto_dynamics import frames
from moto_dynamics.errors import MotoDynamicsError
from moto_dynamics.params import load_params, resolve_config_file
from nav_msgs.msg import Odometry, Path
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

from .errors import EnvelopeRefusal, StartupError
from .logic import supervisor as sv
from .logic.health import ActuatorMonitor, ActuatorMonitorConfig, ImuMonitor
from .msgs import cdr
from .msgs.contract import (TOPIC_COMMAND, TOPIC_CONTROLLER_STATE, TOPIC_DIAGNOSTICS, TOPIC_ESTOP,
                            TOPIC_IMU, TOPIC_JOINT_STATES, TOPIC_ODOM, TOPIC_REFERENCE,
                            TOPIC_REFERENCE_PATH)
from .runtime.declare import declare_table
from .runtime.diagnostics import deadline_monitor, deadline_status, log_deadline
from .runtime.liveness import PlantStreams
from .runtime.parameters import (CONTROLLER_LIVE_PARAMETERS, CONTROLLER_PARAMETERS,
                                 CONTROLLER_READ_ONLY_NOTE)
from .runtime.publish_guard import PublishGuard
from .runtime.qos import (command_publisher, DIAGNOSTICS_QOS, LATCHED_QOS, sensor_subscription,
                          stream_publisher)
from .runtime.start import refuse_undeclared, run_node

__all__ = ['ControllerNode', 'ControllerNodeConfig', 'main', 'NODE_NAME', 'STATE_NAMES',
           'LIMIT_FLAGS']

NODE_NAME = 'controller_node'
COMMAND_NAMES = ['steering', 'front_wheel', 'rear_wheel']
#: ``/moto/command`` names of a bike with a passive front wheel (no front actuator).
ACTUATED_NAMES = ['steering', 'rear_wheel']
# relative names, resolved in the node's namespace (-r __ns:=/bike1 moves the whole bike)
#: the operator's inputs (docs/interface.md): the arm service and the latched e-stop
SERVICE_ARM = 'moto/arm'
#: moto/estop: reliable, transient local, depth 1 (a late-joining controller gets it)
ESTOP_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: the diagnostic level of each supervisor state (a stop for a fault is raised to ERROR)
_STATE_LEVEL = {sv.DISARMED: DiagnosticStatus.OK, sv.ARMED: DiagnosticStatus.OK,
                sv.ENGAGED: DiagnosticStatus.OK, sv.DEGRADED: DiagnosticStatus.WARN,
                sv.STOPPING: DiagnosticStatus.WARN, sv.FALLEN: DiagnosticStatus.ERROR}
#: gain of the steering centring (``straight`` and ``brake``): steer rate = -k steer [1/s]
_CENTRE_GAIN = 5.0
SENSOR_TOPICS = (TOPIC_IMU, TOPIC_ODOM, TOPIC_JOINT_STATES)
#: ``/moto/controller_state`` entries, REP 103 signs (roll positive right side down, lateral
#: and steer-like quantities positive left), reference point in ``odom``
STATE_NAMES = ('phi_e [rad]', 'L_phi_e [rad/s]', 'tau [s]', 'tau_dot [1]', 'ref_x [m]',
               'ref_y [m]', 'a_rx_cmd [m/s^2]', 'a_ry_cmd [m/s^2]', 'omega_sigma [1/s]',
               'slip_front_cmd [1]', 'slip_rear_cmd [1]', 'roll_est [rad]', 'v_rx_est [m/s]',
               'limits_bound [1]', 'step_us [us]')
#: :class:`~moto_control.eic.EICFlags` that mean a limit bound (reported): ``remark3`` (the
#: allocation in use) and ``low_speed`` (the start-up blend) are operating modes, not limits.
#: ``limits_bound [1]`` of the controller state is the bit mask ``sum(2^i)`` over this tuple.
LIMIT_FLAGS = tuple(f for f in EICFlags._fields if f not in ('remark3', 'low_speed'))
_LIMIT_INDEX = tuple(EICFlags._fields.index(f) for f in LIMIT_FLAGS)
_IMU, _ODOM, _JOINTS = 0, 1, 2
_NS = 1_000_000_000
_OK, _WARN, _ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
#: most incomplete sample sets kept while waiting for their other topics (``sync: exact``)
_MAX_PENDING = 64
#: /odom plausibility (_JumpCheck): position margin [m], speed margin [m/s], the speed no
#: bike reaches (a larger measured one counts as this) [m/s], and the consecutive consistent
#: samples after a jump that are accepted as the new track
_JUMP_MARGIN = 1.0
_JUMP_SPEED_MARGIN = 5.0
_MAX_SPEED = 100.0
_JUMP_REBASE = 5

# name, default, description, (lo, hi) or None: one table with the scenario check
_PARAMS = CONTROLLER_PARAMETERS


@dataclass(frozen=True)
class ControllerNodeConfig:
    """The node's parameters, copied once at start-up."""

    mode: str
    sync: str
    rate_hz: float              #: [Hz]
    eic: EICConfig
    vf: VelocityFieldGains
    est: EstimatorConfig
    stale_timeout: float        #: [s]
    brake_decel: float          #: [m/s^2]
    diagnostics_period: float   #: [s]
    wheel_radius: float         #: [m]
    supervisor: sv.SupervisorConfig     #: arming, stop, fall, faults
    speed_cap: float            #: [m/s]
    stop_decel: float           #: [m/s^2]
    stall_time: float           #: [s]


class _SaeView:
    """A reference given in ENU numbers, seen in the controller's SAE axes (Y mirrored)."""

    def __init__(self, traj):
        self.traj = traj
        self.last_t = None            # the time of the last evaluate() [s]
        self.last_enu = None          # its ENU derivatives (the reference point for /moto)

    def evaluate(self, t: float) -> np.ndarray:
        self.last_t, self.last_enu = t, self.traj.evaluate(t)
        return frames.planar_derivatives_from_ros(self.last_enu)

    def point_enu(self, t: float):
        """Return the ENU position at ``t`` (from the last evaluation when it was at t)."""
        return self.last_enu[0] if t == self.last_t else self.traj.evaluate(t)[0]


def _stamp_ns(msg) -> int:
    return msg.header.stamp.sec * _NS + msg.header.stamp.nanosec


def _reading(imu: Imu, odom: Odometry, js: JointState) -> SensorReading:
    """Convert one sample set (ROS) to the estimator's SAE reading; raise ValueError if bad."""
    q = imu.orientation
    roll, yaw_imu = frames.quaternion_to_roll_yaw((q.x, q.y, q.z, q.w))
    qo = odom.pose.pose.orientation
    _, yaw_odom = frames.quaternion_to_roll_yaw((qo.x, qo.y, qo.z, qo.w))
    X, Y = frames.position_from_ros(odom.pose.pose.position.x, odom.pose.pose.position.y)
    av = imu.angular_velocity
    w = frames.vector_from_ros((av.x, av.y, av.z))
    names = js.name
    try:
        i_s, i_f, i_r = (names.index(n) for n in COMMAND_NAMES)
        steer, steer_rate = js.position[i_s], js.velocity[i_s]
        om_f, om_r = js.velocity[i_f], js.velocity[i_r]
    except (ValueError, IndexError):
        raise ValueError(f'{TOPIC_JOINT_STATES} lacks steering/front_wheel/rear_wheel '
                         f'position and velocity: {list(names)}') from None
    tw = odom.twist.twist
    z = SensorReading(
        X, Y, frames.yaw_from_ros(yaw_odom), float(tw.linear.x),
        frames.lateral_from_ros(tw.linear.y), frames.yaw_rate_from_ros(tw.angular.z),
        frames.roll_from_ros(roll), frames.yaw_from_ros(yaw_imu), float(w[0]), float(w[1]),
        float(w[2]), frames.steer_from_ros(steer), frames.steer_from_ros(steer_rate),
        float(om_f), float(om_r))
    if not math.isfinite(sum(z)):
        raise ValueError('non-finite sensor value')
    return z


def _odom_point(odom: Odometry, k: int) -> tuple:
    """Return ``(stamp [ns], x, y [m], speed [m/s], position sigma [m])`` of an odometry."""
    p, tw, cov = odom.pose.pose.position, odom.twist.twist.linear, odom.pose.covariance
    var = max(cov[0], 0.0) + max(cov[7], 0.0)
    speed = math.hypot(tw.x, tw.y)
    return (k, p.x, p.y, min(speed, _MAX_SPEED) if math.isfinite(speed) else _MAX_SPEED,
            math.sqrt(var) if math.isfinite(var) else 0.0)


def _jump(prev: tuple, cur: tuple, topic: str = '/' + TOPIC_ODOM) -> str:
    """Return why the step ``prev`` -> ``cur`` (see :func:`_odom_point`) is implausible, or ''."""
    dt = (cur[0] - prev[0]) * 1e-9
    if dt <= 0.0:
        return ''
    dist = math.hypot(cur[1] - prev[1], cur[2] - prev[2])
    allowed = ((max(prev[3], cur[3]) + _JUMP_SPEED_MARGIN) * dt + _JUMP_MARGIN
               + 6.0 * (prev[4] + cur[4]))
    if dist <= allowed:
        return ''
    return (f'{topic} position jumped {dist:.4g} m in {dt:.4g} s; the measured speed '
            f'allows {allowed:.3g} m')


class _JumpCheck:
    """
    Plausibility of the ``/odom`` position: a step that the measured speed cannot make.

    A step from the last accepted sample longer than ``(v + _JUMP_SPEED_MARGIN) dt +
    _JUMP_MARGIN + 6 (sigma_prev + sigma_now)`` is implausible (``v``: the larger measured
    speed of the two samples, at most ``_MAX_SPEED``; sigma from the pose covariance). After a
    real jump (a sim ``~/reset``, a re-initialised localisation) :data:`_JUMP_REBASE`
    consecutive samples that are plausible with each other become the new track.
    """

    def __init__(self, topic: str = '/' + TOPIC_ODOM):
        self.topic = topic      # the resolved odometry topic (named in the messages)
        self.ref = None         # the last accepted sample (_odom_point)
        self.track = []         # consecutive rejected samples, plausible with each other

    def check(self, odom: Odometry, k: int) -> tuple:
        """Return ``(problem, rebased)``: why the sample is rejected ('' if accepted)."""
        cur = _odom_point(odom, k)
        problem = _jump(self.ref, cur, self.topic) if self.ref is not None else ''
        if not problem:
            self.ref, self.track = cur, []
            return '', False
        if self.track and _jump(self.track[-1], cur, self.topic):
            self.track = []
        self.track.append(cur)
        if len(self.track) >= _JUMP_REBASE:
            self.ref, self.track = cur, []
            return problem, True
        return problem, False


class ControllerNode(Node):
    """Thin ROS wrapper around the moto_control estimator, velocity field and EIC step."""

    #: the parameters it declares (``declare_table``; ``--help`` lists them)
    PARAMETERS = _PARAMS

    def __init__(self, **kwargs):
        """
        Declare, validate and copy the parameters; build the reference; wire the topics.

        :param kwargs: passed to :class:`rclpy.node.Node` (e.g. ``context``,
            ``parameter_overrides``)
        :raises StartupError: a parameter, the reference or a gain is invalid (named)
        """
        super().__init__(NODE_NAME, **kwargs)
        try:
            self._setup()
        except BaseException:
            self.destroy_node()
            raise

    # ------------------------------------------------------------------ set-up
    def _setup(self) -> None:
        # mode, sync and reference_anchor are checked against their choices here
        v = declare_table(self, self.PARAMETERS, read_only_note=CONTROLLER_READ_ONLY_NOTE)
        refuse_undeclared(self)     # a typo such as ratehz:=50.0 is not ignored silently
        self._deadline = deadline_monitor(self)
        self._eval_every = max(1, int(round(v['rate_hz'] / v['evaluation_rate_hz']))) \
            if v['evaluation_rate_hz'] > 0 else 1
        try:
            model = load_params(v['params_file'])
            self._envelope = load_envelope(v['params_file'])
        except (MotoDynamicsError, EnvelopeError) as exc:
            raise StartupError('params_file', str(exc)) from None
        self.cfg = self._configure(v, model)
        self._values, self._model, self._next_cfg = v, model, None    # for live sets
        self._pending_live = 0
        dt = self.cfg.est.dt
        self._envelope_check = bool(v['envelope_check'])
        self._params_file = v['params_file']
        self.traj = self._build_reference(v['reference'], v['reference_file'], model)
        self.ref_sae = _SaeView(self.traj)

        # QoS by role (runtime.qos, docs/qos.md): sync exact answers a lockstep sim and
        # must lose nothing (reliable KEEP_ALL); sync latest is the hardware mode: best-effort
        # sensor subscriptions match reliable and best-effort drivers, and the command is
        # KEEP_LAST with a small depth, so no reader can hold the controller up
        lossless = self.cfg.sync == 'exact'
        # diagnostics name topics fully resolved (/bike1/odom under -r __ns:=/bike1)
        self._sensor_names = tuple(self.resolve_topic_name(t) for t in SENSOR_TOPICS)
        self._guard = PublishGuard(self)
        self._pub_cmd = self.create_publisher(JointState, TOPIC_COMMAND,
                                              command_publisher(lossless))
        self._pub_path = self.create_publisher(Path, TOPIC_REFERENCE_PATH, LATCHED_QOS)
        self._pub_ref = self.create_publisher(PointStamped, TOPIC_REFERENCE,
                                              stream_publisher(lossless))
        self._pub_state = self.create_publisher(JointState, TOPIC_CONTROLLER_STATE,
                                                stream_publisher(lossless))
        self._pub_diag = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS,
                                               DIAGNOSTICS_QOS)
        self._clock = self.get_clock()
        self._latest = [None, None, None]        # last message of each sensor topic
        self._rx_ns = [None, None, None]         # node-clock time it arrived
        self._pending = {}                       # stamp -> [imu, odom, joints] (sync exact)
        self._answered = None                    # stamp of the last answered sample set
        self._last_k = None
        self._timer_ns = None                    # node clock of the last wake-up (latest)
        self._wake_late = 0.0                    # how late this wake-up came [s]
        self._used = (None, None, None)          # sample stamps of the last update [ns]
        self._period_mismatch = 0
        self._est = None
        self._st = None
        self._tau = 0.0
        self._t0_ns = None
        self._v_last = None          # last estimated forward speed [m/s]
        self._safe = None            # (start time [s], speed at start [m/s]) while safe
        self._jumps = _JumpCheck(self._sensor_names[_ODOM])   # /odom plausibility
        # the safety supervisor (moto_sim_node.logic.supervisor) and the health monitors
        self._sup = sv.SupervisorState()
        self._inputs = None                      # the last sv.Inputs (for moto/arm)
        self._imu_mon = ImuMonitor()
        self._act_mon = ActuatorMonitor(ActuatorMonitorConfig(
            model.tau_steer, model.steer_rate_max, model.steer_max, model.tau_wheel, model.r))
        # identification: the excitation ride's signals (added while riding) and the online
        # model check (moto_control.identification; docs/identification.md)
        self._exc = None
        if v['excitation'] > 0.0:
            try:
                self._exc = Excitation(
                    steer_rate_rms=v['excitation'], speed_step=v['excitation_speed_step'],
                    f_min=v['excitation_f_min'], f_max=v['excitation_f_max'],
                    t_on=v['excitation_start'], v_full=v['excitation_v_full'],
                    t_off=(v['excitation_start'] + v['excitation_duration']
                           if v['excitation_duration'] > 0.0 else 1e9))
            except MotoControlError as exc:
                raise StartupError('excitation', str(exc)) from None
        self._t_engaged = None                   # node time of the engagement [s]
        self._mcheck = ModelCheck(ModelCheckConfig(warn=v['model_check_warn']),
                                  1.0 / v['rate_hz'], model.r) if v['model_check'] else None
        self._mismatch = None                    # the model check's last answer
        self._model_vec = model.to_array()
        if self._mcheck is not None:             # compiled now, not in the control loop
            self._mcheck.warm_up(self._model_vec)
        self._anchor_bike = v['reference_anchor'] == 'bike'
        self._traj_written = self.traj           # the reference as written (not anchored)
        self._line = None                        # (_SaeView of the StopLine, its t0 [ns])
        self._dr = None                          # dead-reckoned (X, Y), SAE, odometry lost
        self._carry = None                       # carried steer angle, encoders lost
        self._brake = None                       # (t0 [s], v0 [m/s]) of a centred brake
        self._last_cmd = (0.0, 0.0, 0.0)         # the last command, SAE
        self._xb = None                          # the last estimate
        self._step_ns = None                     # node clock of the last step (stalls)
        self._transition_s = 0.0                 # wall time of the last transition [s]
        self._interval = [None, None, None]      # typical arrival interval per topic [s]
        # diagnostics: the standing condition, latched events, per-period limit counts
        self._cond = (_WARN, 'waiting', 'waiting for the first sample of: '
                      + ', '.join(self._sensor_names))
        self._events = {}
        self._reported = set()
        self._pub_level = None
        self._pub_kind = None
        self._last_diag_ns = None
        self._period_steps = 0
        self._period_limited = 0
        self._period_flags = [0] * len(LIMIT_FLAGS)
        self._counts = {'steps': 0, 'safe_commands': 0, 'bad_samples': 0,
                        'implausible_samples': 0, 'controller_errors': 0, 'limited_steps': 0,
                        'ignored_stamps': 0, 'commands_not_published': 0, 'live_sets': 0,
                        'reengagements': 0, 'epochs': 0, 'silent_plant': 0,
                        'mixed_streams': 0, 'stalls': 0, 'imu_jumps': 0}
        # the per-step messages serialized by moto_sim_node.msgs.cdr (rclpy's conversion of message
        # objects cost more than their delivery)
        self._front_passive = bool(self.cfg.eic.params.front_passive)
        self._cmd_w = cdr.JointStateWriter(
            '', ACTUATED_NAMES if self._front_passive else COMMAND_NAMES, position=False)
        self._state_w = cdr.JointStateWriter('', STATE_NAMES, velocity=False)
        self._ref_w = cdr.PointStampedWriter('odom')

        self._eic_step = self._compiled_eic_step(dt)
        sensor_qos = sensor_subscription(lossless)
        # liveness (moto_sim_node.runtime.liveness): a wall-clock watchdog, epochs, two plants.
        # The callbacks take rclpy's MessageInfo (the writers' sequence numbers)
        self._streams = PlantStreams(self._sensor_names, v['plant_timeout'])
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._mixed = None               # [(topic, publishers)] while two plants interleave
        self._silent_diag_ns = None      # steady time of the last diagnostic while silent
        # taken serialized and read by moto_sim_node.msgs.cdr into light objects with the same
        # fields (rclpy's conversion to message objects cost more than the delivery)
        cb = self._on_serialized
        self.create_subscription(Imu, TOPIC_IMU, functools.partial(cb, _IMU, cdr.read_imu),
                                 sensor_qos, raw=True)
        self.create_subscription(Odometry, TOPIC_ODOM,
                                 functools.partial(cb, _ODOM, cdr.read_odometry), sensor_qos,
                                 raw=True)
        self.create_subscription(JointState, TOPIC_JOINT_STATES,
                                 functools.partial(cb, _JOINTS, cdr.read_joint_state),
                                 sensor_qos, raw=True)
        self.create_timer(min(0.25, 0.25 * v['plant_timeout']), self._on_watchdog,
                          clock=self._steady)
        # the operator (docs/interface.md): arm / disarm, and the latched e-stop
        self.create_service(SetBool, SERVICE_ARM, self._on_arm)
        self.create_subscription(Bool, TOPIC_ESTOP, self._on_estop, ESTOP_QOS)
        self._publish_path()
        # sync latest steps on this timer; sync exact steps on the samples and the timer only
        # watches for stale sensors (a quarter of the rate is plenty, and cheaper in lockstep)
        period = dt if self.cfg.sync == 'latest' else min(4.0 * dt, 0.5 * v['stale_timeout'])
        self.create_timer(max(period, dt), self._on_timer)
        # live tuning (ros2 param set) of CONTROLLER_LIVE_PARAMETERS; the rest are read-only
        self.add_on_set_parameters_callback(self._on_set_parameters)
        sup = self.cfg.supervisor
        self.get_logger().info(
            f'{self.cfg.mode} on {self.traj.name} (sync {self.cfg.sync}, '
            f'{self.cfg.rate_hz:g} Hz); waiting for {", ".join(self._sensor_names)}; '
            + ('arms itself (auto_arm)' if sup.auto_arm else
               f'disarmed: arm with the {self.resolve_service_name(SERVICE_ARM)} service '
               '(bike_operator arm)')
            + f'; engages at {sup.v_engage:.2f} m/s, speed cap {self.cfg.speed_cap:.2f} m/s, '
            f'fallen past {math.degrees(sup.fall_roll):.0f} deg of roll')

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        """
        Validate a live set as at start-up (:meth:`_configure`); apply it before the next step.

        rclpy has checked the descriptors (read-only, type, range) already. The set is applied
        whole or not at all: :meth:`_apply_live` swaps the configuration at the start of the
        next step or timer tick, never inside one. A refusal names the parameter and why.
        """
        values = dict(self._values)
        for prm in parameters:
            if prm.name not in values:
                continue                     # use_sim_time and rclpy's own
            if prm.name not in CONTROLLER_LIVE_PARAMETERS:     # read_only catches it first
                return SetParametersResult(successful=False, reason=(
                    f'parameter {prm.name!r} is read-only{CONTROLLER_READ_ONLY_NOTE}'))
            values[prm.name] = prm.value
        try:
            cfg = self._configure(values, self._model)
        except StartupError as exc:
            return SetParametersResult(successful=False, reason=f'refused: {exc}')
        self._values, self._next_cfg = values, cfg
        self._pending_live += 1          # sets accepted before the next step: each counts
        changed = ', '.join(f'{p.name} = {p.value}' for p in parameters if p.name in values)
        if changed:
            self.get_logger().info(f'live set accepted: {changed} (applied at the next step)')
        return SetParametersResult(successful=True)

    def _apply_live(self) -> None:
        """Swap in a configuration accepted by :meth:`_on_set_parameters` (between steps)."""
        cfg, self._next_cfg = self._next_cfg, None
        if cfg is not None:
            self.cfg = cfg
            self._counts['live_sets'] += self._pending_live
            self._pending_live = 0

    def _configure(self, v: dict, model) -> ControllerNodeConfig:
        """
        Return the configuration of the parameter values ``v``; refuse a bad set (named).

        The one validation of start-up and of a live ``ros2 param set``
        (:meth:`_on_set_parameters`).

        :raises StartupError: a value, a combination or a gain set is invalid
        """
        dt = 1.0 / v['rate_hz']
        if v['jerk_source'] not in JERK_SOURCES:
            raise StartupError('jerk_source', f'must be one of {list(JERK_SOURCES)}, got '
                                              f"{v['jerk_source']!r}")
        if v['eic_preset'] not in EIC_PRESETS:
            raise StartupError('eic_preset', f'must be one of {sorted(EIC_PRESETS)}, got '
                                             f"{v['eic_preset']!r}")
        over = {k: v[k] for k in ('lock_fraction', 'v_blend_width', 'v_lat_lo', 'v_lat_hi',
                                  'slip_margin', 'int_boost', 'v_int_lo', 'v_int_hi',
                                  'v_filter_lo', 'v_filter_hi', 'v_tau_lo')
                if v[k] > 0.0}
        for k in ('steer_filter_tau', 'steer_filter_tau_fast', 'roll_rate_max'):
            if v[k] >= 0.0:
                over[k] = v[k]
        try:
            eic = EICConfig.preset(v['eic_preset'], params=model, **over)
        except MotoControlError as exc:
            raise StartupError(next(iter(over), 'eic_preset'), str(exc)) from None
        if eic.v_lat_hi <= eic.v_lat_lo:
            raise StartupError('v_lat_hi', f'v_lat_hi = {eic.v_lat_hi:g} m/s must exceed '
                                           f'v_lat_lo = {eic.v_lat_lo:g} m/s')
        gains = self._gains(v, eic.gains, model, dt)
        eic = dataclasses.replace(eic, gains=gains)
        try:
            vf = VelocityFieldGains(beta1=v['beta1'], beta2=v['beta2'], k_f=v['field_gain'],
                                    length_scale=v['length_scale'],
                                    v_max=v['path_v_max'] or math.inf,
                                    jerk_feedforward=v['jerk_feedforward'],
                                    jerk_source=v['jerk_source'])
        except MotoControlError as exc:    # pragma: no cover - the ranges catch it first
            raise StartupError('beta1', str(exc)) from None
        try:
            est = EstimatorConfig(dt=dt, roll=v['noise_roll'], yaw=v['noise_yaw'],
                                  gyro=v['noise_gyro'], velocity=v['noise_velocity'])
        except MotoControlError as exc:    # pragma: no cover - the ranges catch it first
            raise StartupError('noise_roll', str(exc)) from None
        env = self._envelope
        cap = v['speed_cap'] or env.v_max
        v_engage = env.v_min if v['engage_speed'] < 0.0 else v['engage_speed']
        fall = v['fall_roll'] or min(env.phi_cap + math.radians(10.0), model.roll_limit)
        try:
            sup = sv.SupervisorConfig(
                v_engage=v_engage, v_drop=min(v_engage, env.v_star), v_end=env.v_min,
                fall_roll=fall, stop_hold_time=v['stop_hold_time'],
                odom_loss_timeout=v['odom_loss_timeout'],
                encoder_loss_timeout=v['encoder_loss_timeout'], auto_arm=v['auto_arm'])
        except ValueError as exc:     # pragma: no cover - the ranges catch it first
            raise StartupError('engage_speed', str(exc)) from None
        vf = dataclasses.replace(vf, v_cap=cap)
        return ControllerNodeConfig(v['mode'], v['sync'], v['rate_hz'], eic, vf, est,
                                    v['stale_timeout'], v['brake_decel'],
                                    v['diagnostics_period'], model.r, sup, cap,
                                    v['stop_decel'], v['stall_time'])

    @staticmethod
    def _gains(v: dict, preset: EICGains, model, dt: float) -> EICGains:
        """Return the preset's gains with the nonzero parameters on top; refuse bad sets."""
        g = {k: (v[k] if v[k] > 0.0 else getattr(preset, k))
             for k in ('b1', 'b2', 'b3', 'a1', 'a2', 'beta')}
        b1, b2, b3 = g['b1'], g['b2'], g['b3']
        if not b3 * b2 > b1:
            raise StartupError('b1', f'b1 = {b1:g} needs b1 < b2 b3 = {b2:g} * {b3:g} = '
                                     f'{b2 * b3:g}: s^3 + b3 s^2 + b2 s + b1 of (51) is not '
                                     'Hurwitz (Routh)')
        # the inverter (61) is integrated by explicit Euler: stable while beta dF/dphi dt < 2,
        # with dF/dphi >= g sec^2(phi_e) up to the equilibrium-roll clamp
        phi_max = EICConfig.phi_e_max
        dF = model.g / math.cos(phi_max) ** 2
        if not g['beta'] * dF * dt < 2.0:
            raise StartupError('beta', f"beta = {g['beta']:g} rad s/m is unstable at "
                                       f'{1.0 / dt:g} Hz: explicit Euler of (61) needs beta '
                                       f'g sec^2(phi_e_max) dt < 2, i.e. beta < '
                                       f'{2.0 / (dF * dt):.3g}')
        try:
            return EICGains(**g)
        except MotoControlError as exc:    # pragma: no cover - the checks above come first
            raise StartupError('b1', str(exc)) from None

    def _build_reference(self, text: str, ref_file: str, model):
        """Return the reference trajectory (ENU numbers); refuse a bad or infeasible one."""
        name = 'reference_file' if ref_file else 'reference'
        try:
            if ref_file:
                import yaml
                p = resolve_config_file(ref_file, 'scenarios')     # a name, or ~ expanded
                if not p.is_file():
                    raise StartupError(name, f'no such file {p}')
                try:
                    data = yaml.safe_load(p.read_text())
                except (OSError, yaml.YAMLError) as exc:
                    raise StartupError(name, f'cannot read {p}: {" ".join(str(exc).split())}'
                                       ) from None
                if not isinstance(data, dict) or 'reference' not in data:
                    raise StartupError(name, f'{p} has no reference: section')
                spec = data['reference']
                if isinstance(spec, str):
                    spec = {'type': spec}
            else:
                spec = parse_reference_text(text)
            traj = build_reference(spec)
            mode = 'path' if self.cfg.mode == 'path_following' else 'tracking'
            check_reference(traj, ReferenceLimits.from_params(model), mode=mode)
        except MotoControlError as exc:
            raise StartupError(name, f'refused: {exc}') from None
        if mode == 'tracking':      # path following is slowed to the cap by the field
            ts = np.linspace(0.0, float(traj.span), 4001)
            vel = traj.evaluate_many(ts)[:, 1, :]
            sp = np.hypot(vel[:, 0], vel[:, 1])
            i = int(np.argmax(sp))
            if sp[i] > self.cfg.speed_cap * (1.0 + 1e-9):
                raise StartupError(name, f'refused: the tracking reference asks '
                                         f'{sp[i]:.2f} m/s at t = {ts[i]:.2f} s, over '
                                         f'speed_cap {self.cfg.speed_cap:.2f} m/s')
        if self._envelope_check:
            try:
                check_envelope(traj, load_envelope(self._params_file), mode,
                               v_path_max=self.cfg.vf.v_max)
            except EnvelopeError as exc:
                raise EnvelopeRefusal(name, f'refused: {exc} (envelope: python -m '
                                            f'moto_control.envelope {self._params_file}; '
                                            'envelope_check:=false to run it anyway)') from None
        return traj

    def _publish_path(self) -> None:
        msg = Path()
        msg.header.frame_id = 'odom'
        msg.header.stamp = self._clock.now().to_msg()
        span = float(self.traj.span)
        n = int(min(max(200, span / 0.05), 5000))
        pts = self.traj.evaluate_many(np.linspace(0.0, span, n + 1))[:, 0, :]
        for x, y in pts.tolist():
            ps = PoseStamped()
            ps.header.frame_id = 'odom'
            ps.pose.position.x = x
            ps.pose.position.y = y
            ps.pose.orientation.w = 1.0
            msg.poses.append(ps)
        self._guard.publish(self._pub_path, msg)

    def _compiled_eic_step(self, dt: float):
        """
        Return the EIC step to run: the compiled one (moto_control.eic.compiled), warmed up.

        The plain-Python eic_step is the reference (test_eic_jit.py: the same commands to
        1e-9); it runs instead when numba is off (``MOTO_NO_JIT``), eic_jit does not know
        the configuration, or the warm-up call fails.
        """
        step = eic_step_function()
        if step is eic_step:
            return step
        try:        # the first call loads (or compiles) the machine code: not in a deadline
            xb = BikeState(0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0)
            step(self.cfg.eic, eic_init(self.cfg.eic, xb), xb, self.ref_sae.evaluate(0.0), dt)
        except Exception as exc:    # noqa: B902 - any failure: the reference runs instead
            self.get_logger().warning(f'the compiled EIC step failed its warm-up ({exc}); '
                                      'running the plain-Python one')
            return eic_step
        return step

    # ------------------------------------------------------------------ samples
    def _on_serialized(self, i: int, read, data: bytes, info) -> None:
        """Read a serialized sensor sample (``read``: a moto_sim_node.msgs.cdr reader), then on."""
        try:
            msg = read(data)
        except (struct.error, IndexError, UnicodeDecodeError, ValueError) as exc:
            self.get_logger().error(f'{self._sensor_names[i]}: a malformed message '
                                    f'({len(data)} bytes: {exc}); dropped',
                                    throttle_duration_sec=5.0)
            return
        self._on_sample(i, msg, info)

    def _on_sample(self, i: int, msg, info) -> None:
        """Take a sensor sample with its rclpy MessageInfo (liveness), then :meth:`_on`."""
        jump = self._streams.sample(i, _stamp_ns(msg), self._steady.now().nanoseconds, info)
        if jump:
            self._new_epoch(i, jump)
        if self._streams.silent:
            self._streams.silent = False
            self.get_logger().info('plant samples again: the controller restarts from them')
        self._on(i, msg)

    def _on(self, i: int, msg) -> None:
        now = self._clock.now().nanoseconds
        last = self._rx_ns[i]
        if last is not None and now > last:        # the topic's typical interval (EMA)
            iv, d = self._interval[i], (now - last) * 1e-9
            self._interval[i] = d if iv is None else iv + 0.05 * (min(d, 4.0 * iv) - iv)
        self._latest[i] = msg
        self._rx_ns[i] = now
        if self.cfg.sync != 'latest':
            pass            # a simulator's samples (a noise-free one repeats payloads)
        elif i == _IMU:
            self._imu_health(msg)
        elif i == _ODOM and self._latest[_IMU] is not None and self._xb is not None \
                and self._xb.v_rx > self.cfg.supervisor.v_rest:
            imu = self._latest[_IMU]
            q, w = imu.orientation, imu.angular_velocity
            roll, _ = frames.quaternion_to_roll_yaw((q.x, q.y, q.z, q.w))
            self._imu_mon.odometry(now * 1e-9, w.y * math.sin(roll) + w.z * math.cos(roll),
                                   msg.twist.twist.angular.z)
        if self.cfg.sync != 'exact':
            return
        k = _stamp_ns(msg)
        if self._answered is not None and k <= self._answered:
            self._counts['ignored_stamps'] += 1       # a repeated or late sample
            return
        pending = self._pending
        s = pending.get(k)
        if s is None:
            if len(pending) >= _MAX_PENDING:
                del pending[min(pending)]
            s = pending[k] = [None, None, None]
        s[i] = msg
        if s[0] is None or s[1] is None or s[2] is None:
            if self._answered is None:
                missing = [self._sensor_names[j] for j in range(3) if self._latest[j] is None]
                self._condition(_WARN, 'waiting', (
                    'waiting for the first sample of: ' + ', '.join(missing)) if missing
                    else 'waiting for a complete sample set (the same stamp on every topic)')
            return
        for old in [j for j in pending if j <= k]:
            del pending[old]
        self._answered = k
        self._step(s[0], s[1], s[2])

    def _imu_health(self, imu) -> None:
        """Feed an IMU sample to the monitor (frozen, roll against gyro, jumps)."""
        q, w, a = imu.orientation, imu.angular_velocity, imu.linear_acceleration
        payload = (q.x, q.y, q.z, q.w, w.x, w.y, w.z, a.x, a.y, a.z)
        roll, _ = frames.quaternion_to_roll_yaw((q.x, q.y, q.z, q.w))
        moving = self._xb is not None and self._xb.v_rx > self.cfg.supervisor.v_rest
        fault = self._imu_mon.fault
        jump = self._imu_mon.sample(_stamp_ns(imu), payload, roll, w.x, moving)
        if jump:
            self._counts['imu_jumps'] += 1
            self.get_logger().warning(jump)
            self._event(_WARN, jump)
        if self._imu_mon.fault and not fault:
            self.get_logger().error(self._imu_mon.fault)

    def _new_epoch(self, i: int, jump: float) -> None:
        """Start a new epoch (time jumped back): forget answered stamps, restart, re-engage."""
        self._answered = None
        self._pending = {}
        self._last_k = None
        self._est = None
        self._jumps = _JumpCheck(self._sensor_names[_ODOM])
        self._last_diag_ns = None
        self._rx_ns = [None, None, None]
        self._latest = [None, None, None]
        if self.cfg.mode == 'tracking':
            self._t0_ns = None
        self._counts['epochs'] += 1
        text = (f'{self._sensor_names[i]}: the plant time jumped back {jump:.3f} s: a new '
                'epoch (a restarted plant?); the controller restarts and re-engages')
        self.get_logger().warning(text)
        self._event(_WARN, text)

    def _on_watchdog(self) -> None:
        """Wall-clock watchdog (steady clock): a silent plant, two plants' streams."""
        now = self._steady.now().nanoseconds
        mixed = self._streams.mixed(now, self.count_publishers)
        if mixed and mixed != self._mixed:
            self._counts['mixed_streams'] += 1
            self.get_logger().error('two plants on this domain: ' + self._mixed_text(mixed))
        elif self._mixed and not mixed:
            self.get_logger().info('one plant again: the controller restarts from its samples')
        self._mixed = mixed or None
        if self._mixed:
            self._condition(_ERROR, 'mixed', self._mixed_text(self._mixed))
            self._safe_for_newest()
        gap = self._streams.silent_for(now)
        if not gap or self._cond[1] == 'stale' or self._xb is None:
            return              # (before the first step the plant is not running yet)
        text = (f'the plant is silent: no sample on {", ".join(self._sensor_names)} for '
                f'{gap:.1f} s wall (plant_timeout {self._streams.plant_timeout:g} s; node '
                f'clock at {self._clock.now().nanoseconds * 1e-9:.3f} s); safe command '
                '(steering held, braking)')
        if not self._streams.silent:
            self._streams.silent = True
            self._counts['silent_plant'] += 1
            self.get_logger().error(text)
            # the safe state: the next sample set restarts and re-engages. A safe command
            # goes out for a set not answered yet (sync exact answers each stamp once) or,
            # sync latest, at once (a plant whose sensors died may still hear commands)
            if self._safe is None:
                v = self._v_last if self._v_last is not None else 0.0
                self._safe = (self._clock.now().nanoseconds * 1e-9, max(v, 0.0))
            self._safe_for_newest()
            self._condition(_ERROR, 'silent', text)
            self._silent_diag_ns = now
        elif now - self._silent_diag_ns >= self.cfg.diagnostics_period * _NS:
            self._cond = (_ERROR, 'silent', text)
            self._publish_diag(periodic=False)
            self._silent_diag_ns = now

    def _mixed_text(self, mixed) -> str:
        return ("two plants' streams: " + ', '.join(
            f'{t} has {n} publishers whose samples interleave' for t, n in mixed)
            + '; refusing to mix them: safe command (steering held, braking)')

    def _safe_for_newest(self) -> None:
        """Publish a safe command for the newest sample (each stamp answered once, exact)."""
        if any(m is None for m in self._latest):
            return
        newest = max(self._latest, key=_stamp_ns)
        k = _stamp_ns(newest)
        if self.cfg.sync == 'latest':
            self._publish_safe(self._latest[_IMU].header.stamp)
        elif self._answered is None or k > self._answered:
            self._answered = k
            for old in [j for j in self._pending if j <= k]:
                del self._pending[old]
            self._publish_safe(newest.header.stamp)

    def _on_timer(self) -> None:
        self._apply_live()
        now = self._clock.now().nanoseconds
        if self.cfg.sync == 'latest':
            # a late wake-up (the process stalled while the plant ran on) is the loop falling
            # behind even when the newest sample then looks fresh; node clock, so a paused
            # sim is no stall
            if self._timer_ns is not None:
                self._wake_late = max((now - self._timer_ns) * 1e-9 - self.cfg.est.dt, 0.0)
            self._timer_ns = now
        missing = [self._sensor_names[j] for j in range(3) if self._rx_ns[j] is None]
        stale = [self._sensor_names[j] for j in range(3) if self._rx_ns[j] is not None
                 and (now - self._rx_ns[j]) * 1e-9 > self.cfg.stale_timeout]
        if missing:
            self._condition(_WARN, 'waiting',
                            'waiting for the first sample of: ' + ', '.join(missing))
        elif self.cfg.sync == 'latest':
            # per topic (the supervisor): odometry or encoders lost degrade, the IMU stops.
            # A wake-up after a stall steps on the next tick: the samples that arrived
            # meanwhile are taken first (else they would all look stale)
            # (a silent plant is the watchdog's: nothing new to step on)
            if (self._wake_late <= self.cfg.stall_time or self._step_ns is None) \
                    and not self._streams.silent:
                self._step(self._latest[_IMU], self._latest[_ODOM], self._latest[_JOINTS])
        elif stale:
            self._condition(_ERROR, 'stale', 'stale sensors: ' + ', '.join(stale)
                            + f' (silent for more than {self.cfg.stale_timeout:g} s); safe '
                            'command (steering held, braking)')
            # sync latest: the IMU stamp, as every command. sync exact: the newest sample's
            # stamp, each answered once, so a set that completes later is not answered twice
            self._safe_for_newest()
        if self._wake_late:                     # no step took it (stale, waiting, safe)
            self._deadline.note_behind(self._wake_late)
            self._wake_late = 0.0
        if self._deadline.fresh:
            self._publish_diag(periodic=False)
        else:
            self._maybe_diag()

    # ------------------------------------------------------------------ control step
    def _step(self, imu: Imu, odom: Odometry, js: JointState) -> None:
        self._apply_live()
        t_start = time.perf_counter()
        if self._mixed:                       # two plants' streams: never mix them
            self._condition(_ERROR, 'mixed', self._mixed_text(self._mixed))
            self._publish_safe(imu.header.stamp)
            return
        try:
            z = _reading(imu, odom, js)
        except ValueError as exc:
            self._counts['bad_samples'] += 1
            self._condition(_ERROR, 'bad_sample', f'bad sensor sample ({exc}); safe command '
                            '(steering held, braking)')
            self._publish_safe(imu.header.stamp)
            return
        k = _stamp_ns(imu)
        # the odometry's own stamp (sync latest: a held sample is not a new position)
        problem, rebased = self._jumps.check(odom, _stamp_ns(odom))
        implausible = False
        if rebased:
            self.get_logger().warning(f'{problem}, but {_JUMP_REBASE} samples since agree: '
                                      'accepted as the new track; the controller restarts')
        elif problem and self.cfg.sync == 'latest' and self._xb is not None:
            # the drivers: an implausible GNSS fix is an odometry lost for this step (the
            # bike keeps balancing on dead reckoning), never steering held on a moving bike
            self._counts['implausible_samples'] += 1
            self._event(_WARN, f'implausible odometry rejected ({problem}); dead reckoning')
            implausible = True
        elif problem:
            self._counts['implausible_samples'] += 1
            self._condition(_WARN, 'implausible', f'implausible sample set rejected ({problem}); '
                            'safe command (steering held, braking)')
            self._publish_safe(imu.header.stamp)
            return
        self._check_period(k)
        dt = self.cfg.est.dt
        now = self._clock.now().nanoseconds
        lost_imu, lost_odom, lost_enc = self._losses(now)
        lost_odom = lost_odom or implausible
        if (self.cfg.sync == 'latest' and self._step_ns is not None and self._est is not None
                and (now - self._step_ns) * 1e-9 > max(self.cfg.stall_time, 2.5 * dt)):
            # the process stalled while the bike rode on: the filters and the EIC's states
            # are stale; restart both from the measured state (never catch up at full rate)
            self._counts['stalls'] += 1
            self.get_logger().warning(
                f'no control step for {(now - self._step_ns) * 1e-9:.3f} s (the process '
                'stalled): estimator and controller restart from the measured state')
            self._est = None
        self._step_ns = now
        z = self._substitute(z, lost_odom, lost_enc, dt)
        try:
            stamps = (k, _stamp_ns(odom), _stamp_ns(js))
            if self._est is None or self._safe is not None:
                xb = self._restart(z, k)
            elif self.cfg.sync == 'exact':
                self._est, xb = estimator_update(self.cfg.est, self._est, z)
            else:       # sensors at their own rates: a held part only predicts (estimator)
                used = self._used
                fresh = [a != b for a, b in zip(stamps, used)]
                ages = [0.0, max(k - stamps[1], 0) * 1e-9, max(k - stamps[2], 0) * 1e-9]
                for j, lost in ((1, lost_odom), (2, lost_enc)):
                    if lost:            # substituted (dead reckoning, carried steer): fresh
                        fresh[j], ages[j] = True, 0.0
                self._est, xb = estimator_update(self.cfg.est, self._est, z, tuple(fresh),
                                                 tuple(ages))
            self._used = stamps
        except MotoControlError as exc:
            self._controller_error(exc, imu.header.stamp)
            return
        self._xb = xb
        imu_fault = self._imu_mon.fault or (
            f'{self._sensor_names[_IMU]} stale (silent for more than '
            f'{self._timeout(_IMU):.2g} s)' if lost_imu else '')
        # the speed the supervisor goes by: the odometry's ground speed as measured (no
        # filter lag at a push-off; a wheel spinning on the stand is not speed); while the
        # odometry is lost the rear wheel's (the dead reckoning's)
        speed = z.v_rx
        inp = sv.Inputs(now * 1e-9, speed, xb.phi, imu_fault, lost_odom, lost_enc,
                        self._act_mon.fault)
        self._inputs = inp
        old = self._sup
        self._sup, dec = sv.supervise(self.cfg.supervisor, self._sup, inp)
        if dec.changed:
            t_tr = time.perf_counter()
            xb = self._transition(old, dec, xb, z, k)
            self._transition_s = time.perf_counter() - t_tr
        action = dec.action
        self._condition(self._state_level(), dec.state, f'{dec.state}: {dec.reason}')
        if action == sv.IDLE:                   # disarmed: nothing is commanded
            self._act_mon.reset()
            self._maybe_diag()
            return
        out = ref_pt = None
        tau_now, tau_dot = self._tau, 0.0
        if action in (sv.STRAIGHT, sv.BRAKE, sv.ZERO):
            cmd = self._simple_command(action, xb, now * 1e-9)
        else:
            self._brake = None
            try:
                if action == sv.RIDE and self.cfg.mode == 'path_following':
                    c, s = math.cos(xb.psi), math.sin(xb.psi)
                    Xd, Yd = c * xb.v_rx - s * xb.v_ry, s * xb.v_rx + c * xb.v_ry
                    tau_next, ref, fp = vf_step(self.ref_sae, self.cfg.vf, self._tau, xb.X,
                                                xb.Y, dt, Xd, Yd)
                    tau_dot = fp.lambda1
                    view, t_ref = self.ref_sae, self._tau
                elif action == sv.RIDE:
                    self._tau = (k - self._t0_ns) * 1e-9
                    ref = self.ref_sae.evaluate(self._tau)
                    tau_next, tau_dot = self._tau + dt, 1.0
                    view, t_ref = self.ref_sae, self._tau
                else:                           # stop, slow: the line from the bike
                    view, t0 = self._line
                    t_ref = (k - t0) * 1e-9
                    ref = view.evaluate(t_ref)
                    tau_next = self._tau
                tau_now = self._tau
                ref_pt = view.point_enu(t_ref)
                self._st, out = self._eic_step(self.cfg.eic, self._st, xb, ref, dt)
            except MotoControlError as exc:
                self._controller_error(exc, imu.header.stamp)
                return
            self._tau = tau_next
            cmd = (out.steer_rate, out.omega_f, out.omega_r)
            if self._exc is not None and action == sv.RIDE and self._t_engaged is not None:
                d_sr, d_om = excitation_command(self._exc, now * 1e-9 - self._t_engaged,
                                                self.cfg.wheel_radius, speed)
                lim = self.cfg.eic.params.steer_rate_max
                cmd = (min(max(cmd[0] + d_sr, -lim), lim), cmd[1], max(cmd[2] + d_om, 0.0))
        w_cap = self.cfg.speed_cap / self.cfg.wheel_radius      # the hard speed cap
        cmd = (cmd[0], min(cmd[1], w_cap), min(cmd[2], w_cap))
        self._last_cmd = cmd
        step_us = (time.perf_counter() - t_start) * 1e6
        stamp = imu.header.stamp
        self._publish_cmd(stamp, frames.command_from_sae(cmd))
        if self._mcheck is not None and action == sv.RIDE and not (lost_imu or lost_odom
                                                                   or lost_enc):
            self._mcheck.add(k * 1e-9, {
                'phi': z.phi, 'w_x': z.w_x, 'w_y': z.w_y, 'w_z': z.w_z, 'steer': z.steer,
                'steer_rate': z.steer_rate, 'omega_f': z.omega_f, 'omega_r': z.omega_r,
                'v_rx': z.v_rx, 'v_ry': z.v_ry}, cmd)
        if (out is not None and self.cfg.sync == 'latest' and self._values['actuator_check']
                and not lost_enc):
            was = self._act_mon.fault
            if self._act_mon.step(now * 1e-9, dt, xb.steer, z.omega_r, cmd[0], cmd[2]) \
                    and not was:            # said even when a stop is already under way
                self.get_logger().error(self._act_mon.fault)
                self._event(_ERROR, self._act_mon.fault)
        else:
            self._act_mon.reset()
        # sync latest: how late this wake-up came is the loop's lag (the samples' age is
        # the plant's, and stale samples are the supervisor's); sync exact: the sample's age
        behind = self._wake_late if self.cfg.sync == 'latest' else max(
            (self._clock.now().nanoseconds - k) * 1e-9, self._wake_late)
        self._deadline.step(time.perf_counter() - t_start, behind)
        self._wake_late = 0.0
        self._v_last = xb.v_rx
        self._counts['steps'] += 1
        self._period_steps += 1
        mask = 0
        if out is not None:
            flags = out.flags
            for j, f in enumerate(_LIMIT_INDEX):
                if flags[f]:
                    mask |= 1 << j
                    self._period_flags[j] += 1
            if mask:
                self._counts['limited_steps'] += 1
                self._period_limited += 1
            if self._counts['steps'] % self._eval_every == 0:     # evaluation_rate_hz
                self._publish_evaluation(stamp, out, xb, ref_pt, tau_now, tau_dot, mask,
                                         step_us)
        if (mask and (self._pub_level is None or self._pub_level < _WARN)) \
                or self._deadline.fresh:
            self._publish_diag(periodic=False)      # a limit started binding: say so now
        else:
            self._maybe_diag()

    def _controller_error(self, exc: MotoControlError, stamp) -> None:
        """Report a controller error (estimator or EIC): ERROR and the safe command."""
        self._counts['controller_errors'] += 1
        self._condition(_ERROR, 'controller', f'controller: {exc}; safe command (steering '
                        'held, braking)')
        self._publish_safe(stamp)

    # ------------------------------------------------------------------ supervisor
    def _timeout(self, i: int) -> float:
        """Return how long topic ``i`` may be silent before it is lost [s]."""
        iv = self._interval[i]
        return max(self.cfg.stale_timeout, 3.5 * iv) if iv is not None else \
            self.cfg.stale_timeout

    def _losses(self, now: int) -> tuple:
        """Return ``(imu, odom, encoders)`` lost (sync latest; sync exact: never here)."""
        if self.cfg.sync != 'latest':
            return False, False, False
        return tuple(self._rx_ns[i] is not None
                     and (now - self._rx_ns[i]) * 1e-9 > self._timeout(i) for i in range(3))

    def _substitute(self, z: SensorReading, lost_odom: bool, lost_enc: bool,
                    dt: float) -> SensorReading:
        """Replace a lost odometry (dead reckoning) or lost encoders (carried steer angle)."""
        xb = self._xb
        if lost_odom and xb is not None:
            X, Y = self._dr if self._dr is not None else (xb.X, xb.Y)
            c, s = math.cos(xb.psi), math.sin(xb.psi)
            X += dt * (c * xb.v_rx - s * xb.v_ry)
            Y += dt * (s * xb.v_rx + c * xb.v_ry)
            self._dr = (X, Y)
            v = xb.v_rx if lost_enc else z.omega_r * self.cfg.wheel_radius
            z = z._replace(X=X, Y=Y, psi_odom=z.psi_imu, v_rx=v, v_ry=0.0,
                           psi_dot_odom=euler_rates(xb.phi, z.w_y, z.w_z))
        else:
            self._dr = None
        if lost_enc and xb is not None:
            carry = self._carry if self._carry is not None else xb.steer
            lim = self.cfg.eic.params.steer_max
            carry = max(-lim, min(lim, carry + dt * self._last_cmd[0]))
            self._carry = carry
            w = z.v_rx / self.cfg.wheel_radius
            z = z._replace(steer=carry, steer_rate=self._last_cmd[0], omega_f=w, omega_r=w)
        else:
            self._carry = None
        return z

    def _state_level(self) -> int:
        """Return the diagnostic level of the supervisor's state (a fault stop: ERROR)."""
        s = self._sup
        level = _STATE_LEVEL[s.state]
        cause = s.stop_latched or s.reason
        if s.state in (sv.STOPPING, sv.DISARMED, sv.DEGRADED) and not cause.startswith((
                'e-stop', 'disarmed', 'not armed', 'armed', 'stopped (e-stop', 'stopped (dis',
                'odometry lost: balancing', 'encoders lost: balancing', 'sensors back')):
            level = _ERROR if s.state == sv.STOPPING else max(level, _WARN)
        return level

    def _course(self, xb: BikeState):
        """Return the bike's ENU position and course (its velocity's direction) [m, rad]."""
        c, s = math.cos(xb.psi), math.sin(xb.psi)
        x, y = frames.position_to_ros(xb.X, xb.Y)
        vx, vy = frames.position_to_ros(c * xb.v_rx - s * xb.v_ry, s * xb.v_rx + c * xb.v_ry)
        course = math.atan2(vy, vx) if math.hypot(vx, vy) > 0.05 else \
            frames.yaw_to_ros(xb.psi)
        return x, y, course

    def _transition(self, old: sv.SupervisorState, dec: sv.Decision, xb: BikeState,
                    z: SensorReading, k: int) -> BikeState:
        """
        Log a state change; anchor, re-engage or lay the stop line as the action asks.

        :returns: the estimate to run this step on (at an engagement: the filters restarted
            from this reading, so a push-off's speed step is not lagged by them)
        """
        eic_actions = (sv.RIDE, sv.STOP, sv.SLOW)
        if dec.state != old.state or dec.reason != old.reason:
            self._log_state(old.state, dec.state, dec.reason)
        if dec.action == sv.RIDE and old.action not in eic_actions:       # engage
            if old.state == sv.ARMED:   # after a launch (auto_arm: restarted at sample 0)
                self._est = estimator_init(self.cfg.est, z)
                self._est, xb = estimator_update(self.cfg.est, self._est, z)
            if self._anchor_bike and old.state in (sv.ARMED, sv.DISARMED):
                x, y, course = self._course(xb)
                self.traj = anchored(self._traj_written, x, y, course)
                self.ref_sae = _SaeView(self.traj)
                self._t0_ns, self._tau = k, 0.0
                self._publish_path()
                self.get_logger().info(
                    f'reference anchored at the bike: starts at ({x:.2f}, {y:.2f}) m, heading '
                    f'{math.degrees(course):.1f} deg')
            else:
                if self._t0_ns is None:
                    self._t0_ns = k
                self._reengage(xb, k)
            self._st = eic_init(self.cfg.eic, xb)
            self._act_mon.reset()
            if old.state in (sv.ARMED, sv.DISARMED):
                self._t_engaged = self._clock.now().nanoseconds * 1e-9
                if self._exc is not None:
                    self.get_logger().info(
                        f'identification excitation: {self._exc.steer_rate_rms:.2f} rad/s RMS '
                        f'steering (full from {self._exc.v_full:.1f} m/s), '
                        f'{self._exc.speed_step:.2f} m/s speed steps, from '
                        f'{self._exc.t_on:.1f} s after the engagement')
        elif dec.action == sv.RIDE and old.action == sv.SLOW:            # re-join
            # at the bike's own projection (a point kept 2 m ahead would make the field
            # speed the bike up to catch it)
            self._reengage(xb, k, keep_radius=0.0)
            if self.cfg.mode == 'path_following':
                # the path from the acquired point on, moved rigidly onto the bike's pose
                # and course (the dead reckoning's drift and the straight line's heading
                # are taken out: the re-join is the engagement's straight start)
                x, y, course = self._course(xb)
                self.traj = anchored(self.traj, x, y, course, t_0=self._tau)
                self.ref_sae = _SaeView(self.traj)
                self._publish_path()
        elif dec.action in (sv.STOP, sv.SLOW) and old.action != dec.action:
            x, y, course = self._course(xb)
            line = StopLine(x, y, course, max(xb.v_rx, 0.0), self.cfg.supervisor.v_end,
                            self.cfg.stop_decel)
            self._line = (_SaeView(line), k)
            if old.action not in eic_actions:
                self._st = eic_init(self.cfg.eic, xb)
        self._publish_diag(periodic=False)
        return xb

    def _log_state(self, old: str, new: str, reason: str) -> None:
        """Log a state change to the terminal (the level of the new state)."""
        text = f'state {old} -> {new}: {reason}' if old != new else f'{new}: {reason}'
        log = self.get_logger()
        if new == sv.FALLEN or (new == sv.STOPPING and self._state_level() >= _ERROR):
            log.error(text)
        elif new in (sv.DEGRADED, sv.STOPPING):
            log.warning(text)
        else:
            log.info(text)

    def _simple_command(self, action: str, xb: BikeState, now: float) -> tuple:
        """Return the SAE command of ``straight``, ``brake`` or ``zero``."""
        if action == sv.ZERO:
            self._brake = None
            return (0.0, 0.0, 0.0)
        lim = self.cfg.eic.params.steer_rate_max
        rate = max(-lim, min(lim, -_CENTRE_GAIN * xb.steer))
        if action == sv.STRAIGHT:
            # the launch: the rear wheel driven at the engage speed, or faster when a push is
            self._brake = None
            w = max(xb.omega_r, self.cfg.supervisor.v_engage / self.cfg.wheel_radius, 0.0)
        else:
            if self._brake is None:
                self._brake = (now, max(xb.v_rx, 0.0))
            t0, v0 = self._brake
            w = max(v0 - self.cfg.brake_decel * max(now - t0, 0.0), 0.0) / self.cfg.wheel_radius
        return (rate, w, w)

    def _on_arm(self, request, response):
        """Serve ``moto/arm`` (std_srvs/SetBool): true arms, false disarms (the safe stop)."""
        old = self._sup
        self._sup, ok, message = sv.arm(self.cfg.supervisor, self._sup, bool(request.data),
                                        self._inputs)
        response.success, response.message = ok, message
        what = 'arm' if request.data else 'disarm'
        self.get_logger().info(f'{self.resolve_service_name(SERVICE_ARM)} {what}: {message}')
        if self._sup.state != old.state:
            self._log_state(old.state, self._sup.state, self._sup.reason)
        self._cond = (self._state_level(), self._sup.state,
                      f'{self._sup.state}: {self._sup.reason}')
        self._publish_diag(periodic=False)
        return response

    def _on_estop(self, msg) -> None:
        """Take ``moto/estop`` (std_msgs/Bool): true latches the stop, false releases it."""
        on = bool(msg.data)
        if on == self._sup.estop:
            return
        self._sup = sv.estop(self._sup, on)
        if on:
            self.get_logger().warning(f'e-stop ({self.resolve_topic_name(TOPIC_ESTOP)}): '
                                      'stopping (balancing while braking)')
        else:
            self.get_logger().info('e-stop released: arm again to ride')
        self._publish_diag(periodic=False)

    def _check_period(self, k: int) -> None:
        """In sync exact, warn when the samples do not come every 1/rate_hz (estimator dt)."""
        last, self._last_k = self._last_k, k
        if self.cfg.sync != 'exact' or last is None:
            return
        dt_meas = (k - last) * 1e-9
        if abs(dt_meas - self.cfg.est.dt) <= 0.01 * self.cfg.est.dt:
            self._period_mismatch = 0
            return
        self._period_mismatch += 1
        if self._period_mismatch == 3:          # a reset or a gap is one odd period
            self._event(_WARN, f'the sensor samples come every {dt_meas:g} s, not 1/rate_hz '
                               f'= {self.cfg.est.dt:g} s: set rate_hz to the sensor rate')

    def _restart(self, z: SensorReading, k: int) -> BikeState:
        """Initialise estimator and controller at this reading (first sample or recovery)."""
        self._est = estimator_init(self.cfg.est, z)
        self._est, xb = estimator_update(self.cfg.est, self._est, z)
        if self._t0_ns is None:
            self._t0_ns = k
        if self._sup.state in (sv.ENGAGED, sv.DEGRADED):    # else: at the engagement
            self._reengage(xb, k)
        self._st = eic_init(self.cfg.eic, xb)
        if self._safe is not None:
            self.get_logger().info('sensor data good again: controller restarted')
        self._safe = None
        return xb

    def _reengage(self, xb: BikeState, k: int, keep_radius: float = KEEP_RADIUS) -> None:
        """Acquire the reference from the bike's state (moto_control.reengage)."""
        tracking = self.cfg.mode == 'tracking'
        tau = (k - self._t0_ns) * 1e-9 if tracking else self._tau
        c, s = math.cos(xb.psi), math.sin(xb.psi)
        x, y = frames.position_to_ros(xb.X, xb.Y)       # the reference is in ENU numbers
        vx, vy = frames.position_to_ros(c * xb.v_rx - s * xb.v_ry, s * xb.v_rx + c * xb.v_ry)
        try:
            acq = acquire(self.traj, x, y, vx, vy, tau, keep_radius=keep_radius)
        except (ValueError, MotoControlError) as exc:   # pragma: no cover - checked before
            self.get_logger().warning(f're-engagement: {exc}; reference kept')
            return
        if acq.kept:
            return
        self._counts['reengagements'] += 1
        if tracking:
            self._t0_ns = k - int(round(acq.tau * 1e9))
        else:
            self._tau = acq.tau
        self.get_logger().info(
            f're-engaged: the bike at ({x:.2f}, {y:.2f}) m, {math.hypot(vx, vy):.2f} m/s; '
            f"{'reference re-timed' if tracking else 'path parameter'} tau {tau:.3f} -> "
            f'{acq.tau:.3f} s (reference point ({acq.X:.2f}, {acq.Y:.2f}) m, '
            f'{acq.distance:.2f} m from the bike)')

    def _publish_evaluation(self, stamp, out, xb, ref_pt, tau_now, tau_dot, mask,
                            step_us) -> None:
        """Publish the reference point and the controller state (evaluation-only topics)."""
        self._ref_w.set_stamp(stamp.sec, stamp.nanosec)
        self._ref_w.pack(float(ref_pt[0]), float(ref_pt[1]))
        self._guard.publish(self._pub_ref, self._ref_w.data())
        self._state_w.set_stamp(stamp.sec, stamp.nanosec)
        self._state_w.pack([
            frames.roll_to_ros(out.phi_e), frames.roll_to_ros(out.L_phi_e), float(tau_now),
            float(tau_dot), float(ref_pt[0]), float(ref_pt[1]), float(out.a_rx),
            frames.lateral_to_ros(out.a_ry), frames.steer_to_ros(out.omega_sigma),
            float(out.lam_fs), float(out.lam_rs), frames.roll_to_ros(xb.phi), float(xb.v_rx),
            float(mask), step_us])
        self._guard.publish(self._pub_state, self._state_w.data())

    def _publish_cmd(self, stamp, cmd) -> None:
        """Publish the ROS command triple ``cmd`` (passive front: steering and rear only)."""
        self._cmd_w.set_stamp(stamp.sec, stamp.nanosec)
        if self._front_passive:
            cmd = (cmd[0], cmd[2])
        self._cmd_w.pack(velocity=[float(c) for c in cmd])
        if not self._guard.publish(self._pub_cmd, self._cmd_w.data()):
            self._counts['commands_not_published'] += 1
        if self._guard.fresh:
            self._publish_diag(periodic=False)      # a reader stalled: say so now

    def _publish_safe(self, stamp) -> None:
        """Hold the steering (zero rate), ramp both wheel speeds down (gentle brake)."""
        if self._sup.state == sv.DISARMED:
            return                      # disarmed: nothing is commanded, not even this
        now = self._clock.now().nanoseconds * 1e-9
        if self._safe is None:
            v = self._v_last
            if v is None or not math.isfinite(v):
                odom = self._latest[_ODOM]
                v = odom.twist.twist.linear.x if odom is not None else 0.0
                v = v if math.isfinite(v) else 0.0
            self._safe = (now, max(v, 0.0))
        self._counts['safe_commands'] += 1
        t0, v0 = self._safe
        w = max(v0 - self.cfg.brake_decel * max(now - t0, 0.0), 0.0) / self.cfg.wheel_radius
        self._publish_cmd(stamp, (0.0, w, w))
        self._maybe_diag()

    # ------------------------------------------------------------------ diagnostics
    def _condition(self, level, kind: str, message: str) -> None:
        """Set the standing condition; publish at once when it gets worse or changes kind."""
        self._cond = (level, kind, message)
        if level != _OK and (self._pub_level is None or level > self._pub_level
                             or kind != self._pub_kind):
            self._publish_diag(periodic=False)

    def _event(self, level, message: str) -> None:
        """Latch an event until published; publish at once if it is news in this period."""
        self._events[message] = max(level, self._events.get(message, level))
        if message not in self._reported:
            self._publish_diag(periodic=False)

    def _maybe_diag(self) -> None:
        now = self._clock.now().nanoseconds
        if (self._last_diag_ns is None
                or (now - self._last_diag_ns) * 1e-9 >= self.cfg.diagnostics_period):
            self._publish_diag(periodic=True)

    def _publish_diag(self, periodic: bool) -> None:
        level, kind, message = self._cond
        parts = [message]
        if self._period_limited:
            level = max(level, _WARN)
            parts.append('limits bound in {} of {} steps: {}'.format(
                self._period_limited, self._period_steps, ', '.join(
                    f'{f} ({n})' for f, n in zip(LIMIT_FLAGS, self._period_flags) if n)))
        for m, lv in self._events.items():
            level = max(level, lv)
            parts.append(m)
        for lv, m in self._guard.conditions():
            level = max(level, lv)
            parts.append(m)
        if periodic and self._mcheck is not None:
            self._mismatch = self._mcheck.check(self._model_vec) or self._mismatch
        mm = self._mismatch
        if mm is not None and mm.warn:
            level = max(level, _WARN)
            parts.append(f'the bike responds {mm.percent:.0f} % differently from params_file '
                         f'(roll rate {mm.roll_rate:.0f} %, yaw rate {mm.yaw_rate:.0f} % over '
                         f'{self._mcheck.cfg.horizon:.1f} s): identify it')
        st = DiagnosticStatus()
        st.name = f'{NODE_NAME}: control'
        st.hardware_id = 'moto'
        st.level = level
        st.message = '; '.join(parts)
        st.values = [KeyValue(key=k, value=str(n)) for k, n in self._counts.items()]
        st.values += [KeyValue(key=k, value=v) for k, v in self._guard.values()]
        st.values = [KeyValue(key='state', value=self._sup.state),
                     KeyValue(key='state_reason', value=self._sup.reason)] + st.values
        st.values += [KeyValue(key='mode', value=self.cfg.mode),
                      KeyValue(key='sync', value=self.cfg.sync),
                      KeyValue(key='reference', value=self.traj.name),
                      KeyValue(key='tau [s]', value=f'{self._tau:.3f}'),
                      KeyValue(key='safe', value=str(self._safe is not None))]
        if mm is not None:
            st.values += [KeyValue(key='model mismatch [%]', value=f'{mm.percent:.1f}'),
                          KeyValue(key='model mismatch roll rate [%]',
                                   value=f'{mm.roll_rate:.1f}'),
                          KeyValue(key='model mismatch yaw rate [%]',
                                   value=f'{mm.yaw_rate:.1f}'),
                          KeyValue(key='model check stretches', value=str(mm.stretches))]
        msg = DiagnosticArray()
        now = self._clock.now()
        msg.header.stamp = now.to_msg()
        log_deadline(self, f'{NODE_NAME}: deadline', self._deadline)
        msg.status = [st, deadline_status(f'{NODE_NAME}: deadline', self._deadline)]
        self._deadline.published(periodic)
        self._guard.reported()
        self._guard.publish(self._pub_diag, msg)
        self._pub_level, self._pub_kind = level, kind
        self._reported.update(self._events)
        self._events = {}
        if periodic:
            self._last_diag_ns = now.nanoseconds
            self._reported = set()
            self._period_steps = self._period_limited = 0
            self._period_flags = [0] * len(LIMIT_FLAGS)


def main(args=None) -> int:
    """Run the node until interrupted; exit 1 after one ``cannot start`` line (run_node)."""
    # everything allocated once the node is built (modules, the reference, the path) lives as
    # long as the process: gc.freeze keeps it out of the collector's scans (~30 % of a step)
    return run_node(ControllerNode, NODE_NAME, args, before_spin=gc.freeze)


if __name__ == '__main__':
    sys.exit(main())
