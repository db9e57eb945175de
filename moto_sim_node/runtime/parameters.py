"""
The parameter tables of every node: names, defaults, units, ranges, choices.

No ROS imports: this is the one source of the parameters for the nodes, their ``--help``
(:func:`moto_sim_node.runtime.cli.node_help`) and the scenario check. Every node declares its
parameters from its table through :func:`moto_sim_node.runtime.declare.declare_table` (a
range becomes the descriptor's ``FloatingPointRange`` / ``IntegerRange``, which rclpy enforces
on an override; choices become its ``additional_constraints`` and are checked), and
:mod:`moto_sim_node.logic.scenario` checks a scenario's numbers against the same ranges before
any node runs, naming the scenario field (:func:`range_problem`).

A row is ``(name, default, description, (lo, hi) or None, read_only)`` or, for a string
parameter with a fixed set of values, ``(..., read_only, choices)``. The default's type is the
parameter's type (``float``: double, write ``100.0``; ``int``; ``bool``; ``str``); a ``list``
default is a string array (``[]``: empty). The description names the unit in brackets.
"""

from dataclasses import fields
import math

from moto_dynamics.noise import NoiseConfig
from moto_dynamics.params import MODELS

__all__ = ['BRIDGE_PARAMETERS', 'CONTROLLER_LIVE_PARAMETERS', 'CONTROLLER_MODES',
           'CONTROLLER_PARAMETERS', 'CONTROLLER_READ_ONLY_NOTE', 'DEFAULT_BIKE',
           'DEFAULT_PARAMS', 'DRIVER_EMULATOR_PARAMETERS', 'EVENT_LOOP_PARAMETERS',
           'EVENT_LOOPS', 'LEAN_STEER_PARAMETERS', 'PLAYER_LOCKSTEP_TOPICS', 'PLAYER_PARAMETERS',
           'RECORDER_PARAMETERS', 'REFERENCE_ANCHORS', 'SIM_MODES', 'SYNCS', 'parameter_range',
           'range_problem', 'SIM_PARAMETERS', 'STEERING_INTERFACES']

#: the parameter set of the product's bike: the default of sim_node (lagrangian),
#: controller_node and driver_emulator
DEFAULT_BIKE = 'pocket_bike'
#: sim_node: the parameter set of each model when ``params_file`` is left empty
DEFAULT_PARAMS = {'lagrangian': DEFAULT_BIKE, 'multibody': 'nehaoua_2013'}
#: sim_node ``mode``
SIM_MODES = ('realtime', 'lockstep')
#: controller_node ``mode``
CONTROLLER_MODES = ('path_following', 'tracking')
#: controller_node and lean_steer_node ``sync``
SYNCS = ('exact', 'latest')
#: controller_node ``reference_anchor``
REFERENCE_ANCHORS = ('odom', 'bike')
#: ros2_control_bridge ``steering_interface``
STEERING_INTERFACES = ('position', 'velocity')
#: the choices of every node's ``event_loop`` parameter; the first is the default
EVENT_LOOPS = ('waitset', 'executor')

_TWO_PI = 2.0 * math.pi
_sim = [
    ('model', 'lagrangian', 'plant model: lagrangian (Yi and Zhang, the default) or '
     'multibody (Nehaoua et al. 2013, 11 DoF, with steering-servo and wheel-speed inner loops)',
     None, True, MODELS),
    ('params_file', '', 'plant parameter set: a name in config/params/ (without .yaml) '
     "or a path to a YAML file; empty: the model's default (lagrangian: "
     f"{DEFAULT_PARAMS['lagrangian']}, multibody: {DEFAULT_PARAMS['multibody']})", None, True),
    ('mode', 'realtime', 'realtime (paced by the wall clock times rate_factor) or '
     'lockstep (one period per command, as fast as possible)', None, True, SIM_MODES),
    ('rate_factor', 1.0, 'realtime mode: sim seconds per wall second [1]',
     (0.01, 100.0), True),
    ('rate_hz', 100.0, 'sensor and control rate [Hz]; its period must be a whole '
     'number of plant steps (dt of the parameter set)', (1.0, 1000.0), True),
    ('x0', 0.0, 'initial C2 position east in odom [m] (used at start and on ~/reset)',
     (-1e6, 1e6), False),
    ('y0', 0.0, 'initial C2 position north in odom [m]', (-1e6, 1e6), False),
    ('yaw0', 0.0, 'initial yaw, counter-clockwise from east [rad]',
     (-_TWO_PI, _TWO_PI), False),
    ('v0', 0.1, 'initial forward speed, rolling freely [m/s]', (0.0, 100.0), False),
    ('roll0', 0.0, 'initial roll, positive right side down [rad]; must be inside the '
     'roll limit of the parameter set', (-1.5, 1.5), False),
    ('curvature0', 0.0, 'initial path curvature of C2, positive turning left [1/m]; '
     "nonzero: start in the plant's own steady turn at v0 (roll, steer, side slip and "
     'wheel speeds solved; roll0 must be 0; lagrangian model only)', (-10.0, 10.0), False),
]
_sim += [(f'noise_{f.name}', float(f.default), f'noise standard deviation of '
          f'{f.metadata["doc"]} [{f.metadata["unit"]}]', (0.0, 100.0), True)
         for f in fields(NoiseConfig)]
_sim += [
    ('seed', 0, 'seed of the sensor noise (numpy default_rng) [1]',
     (0, 2 ** 31 - 1), True),
    ('command_timeout', 0.5, 'sim time without a good /moto/command before the failsafe '
     '[s]', (0.001, 3600.0), True),
    ('failsafe_brake_decel', 1.0, 'failsafe deceleration of the wheel-speed commands '
     '(steering held) [m/s^2]', (0.0, 20.0), True),
    ('start_time', 0.0, 'sim time of sample 0 [s]', (0.0, 1e9), True),
    ('lockstep_wall_timeout', 2.0, 'lockstep: wall time to wait for the command before '
     're-publishing the pending sample once [s]', (0.01, 3600.0), True),
    ('lockstep_min_subscribers', 1, 'lockstep: subscribers each sensor topic needs '
     'before sample 0 is published [1]', (0, 100), True),
    ('diagnostics_period', 1.0, 'sim time between periodic /diagnostics [s]',
     (0.001, 3600.0), True),
]
_sim += [
    ('deadline_budget', 0.005, 'realtime deadline (runtime.deadlines): a sample '
     'published later than this past its wall time (realtime) or a step taking longer from '
     'command to sample (lockstep) is an overrun, WARN in the sim_node: deadline status [s]',
     (1e-5, 10.0), True),
    ('deadline_behind_limit', 0.1, 'realtime: ERROR in the sim_node: deadline status while '
     'the pacing is behind the wall clock by more than this [s]', (1e-4, 3600.0), True),
    ('evaluation_rate_hz', 0.0, 'rate of the evaluation-only ground truth (ground_truth/odom, '
     'ground_truth/state): every round(rate_hz / evaluation_rate_hz)-th sample; 0: every '
     'sample (the default) [Hz]', (0.0, 1000.0), True),
]
_sim.append(
    ('publish_joint_tf', True, 'also broadcast the links of the joints steering, front_wheel '
     'and rear_wheel on tf from /joint_states (false when a robot_state_publisher does it)',
     None, True))
_sim.append(
    ('command_max_age', 0.1, 'realtime: a command whose stamp (the sample it answers) is '
     'further behind the sim time than this is late and not applied [s]', (0.001, 3600.0),
     True))
#: sim_node: ``(name, default, description, (lo, hi) or None, read_only[, choices])``
SIM_PARAMETERS = tuple(_sim)
del _sim

#: controller_node's default reference: the pocket bike's figure-8 of
#: config/scenarios/pocket_figure8.yaml (24 m x 36 m, path speeds 1.5-3.75 m/s)
DEFAULT_REFERENCE = '{type: lissajous, A_x: 12.0, omega_x: 0.25, A_y: 18.0, omega_y: 0.125}'

#: controller_node: ``(name, default, description, (lo, hi) or None[, choices])``; read_only
#: is added below (:data:`CONTROLLER_LIVE_PARAMETERS`)
_controller = (
    ('mode', 'path_following', 'path_following (velocity field, eqs. 65-67) or tracking '
     '(time-parameterised EIC, eqs. 43-61)', None, CONTROLLER_MODES),
    ('reference', DEFAULT_REFERENCE, 'reference: a type name (eq68, eq69, general_track, '
     'eight_r25) or a YAML mapping {type: ..., fields} in odom (ENU) numbers; see '
     'moto_control.references.spec', None),
    ('reference_file', '', 'optional scenario YAML whose reference: section is used instead '
     'of the reference parameter', None),
    ('params_file', DEFAULT_BIKE, "the controller's model: a name in config/params/ or a "
     'path', None),
    ('rate_hz', 100.0, 'control rate [Hz]: the sensor rate in sync exact; the estimator and '
     'EIC integration step is 1/rate_hz', (1.0, 1000.0)),
    ('sync', 'exact', 'exact (answer each complete sample set, same stamp) or latest (timer '
     'at rate_hz, latest samples; for hardware)', None, SYNCS),
    ('b1', 0.0, 'external position gain of (51) [1/s^3]; 0: from eic_preset (bike: '
     'poles at 0.33 of the capsize rate)', (0.0, 1e4)),
    ('b2', 0.0, 'external velocity gain of (51) [1/s^2]; 0: from eic_preset', (0.0, 1e4)),
    ('b3', 0.0, 'external acceleration gain of (51) [1/s]; 0: from eic_preset', (0.0, 1e4)),
    ('a1', 0.0, 'internal roll gain of (57b) [1/s^2]; 0: from eic_preset (bike: poles at '
     '2.8 times the capsize rate)', (0.0, 1e5)),
    ('a2', 0.0, 'internal roll-rate gain of (57b) [1/s]; 0: from eic_preset', (0.0, 1e4)),
    ('beta', 0.0, 'dynamic-inverter gain of (61) [rad s/m]; 0: from eic_preset (4.0)',
     (0.0, 1e3)),
    ('beta1', 0.0025, 'potential gain of (65) [1/m^2]', (1e-9, 1e3)),
    ('beta2', 100.0, 'self-pacing gain of (66)-(67) [1]', (0.0, 1e5)),
    ('field_gain', 1.0, 'velocity-field gain, the "h" of (66) [1/s]', (0.0, 1e3)),
    ('length_scale', 10.0, 'length scale of the cosines in (65)-(66) [m]', (1e-3, 1e4)),
    ('path_v_max', 0.0, "cap of the path speed |P'| tau' [m/s]; 0: off (velocity_field."
     'top_speed_cap)', (0.0, 1e3)),
    ('jerk_feedforward', 1.0, "gain of the turning field's jerk and snap in the special "
     'trajectory [1]; 0: as printed (velocity_field.special_trajectory)', (0.0, 1.0)),
    ('jerk_source', 'path', "source of that jerk and snap: path (the path's own jerk and snap, "
     'velocity_field.path_jerk_snap) or turning (the field acceleration turning with V)', None),
    ('eic_preset', 'bike', 'EIC option set (moto_control.eic.EIC_PRESETS): bike (derived from '
     'params_file), paper (the eq. 68 tuning of Table 1) or agile (paper with the eq. 69 '
     'options)', None),
    ('lock_fraction', 0.0, 'lateral bound: share of the steering lock sigma_max v^2 / l [1]; '
     '0: from eic_preset (bike 0.85, paper 0.35)', (0.0, 1.0)),
    ('v_blend_width', 0.0, 'the EIC steering fades in over [v*, v* + width] [m/s]; 0: from '
     'eic_preset (bike 0.2 v*)', (0.0, 100.0)),
    ('v_lat_lo', 0.0, 'below: no lateral demand [m/s]; 0: from eic_preset (bike 1.2 v*)',
     (0.0, 100.0)),
    ('v_lat_hi', 0.0, 'above: full lateral demand [m/s]; 0: from eic_preset (bike 1.45 v*)',
     (0.0, 100.0)),
    ('slip_margin', 0.0, 'share of the peak slip the allocation uses [1]; 0: from eic_preset '
     '(0.95)', (0.0, 1.0)),
    ('int_boost', 0.0, 'low speed: factor on the internal (roll) poles below v_int_lo [1]; 1: '
     'no boost; 0: from eic_preset (bike and paper none)', (0.0, 10.0)),
    ('v_int_lo', 0.0, 'below: internal poles times int_boost [m/s]; 0: from eic_preset (bike '
     '1.7 v*)', (0.0, 100.0)),
    ('v_int_hi', 0.0, 'above: internal poles as given; the boost fades out over [v_int_lo, '
     'v_int_hi] [m/s]; 0: from eic_preset (bike 2.5 v*)', (0.0, 100.0)),
    ('steer_filter_tau', -1.0, 'low speed: time constant of the two-stage roll-off of the '
     'steer-rate command [s]; 0: off; -1: from eic_preset (bike 0.03, paper off)', (-1.0, 1.0)),
    ('v_filter_lo', 0.0, 'below: the roll-off fully on [m/s]; 0: from eic_preset (bike 3 v*)',
     (0.0, 100.0)),
    ('v_filter_hi', 0.0, 'above: no roll-off; it fades out over [v_filter_lo, v_filter_hi] '
     '[m/s]; 0: from eic_preset (bike 4 v*)', (0.0, 100.0)),
    ('steer_filter_tau_fast', -1.0, 'the roll-off time constant from v_filter_lo on [s]; 0: '
     'steer_filter_tau throughout; -1: from eic_preset (bike 0.02)', (-1.0, 1.0)),
    ('v_tau_lo', 0.0, 'the time constant fades from steer_filter_tau to steer_filter_tau_fast '
     'over [v_tau_lo, v_filter_lo] [m/s]; 0: from eic_preset (bike 2 v*)', (0.0, 100.0)),
    ('roll_rate_max', -1.0, 'slew limit of the equilibrium roll phi_e (an upright start on a '
     'curve asks a step of lean) [rad/s]; 0: off; -1: from eic_preset (off in every preset)',
     (-1.0, 100.0)),
    ('envelope_check', True, "refuse a reference that leaves params_file's operating "
     'envelope (moto_control.envelope) at start-up', None),
    ('noise_roll', math.radians(0.3), 'estimator: IMU roll noise [rad]', (1e-6, 1.0)),
    ('noise_yaw', math.radians(0.6), 'estimator: yaw noise [rad]', (1e-6, 1.0)),
    ('noise_velocity', 0.02, 'estimator: odometry velocity noise [m/s]', (1e-6, 10.0)),
    ('noise_gyro', 0.002, 'estimator: gyro noise [rad/s]', (1e-6, 10.0)),
    ('stale_timeout', 0.1, 'a sensor silent this long (node clock) is stale [s]',
     (1e-3, 60.0)),
    ('brake_decel', 1.0, 'safe command: wheel-speed ramp-down [m/s^2]', (0.0, 20.0)),
    ('diagnostics_period', 1.0, 'node-clock time between periodic /diagnostics [s]',
     (1e-3, 3600.0)),
    ('plant_timeout', 3.0, 'wall time without any sensor sample after which the plant is '
     'silent (a wall-clock watchdog: also on sim time, whose clock stops with the plant; '
     'above the 2 s the lockstep sim waits before it re-publishes) [s]',
     (0.01, 3600.0)),
    ('deadline_budget', 0.005, 'realtime deadline (runtime.deadlines): a step from the '
     'sample completing a set to the command published that takes longer is an overrun, '
     'WARN in the controller_node: deadline status [s]', (1e-5, 10.0)),
    ('deadline_behind_limit', 0.1, 'ERROR in the controller_node: deadline status while the '
     'sample answered is older (node clock) than this [s]', (1e-4, 3600.0)),
    ('evaluation_rate_hz', 0.0, 'rate of the evaluation-only moto/reference and '
     'moto/controller_state: every round(rate_hz / evaluation_rate_hz)-th step; 0: every step '
     '(the default) [Hz]', (0.0, 1000.0)),
    # the safety supervisor (moto_sim_node.logic.supervisor; docs/controller_node.md)
    ('auto_arm', False, 'arm at the first good sample set (a simulated bike); false: the '
     'controller commands nothing until armed through the moto/arm service', None),
    ('speed_cap', 0.0, 'hard speed cap [m/s]: wheel-speed commands and the velocity field '
     'speed never ask more, a tracking reference faster than it is refused; 0: the envelope '
     'top speed of params_file', (0.0, 100.0)),
    ('reference_anchor', 'odom', "odom: the reference's numbers as written in odom; bike: "
     "the reference moved rigidly so that its start lies at the bike's position and heading "
     'when the controller engages', None, REFERENCE_ANCHORS),
    ('engage_speed', -1.0, 'armed: engage (ride the reference) from this speed on [m/s]; '
     'below it the steering is centred and the rear wheel follows the push; -1: the envelope '
     'v_min (1.5 v*); 0: at once (the EIC starts the bike from any speed)', (-1.0, 100.0)),
    ('fall_roll', 0.0, '|roll| past which the bike has fallen: zero commands [rad]; 0: the '
     "envelope's lean cap plus 10 deg (within the parameter set's roll_limit)", (0.0, 1.5)),
    ('stop_decel', 1.0, 'the stop (e-stop, disarm, fault): peak deceleration while balancing '
     'down to the lowest balancing speed [m/s^2]', (0.05, 10.0)),
    ('stop_hold_time', 5.0, 'the stop: time at the lowest balancing speed, straight, for the '
     'catch, before the steering is centred and the wheel brakes to rest [s]', (0.0, 600.0)),
    ('odom_loss_timeout', 2.0, 'odometry stale: dead reckoning on the reference this long, '
     'then straight and slow until it returns [s]', (0.0, 600.0)),
    ('encoder_loss_timeout', 0.5, 'encoders stale: the steer angle carried by the command '
     'this long, then the stop [s]', (0.0, 600.0)),
    ('stall_time', 0.05, 'a gap this long between two control steps (a stalled process) '
     'restarts the estimator and the EIC from the measured state [s]', (0.0, 60.0)),
    ('actuator_check', True, 'sync latest: compare the steer encoder and the rear-wheel '
     'speed with the commands; an actuator that does not follow is an ERROR and a stop',
     None),
    # identification (moto_control.identification; docs/identification.md)
    ('excitation', 0.0, 'the excitation ride: RMS of the steering-rate multisine added to '
     'the command while riding [rad/s]; 0: off', (0.0, 2.0)),
    ('excitation_speed_step', 0.1, 'with excitation > 0: speed steps added to the '
     'rear-wheel command [m/s]', (0.0, 2.0)),
    ('excitation_v_full', 3.0, 'with excitation > 0: the multisine is full from this speed on '
     'and scales with (speed / excitation_v_full)^2 below it, so the roll excitation is the '
     'same at every speed [m/s]; 0: full at every speed', (0.0, 100.0)),
    ('excitation_f_min', 0.3, 'lowest multisine frequency [Hz]', (0.01, 20.0)),
    ('excitation_f_max', 4.0, 'highest multisine frequency [Hz]', (0.02, 40.0)),
    ('excitation_start', 3.0, 'the excitation fades in this long after the engagement [s]',
     (0.0, 3600.0)),
    ('excitation_duration', 0.0, 'the excitation fades out after this long [s]; 0: rides '
     'until the stop', (0.0, 1e6)),
    ('model_check', True, "compare the bike's roll-rate and yaw-rate response with the "
     'plant of params_file (while riding) and say in the diagnostics when they differ', None),
    ('model_check_warn', 10.0, 'model check: response mismatch that is a WARN [%]',
     (0.1, 1000.0)),
)

#: controller_node parameters that are safe to change while it runs (``ros2 param set``): gains,
#: limits, estimator noise levels and timeouts. A set is validated exactly as at start-up and
#: applied between two steps. The others are read-only (their descriptor says so): ``mode``,
#: ``sync``, ``rate_hz``, ``params_file`` and ``eic_preset`` shape the whole controller;
#: ``reference``, ``reference_file``, ``envelope_check`` and ``path_v_max`` are what the
#: start-up reference and envelope checks accepted; ``length_scale`` is the velocity field's
#: geometry under the bike.
CONTROLLER_LIVE_PARAMETERS = frozenset((
    'b1', 'b2', 'b3', 'a1', 'a2', 'beta', 'lock_fraction', 'v_blend_width', 'v_lat_lo',
    'v_lat_hi', 'slip_margin', 'int_boost', 'v_int_lo', 'v_int_hi', 'steer_filter_tau',
    'v_filter_lo', 'v_filter_hi', 'steer_filter_tau_fast', 'v_tau_lo', 'roll_rate_max', 'beta1',
    'beta2',
    'field_gain', 'jerk_feedforward',
    'noise_roll', 'noise_yaw', 'noise_velocity', 'noise_gyro', 'stale_timeout', 'brake_decel',
    'diagnostics_period', 'stop_decel', 'stop_hold_time', 'odom_loss_timeout',
    'encoder_loss_timeout'))
#: why a controller_node parameter outside :data:`CONTROLLER_LIVE_PARAMETERS` is read-only
CONTROLLER_READ_ONLY_NOTE = ' (read-only: set at start-up; restart the node to change it)'
#: controller_node: ``(name, default, description, (lo, hi) or None, read_only[, choices])``,
#: read-only unless in :data:`CONTROLLER_LIVE_PARAMETERS`
CONTROLLER_PARAMETERS = tuple((name, default, text, rng, name not in CONTROLLER_LIVE_PARAMETERS,
                               *choices) for name, default, text, rng, *choices in _controller)
del _controller

_TABLES = {'sim_node': SIM_PARAMETERS, 'controller_node': CONTROLLER_PARAMETERS}


def parameter_range(node: str, name: str):
    """Return the ``(lo, hi)`` range of parameter ``name`` of ``node``, None if it has none."""
    for row in _TABLES[node]:
        if row[0] == name:
            return row[3]
    raise KeyError(f'{node} has no parameter {name!r}')


def range_problem(node: str, name: str, value: float) -> str:
    """
    Return why ``value`` is outside the range of ``node``'s parameter ``name`` ('' if inside).

    :param node: ``sim_node`` or ``controller_node``
    :param name: the parameter
    :param value: the value a scenario gives it
    """
    rng = parameter_range(node, name)
    if not math.isfinite(value):
        return f'{value} is not finite'
    if rng is not None and not rng[0] <= value <= rng[1]:
        return (f'{value:g} is outside [{rng[0]:g}, {rng[1]:g}] (the range of {node} '
                f'parameter {name})')
    return ''


#: ros2_control_bridge: ``(name, default, description, (lo, hi) or None, read_only[, choices])``
BRIDGE_PARAMETERS = (
    ('steering_interface', 'position', 'the steering controller of ros2_control: position '
     '(forward_command_controller on a position interface; the steer-rate command is '
     'integrated from the measured angle) or velocity (JointGroupVelocityController: the '
     'steer rate as it is)', None, True, STEERING_INTERFACES),
    ('wheel_joints', ['rear_wheel'], 'joints of the wheel JointGroupVelocityController, in the '
     'order of its joints parameter (front_wheel, rear_wheel); a wheel the command does not '
     'name gets 0', None, True),
    ('steer_limit', 0.6, 'position interface: the integrated steer angle is clamped to '
     '+-steer_limit [rad]', (0.01, 1.5), False),
    ('command_timeout', 0.2, 'wall time without a /moto/command after which the steering is '
     'held and the wheel speeds ramp down [s]', (0.005, 60.0), False),
    ('wheel_decel', 10.0, 'ramp-down of the wheel-speed commands after a timeout [rad/s^2]',
     (0.0, 1e4), False),
)

#: driver_emulator: ``(name, default, description, (lo, hi) or None, read_only)``
DRIVER_EMULATOR_PARAMETERS = (
    ('model', 'lagrangian', 'plant model: lagrangian or multibody', None, True),
    ('params_file', DEFAULT_BIKE, 'plant parameter set: a name in config/params/ or a path',
     None, True),
    ('imu_rate', 200.0, 'IMU driver rate (imu/data) [Hz]; the plant is sampled at this rate',
     (1.0, 1000.0), True),
    ('encoder_rate', 50.0, 'wheel and steering encoder driver rate (joint_states) [Hz]; a '
     'divisor of imu_rate', (1.0, 1000.0), True),
    ('odom_rate', 20.0, 'GNSS/INS odometry rate (odom) [Hz]; a divisor of imu_rate',
     (1.0, 1000.0), True),
    ('sensor_latency', 0.005, 'delay from the sample time (its stamp) to its publication [s]',
     (0.0, 1.0), True),
    ('sensor_jitter', 0.001, 'uniform extra delay in [0, jitter] of each sample [s]',
     (0.0, 1.0), True),
    ('drop_probability', 0.01, 'probability that a sample is never published [1]',
     (0.0, 0.5), True),
    ('command_latency', 0.005, 'delay from a command arriving to the motors applying it [s]',
     (0.0, 1.0), True),
    ('command_jitter', 0.001, 'uniform extra command delay in [0, jitter] [s]', (0.0, 1.0),
     True),
    ('motor_timeout', 0.1, "the motor driver's own watchdog: wall time without a command "
     'after which the steering is held and the wheels brake [s]', (0.005, 60.0), True),
    ('brake_decel', 1.0, 'watchdog braking deceleration [m/s^2]', (0.0, 20.0), True),
    ('rate_factor', 1.0, 'plant seconds per wall second [1] (1: real time)', (0.01, 100.0),
     True),
    ('x0', 0.0, 'initial C2 position east in odom [m]', (-1e6, 1e6), True),
    ('y0', 0.0, 'initial C2 position north in odom [m]', (-1e6, 1e6), True),
    ('yaw0', 0.0, 'initial yaw, counter-clockwise from east [rad]', (-_TWO_PI, _TWO_PI),
     True),
    ('v0', 0.1, 'initial forward speed [m/s]', (0.0, 100.0), True),
    ('curvature0', 0.0, "initial path curvature [1/m]; nonzero: the plant's own steady turn "
     'at v0 (lagrangian)', (-10.0, 10.0), True),
    ('seed', 0, 'seed of the sensor noise, the jitter and the drops [1]', (0, 2 ** 31 - 1),
     True),
    ('push_off_speed', 0.0, 'forward speed at which the stand releases the bike, as if pushed '
     'off [m/s]; 0: the plant starts from v0 (held rolling at v0 on the stand); > 0: the bike '
     'stands still on its stand and, at the first command, restarts from x0, y0, yaw0 '
     '(curvature0) at this speed (v0 unused)', (0.0, 100.0), True),
    ('faults', '', 'injected faults: a YAML flow list, e.g. "[{kind: dropout, topic: odom, '
     'at: 3.0, duration: 3.0}, {kind: stuck, actuator: steering, at: 4.0}]"; kinds dropout, '
     'freeze (topic imu|odom|encoders), bias (topic, field, value [unit of the field]), stuck '
     '(actuator steering|front_wheel|rear_wheel), slow (actuator, tau [s]); at [s] plant time '
     'since the stand released the bike, duration [s] optional (absent: to the end); empty: '
     'none (moto_sim_node.logic.fault_injection)', None, True),
) + tuple((f'noise_{f.name}', float(f.default), f'noise standard deviation of '
           f'{f.metadata["doc"]} [{f.metadata["unit"]}]', (0.0, 100.0), True)
          for f in fields(NoiseConfig))

#: every node's ``event_loop`` parameter (:mod:`moto_sim_node.runtime.event_loop`)
EVENT_LOOP_PARAMETERS = (
    ('event_loop', EVENT_LOOPS[0], 'the node\'s event loop: "waitset" (runtime.event_loop, a '
     'kept wait set, everything ready run per wake-up) or "executor" (rclpy '
     'SingleThreadedExecutor) [choice]', None, True, EVENT_LOOPS),
)

#: lean_steer_node: ``(name, default, description, (lo, hi) or None, read_only[, choices])``
LEAN_STEER_PARAMETERS = (
    ('sync', 'exact', 'exact (answer each sample set with one stamp; lockstep sim) or latest '
     '(timer at rate_hz on the newest samples; drivers)', None, False, SYNCS),
    ('speed', 6.0, 'speed [m/s]', (0.0, 30.0), False),
    ('wheel_radius', 0.3, 'wheel_radius [m]', (0.05, 1.0), False),
    ('k_phi', 10.0, 'k_phi [1/s]', (0.0, 100.0), False),
    ('k_phidot', 2.0, 'k_phidot [1]', (0.0, 100.0), False),
    ('k_steer', 2.0, 'k_steer [1/s]', (0.0, 100.0), False),
    ('rate_hz', 100.0, 'rate_hz [Hz]', (1.0, 1000.0), False),
    ('stale_timeout', 0.1, 'stale_timeout [s]', (0.001, 3600.0), False),
)

#: the MCAP chunk sizes bag_recorder accepts [byte] (moto_sim_node.bag.writer's MIN_CHUNK and
#: ROSBAGS_MAX_CHUNK, the rosbags limit)
RECORDER_CHUNK_RANGE = (1024, 2 ** 20)
#: bag_recorder ``compression``
RECORDER_COMPRESSIONS = ('none', 'zstd')

#: bag_recorder: ``(name, default, description, (lo, hi) or None, read_only[, choices])``
RECORDER_PARAMETERS = (
    ('output', '', 'bag directory to create; empty for rosbag2_<date>-<time> in the working '
     'directory', None, True),
    ('topics', [], 'topics to record; empty for all', None, False),
    ('exclude_topics', [], 'topics never recorded', None, False),
    ('include_hidden_topics', False, 'also record hidden topics (a name segment starting with '
     '_)', None, False),
    ('discovery_period', 0.2, 'ROS graph poll period for new topics [s]', (0.01, 60.0), False),
    ('chunk_size', RECORDER_CHUNK_RANGE[1], 'MCAP chunk size, uncompressed [byte]; at most '
     f'{RECORDER_CHUNK_RANGE[1]} (rosbags limit)', RECORDER_CHUNK_RANGE, False),
    ('chunk_duration', 1.0, 'write the open chunk to disk at least this often [s]; 0 only when '
     'full', (0.0, 3600.0), False),
    ('compression', 'none', "chunk compression: 'none' or 'zstd'", None, False,
     RECORDER_COMPRESSIONS),
    ('max_bag_size', 0, 'split to a new file after this many bytes [byte]; 0 never',
     (0, 2 ** 62), False),
    ('max_bag_duration', 0.0, 'split to a new file after this much log time [s]; 0 never',
     (0.0, 1e9), False),
    ('status_period', 5.0, 'period of the status line (message counts) [s]; 0 never',
     (0.0, 3600.0), False),
    ('drain_timeout', 2.0, 'at shutdown, time allowed to take messages still queued [s]',
     (0.0, 60.0), False),
    ('min_wake_interval', 0.0, 'event_loop waitset: shortest time between two wake-ups, so '
     'that more messages are taken per wake-up (they queue in the KEEP_ALL readers meanwhile) '
     '[s]; 0 wakes at once', (0.0, 1.0), False),
)

#: bag_player: the sensor topics replayed in lockstep when ``lockstep_topics`` is empty
PLAYER_LOCKSTEP_TOPICS = ('/imu/data', '/odom', '/joint_states')

#: bag_player: ``(name, default, description, (lo, hi) or None, read_only[, choices])``
PLAYER_PARAMETERS = (
    ('bag', '', 'bag directory (or .mcap / .db3 file) to replay', None, False),
    ('rate', 1.0, 'playback speed factor [1]', (1e-3, 1e3), False),
    ('topics', [], 'topics to replay; empty for all', None, False),
    ('exclude_topics', [], 'topics never replayed', None, False),
    ('remap', [], 'topic remappings FROM:=TO', None, False),
    ('loop', False, 'start over at the end of the bag', None, False),
    ('start_offset', 0.0, 'skip this much bag time at the start [s]', (0.0, 1e9), False),
    ('publish_clock', True, 'publish /clock from bag time', None, False),
    ('clock_rate', 100.0, '/clock messages per wall second [Hz]; 0 before every message',
     (0.0, 1e4), False),
    ('start_delay', 0.5, 'wait after creating the publishers, for discovery [s]', (0.0, 60.0),
     False),
    ('wait_for_subscribers', 0, 'wait until every topic has this many subscribers', (0, 1000),
     False),
    ('wait_timeout', 10.0, 'longest wait for subscribers or a controller [s]', (0.0, 3600.0),
     False),
    ('lockstep', False, 'replay sample by sample, waiting for each answering command', None,
     False),
    ('lockstep_topics', [], 'sensor topics replayed in lockstep; empty for '
     + ', '.join(PLAYER_LOCKSTEP_TOPICS), None, False),
    ('lockstep_trigger', '/imu/data', 'the sensor topic whose sample each command answers',
     None, False),
    ('command_topic', '/moto/command', 'the answering command topic', None, False),
    ('lockstep_timeout', 5.0, 'longest wait for one answer [s]', (0.001, 3600.0), False),
    ('lockstep_report', '', 'JSON file for the lockstep tally; empty for none', None, False),
    ('lockstep_check', True, 'refuse, before waiting, a bag whose recorded commands cannot be '
     'reproduced sample by sample (a realtime or hardware run)', None, False),
)
