"""
Sampled simulator core: plant, sensors, command checking and failsafe (no ROS).

:class:`Simulator` is what ``moto_sim_node.sim_node`` wraps. It advances the plant one
control period at a time with a held command and returns, for each sample ``k`` at the sim
time ``t_k = t0 + k * period`` (integer nanoseconds), the IMU, odometry, encoder and
ground-truth samples of :mod:`moto_dynamics.sensors`. All quantities it takes and returns are
in ROS axes (REP 103); it converts to the plant's axes through :mod:`moto_dynamics.frames`.

Plants. The simulator runs any plant behind the small :class:`SimPlant` interface: reset,
``step(u, duration)`` with the ROS command held, the noise-free sensor quantities, the ground
truth with its names, the limits it checks commands against. :class:`LagrangianSimPlant` is
the Lagrangian plant (SAE, :mod:`moto_dynamics.lagrangian.model`); the multibody plant with its
inner loops is :class:`moto_dynamics.multibody.sim_plant.MultibodySimPlant`. :func:`make_plant`
builds either from a model name and a parameter set. The sensor noise
(:class:`moto_dynamics.sensors.SensorModel`) is the same for both.

Commands (``/moto/command``, ROS signs) are ``(names, velocity)``, matched by name in any
order, in one of two forms: the three joints :data:`COMMAND_NAMES` (steering rate [rad/s],
front and rear wheel-speed commands [rad/s]), or only the actuated joints
:data:`ACTUATED_NAMES` (``steering``, ``rear_wheel``), as a controller of a bike with a passive
front wheel (``front_passive``: the pocket bike) sends. :func:`check_command` rejects a command
whose names are unknown or repeated, that lacks ``steering`` or ``rear_wheel``, whose lengths
disagree, or that holds a NaN or Inf in a value it uses; it clamps the rest to the actuator
limits of the parameter set (``|steer rate| <= steer_rate_max``, wheel speeds in
``[0, omega_max]``; the plant itself keeps the front wheel from driving). Without a
``front_wheel`` entry the front brake is released (the command is ``omega_max``: the wheel
rolls freely). With a passive front a ``front_wheel`` entry is ignored (reported in
:attr:`CommandResult.ignored`) and the front command is 0 (the plant ignores it anyway).

Failsafe: when no good command has arrived for more than ``timeout`` seconds of sim time, the
steering is held (zero steer-rate command) and both wheel-speed commands ramp from the wheels'
spin rates at that moment down to zero, at ``brake_decel / r``: a gentle brake. A good command
ends the failsafe.

Fall: once the plant reports a fall (or a non-finite state), it stops integrating. The
samples then show the bike lying still where it fell: the last state with every rate,
velocity, slip and acceleration set to zero, and no tyre forces.
"""

import copy
from dataclasses import dataclass
import math
from typing import Protocol

import numpy as np

from . import frames

from . import sensors
from .lagrangian.model import initial_state, LagrangianPlant, OUT, S
from .lagrangian.steady_turn import steady_command, steady_state
from .params import LagrangianParams, MODELS  # noqa: F401 - MODELS: make_plant's models

__all__ = ['COMMAND_NAMES', 'ACTUATED_NAMES', 'InitialState', 'FailsafeConfig', 'CommandResult',
           'check_command', 'steps_per_period', 'SimSample', 'Simulator', 'TRUTH_NAMES',
           'SimPlant', 'LagrangianSimPlant', 'make_plant', 'MODELS', 'COMMAND_TRUTH_NAMES']

#: ``/moto/command`` joint names, in the order of the plant input.
COMMAND_NAMES = ('steering', 'front_wheel', 'rear_wheel')
#: The joints every command must name (a passive front wheel takes no command).
ACTUATED_NAMES = ('steering', 'rear_wheel')

#: Names the simulator appends to a plant's ground truth: the applied command, the failsafe.
COMMAND_TRUTH_NAMES = ('applied_steer_rate_cmd [rad/s]', 'applied_front_wheel_cmd [rad/s]',
                       'applied_rear_wheel_cmd [rad/s]', 'failsafe [1]')
#: Names of :attr:`SimSample.truth` with the Lagrangian plant (:attr:`Simulator.truth_names`
#: gives them for any plant).
TRUTH_NAMES = sensors.GROUND_TRUTH_NAMES + COMMAND_TRUTH_NAMES

_NS = 1_000_000_000


@dataclass(frozen=True)
class InitialState:
    """
    Initial state in ``odom`` (ENU, REP 103).

    With ``curvature`` 0: rolling freely at ``v0``, zero slip, leaning ``roll``. Otherwise the
    plant's own steady turn of that path curvature at the speed ``v0`` of C2
    (:func:`moto_dynamics.lagrangian.steady_turn.steady_state`: roll, steer, side slip and wheel
    speeds
    solved; ``roll`` must then be 0), heading ``yaw``; the Lagrangian plant only.
    """

    x: float = 0.0      #: C2 position east [m]
    y: float = 0.0      #: C2 position north [m]
    yaw: float = 0.0    #: yaw, counter-clockwise from east [rad]
    v0: float = 0.1     #: forward speed (speed of C2) [m/s] (the paper's 0.1 m/s start)
    roll: float = 0.0   #: roll, positive right side down [rad]
    curvature: float = 0.0  #: path curvature of C2, positive turning left [1/m]

    def __post_init__(self):
        """Check that a steady-turn start gives no roll of its own."""
        if self.curvature != 0.0 and self.roll != 0.0:
            raise ValueError('a steady-turn start (curvature != 0) sets its own roll; give '
                             f'roll = 0, not {self.roll}')

    def to_sae(self, params: LagrangianParams) -> np.ndarray:
        """
        Return the plant state (SAE) of this initial state.

        :raises moto_dynamics.errors.SteadyTurnError: the plant holds no such steady turn
        """
        X, Y = frames.position_from_ros(self.x, self.y)
        psi = frames.yaw_from_ros(self.yaw)
        if self.curvature != 0.0:
            return steady_state(params, self.v0, frames.curvature_from_ros(self.curvature),
                                X, Y, psi)
        return initial_state(params, v0=self.v0, X=X, Y=Y, psi=psi,
                             phi=frames.roll_from_ros(self.roll))


@dataclass(frozen=True)
class FailsafeConfig:
    """Command timeout and failsafe braking."""

    timeout: float = 0.5       #: sim time without a good command before the failsafe [s]
    brake_decel: float = 1.0   #: failsafe deceleration of the wheel-speed commands [m/s^2]

    def __post_init__(self):
        """Check the values."""
        if not (math.isfinite(self.timeout) and self.timeout > 0.0):
            raise ValueError(f'failsafe timeout must be > 0 s, got {self.timeout}')
        if not (math.isfinite(self.brake_decel) and self.brake_decel >= 0.0):
            raise ValueError(f'failsafe brake_decel must be >= 0 m/s^2, got {self.brake_decel}')


@dataclass(frozen=True)
class CommandResult:
    """Outcome of :func:`check_command`."""

    accepted: bool                  #: False: rejected, the last good command stays
    clamped: bool                   #: some value was clamped to an actuator limit
    command: np.ndarray = None      #: ROS triple in :data:`COMMAND_NAMES` order, after clamping
    reason: str = ''                #: why it was rejected or what was clamped
    ignored: tuple = ()             #: names present but not used (front_wheel, passive front)


def check_command(names, velocity, params: LagrangianParams) -> CommandResult:
    """
    Validate a ``/moto/command`` and clamp it to the actuator limits.

    :param names: joint names: a permutation of :data:`COMMAND_NAMES` or of
        :data:`ACTUATED_NAMES`
    :param velocity: values for ``names``: [rad/s] steering rate and wheel speeds, ROS signs
    :param params: plant limits (``steer_rate_max``, ``omega_max``, ``front_passive``)
    """
    names = list(names)
    values = list(velocity)
    if len(values) != len(names):
        return CommandResult(False, False, reason=f'{len(names)} names but {len(values)} '
                                                  'velocity values')
    unknown = [n for n in names if n not in COMMAND_NAMES]
    if unknown:
        return CommandResult(False, False, reason=f'unknown joint names {unknown}; expected '
                                                  f'{list(COMMAND_NAMES)} or '
                                                  f'{list(ACTUATED_NAMES)}')
    if len(set(names)) != len(names):
        return CommandResult(False, False, reason=f'repeated joint names in {names}')
    missing = [n for n in ACTUATED_NAMES if n not in names]
    if missing:
        return CommandResult(False, False, reason=f'missing joint names {missing}')
    passive = bool(getattr(params, 'front_passive', False))
    ignored = ('front_wheel',) if passive and 'front_wheel' in names else ()
    given = {n: float(v) for n, v in zip(names, values) if n not in ignored}
    bad = [n for n in COMMAND_NAMES if n in given and not math.isfinite(given[n])]
    if bad:
        return CommandResult(False, False, reason=f'non-finite values for {bad}')
    # no front entry: brake released (omega_max, the wheel rolls freely); passive: unused 0
    front = 0.0 if passive else given.get('front_wheel', params.omega_max)
    cmd = np.array([given['steering'], front, given['rear_wheel']])
    lo = np.array([-params.steer_rate_max, 0.0, 0.0])
    hi = np.array([params.steer_rate_max, params.omega_max, params.omega_max])
    clamped = np.minimum(np.maximum(cmd, lo), hi)
    changed = [f'{n} {v:.6g} -> {c:.6g} rad/s' for n, v, c in zip(COMMAND_NAMES, cmd, clamped)
               if c != v]
    return CommandResult(True, bool(changed), clamped, '; '.join(changed), ignored)


def steps_per_period(rate_hz: float, dt: float) -> int:
    """
    Return the plant steps per control period; raise ValueError unless it is whole.

    :param rate_hz: control (sensor) rate [Hz]
    :param dt: plant step [s]
    """
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        raise ValueError(f'rate {rate_hz} Hz must be positive')
    n = int(round(1.0 / (rate_hz * dt)))
    if n < 1 or abs(n * dt * rate_hz - 1.0) > 1e-9:
        raise ValueError(f'the period 1/{rate_hz:g} Hz is not a whole number of plant steps '
                         f'of {dt:g} s')
    return n


@dataclass(frozen=True)
class SimSample:
    """Everything published for one sample ``k`` (ROS axes)."""

    k: int                              #: sample index since the start
    t_ns: int                           #: sim time of the sample [ns]
    imu: sensors.ImuSample              #: noisy IMU
    odom: sensors.OdomSample            #: noisy odometry (yaw only)
    encoders: sensors.EncoderSample     #: noisy encoders
    truth_odom: sensors.OdomSample      #: noise-free pose with roll, twist as on /odom
    truth: np.ndarray                   #: values of :data:`TRUTH_NAMES`
    fallen: bool                        #: the bike has fallen (or the state went non-finite)
    status: int                         #: plant status: 0 ok, 1 fallen, 2 non-finite
    failsafe: bool                      #: the command-timeout failsafe is active
    saturated_front: bool               #: front tyre beyond its peak slip
    saturated_rear: bool                #: rear tyre beyond its peak slip
    plant_values: tuple = ()            #: plant-specific diagnostics ((name, value), ...)


class SimPlant(Protocol):
    """
    What :class:`Simulator` needs of a plant (all quantities in ROS axes).

    ``params`` holds the limits the simulator reads: ``steer_rate_max``, ``omega_max`` (command
    clamps), ``r`` (failsafe ramp), ``roll_limit`` and ``dt``. ``plant`` is the underlying
    plant object (with its state ``x`` and time ``t``). After a fall the plant stops
    integrating and its samples show the bike lying still.
    """

    params: object
    plant: object
    truth_names: tuple

    @property
    def fallen(self) -> bool:
        """Return True once the bike has fallen or its state went non-finite."""

    @property
    def status(self) -> int:
        """Return 0 running, 1 fallen, 2 stopped on a non-finite state."""

    def reset(self, initial: InitialState, t: float = 0.0) -> None:
        """Put the bike at ``initial`` at time ``t`` [s]."""

    def step(self, u_ros: np.ndarray, duration: float) -> None:
        """Integrate ``duration`` [s] with the ROS command triple ``u_ros`` held."""

    def wheel_rates(self) -> tuple:
        """Return the encoder spin rates ``(front, rear)`` [rad/s]."""

    def imu_truth(self) -> sensors.ImuSample:
        """Return the noise-free IMU sample."""

    def odom_truth(self, full_attitude: bool = False) -> sensors.OdomSample:
        """Return the noise-free odometry of C2 (roll included if ``full_attitude``)."""

    def encoder_truth(self) -> sensors.EncoderSample:
        """Return the noise-free encoder sample."""

    def ground_truth(self) -> np.ndarray:
        """Return the ground-truth values in ``truth_names`` order."""

    def saturation(self) -> tuple:
        """Return ``(front, rear)`` tyre saturation flags."""

    def diagnostics(self) -> dict:
        """Return plant-specific diagnostic values ``{name: value}``."""


class LagrangianSimPlant:
    """The Lagrangian plant (SAE) behind :class:`SimPlant`: sensors of :mod:`.sensors`."""

    truth_names = sensors.GROUND_TRUTH_NAMES

    def __init__(self, params: LagrangianParams):
        """Create the plant (its state is set by :meth:`reset`)."""
        self.params = params
        self.plant = LagrangianPlant(params, InitialState().to_sae(params))
        self.wheel_angles = (0.0, 0.0)
        self._lying = None
        self._out_key = self._out = None    # the outputs of the last (x, u) evaluated

    @property
    def fallen(self) -> bool:
        """Return True once the bike has fallen or its state went non-finite."""
        return bool(self.plant.fallen)

    @property
    def status(self) -> int:
        """Return the plant status: 0 ok, 1 fallen, 2 non-finite."""
        return int(self.plant.status)

    def reset(self, initial: InitialState, t: float = 0.0) -> None:
        """Put the bike at ``initial`` (ENU) at time ``t`` [s]; wheel angles restart at 0."""
        self.plant.reset(initial.to_sae(self.params), t=t)
        self.wheel_angles = (0.0, 0.0)
        self._lying = None

    def wheel_rates(self) -> tuple:
        """Return the wheel spin rates ``(front, rear)`` [rad/s]."""
        x = self.plant.x
        return float(x[S.omega_f]), float(x[S.omega_r])

    def step(self, u_ros: np.ndarray, duration: float) -> None:
        """Integrate ``duration`` [s] with ``u_ros`` held; integrate the wheel angles."""
        if self.plant.fallen:
            return
        x_before = self.plant.x.copy()
        self.plant.step(frames.command_to_sae(*u_ros), duration)
        if self.plant.fallen:
            self._make_lying()
        else:
            self.wheel_angles = sensors.integrate_wheel_angles(
                self.wheel_angles, x_before, self.plant.x, duration)

    def _make_lying(self) -> None:
        """Freeze the fallen bike at rest: zero rates, velocities, slips and tyre forces."""
        x = self.plant.x.copy()
        for i in (S.phi_dot, S.v_rx, S.v_ry, S.steer_rate, S.omega_f, S.omega_r, S.lam_g_f,
                  S.lam_g_r, S.a_Gx):
            x[i] = 0.0
        x[S.steer_ref] = x[S.steer]
        self.plant.x = x  # the plant stops integrating once fallen; show it at rest
        out = self.plant.outputs()['_out'].copy()
        for i in (OUT.phi_ddot, OUT.v_rx_dot, OUT.v_ry_dot, OUT.psi_dot, OUT.psi_ddot,
                  OUT.omega_sigma, OUT.F_fx, OUT.F_fy, OUT.F_rx, OUT.F_ry, OUT.gamma_f,
                  OUT.gamma_r, OUT.a_Gx_true, OUT.M_s, OUT.tau_s, OUT.sat_f, OUT.sat_r,
                  OUT.v_fxw, OUT.lam_s_f, OUT.lam_s_r):
            out[i] = 0.0
        self._lying = (x, out)

    def state_and_outputs(self) -> tuple:
        """Return ``(x, out)`` (SAE) of the current sample, the lying state after a fall."""
        if self.plant.fallen:
            if self._lying is None:
                self._make_lying()
            return self._lying
        # one evaluation per (x, u): a sample asks for them six times (IMU, odometry twice,
        # encoders, ground truth, saturation)
        x = self.plant.x
        key = (x.tobytes(), self.plant.u.tobytes())
        if key != self._out_key:
            self._out_key, self._out = key, self.plant.outputs()['_out']
        return x, self._out

    def imu_truth(self) -> sensors.ImuSample:
        """Return the noise-free IMU sample."""
        return sensors.imu_truth(*self.state_and_outputs(), self.params)

    def odom_truth(self, full_attitude: bool = False) -> sensors.OdomSample:
        """Return the noise-free odometry of C2."""
        return sensors.odom_truth(*self.state_and_outputs(), full_attitude=full_attitude)

    def encoder_truth(self) -> sensors.EncoderSample:
        """Return the noise-free encoder sample."""
        return sensors.encoder_truth(self.state_and_outputs()[0], self.wheel_angles)

    def ground_truth(self) -> np.ndarray:
        """Return :func:`moto_dynamics.sensors.ground_truth_state` of the current sample."""
        x, out = self.state_and_outputs()
        return sensors.ground_truth_state(x, out, self.fallen, self.plant.status)

    def saturation(self) -> tuple:
        """Return ``(front, rear)``: the tyre is beyond its peak slip."""
        out = self.state_and_outputs()[1]
        return bool(out[OUT.sat_f] > 0.5), bool(out[OUT.sat_r] > 0.5)

    def diagnostics(self) -> dict:
        """Return no plant-specific diagnostics."""
        return {}


def make_plant(model: str = 'lagrangian', params_file: str = 'table1_racing'):
    """
    Return a :class:`SimPlant` of ``model`` with the parameter set ``params_file``.

    :param model: ``'lagrangian'`` or ``'multibody'``
    :param params_file: a set in ``config/params/`` (without ``.yaml``) or a path
    :raises ValueError: unknown model; :class:`moto_dynamics.errors.ParameterError` from the
        parameter file
    """
    if model == 'lagrangian':
        from .params import load_params
        return LagrangianSimPlant(load_params(params_file))
    if model == 'multibody':
        from .multibody.sim_plant import load_multibody_sim_plant
        return load_multibody_sim_plant(params_file)
    raise ValueError(f'model must be one of {list(MODELS)}, got {model!r}')


class Simulator:
    """The plant sampled at a fixed control rate, with held commands and a failsafe."""

    def __init__(self, params, initial: InitialState = InitialState(),
                 noise: sensors.NoiseConfig = sensors.NoiseConfig(), seed: int = 0,
                 rate_hz: float = 100.0, failsafe: FailsafeConfig = FailsafeConfig(),
                 t0_ns: int = 0):
        """
        Create the simulator at sample 0.

        :param params: Lagrangian plant parameters, or any :class:`SimPlant` (e.g. from
            :func:`make_plant`)
        :param initial: initial state (ENU)
        :param noise: sensor noise levels
        :param seed: noise seed
        :param rate_hz: control and sensor rate [Hz]; its period must be whole plant steps
        :param failsafe: command timeout and failsafe braking
        :param t0_ns: sim time of sample 0 [ns]
        """
        model = LagrangianSimPlant(params) if isinstance(params, LagrangianParams) else params
        params = model.params
        if abs(initial.roll) >= params.roll_limit:
            raise ValueError(f'initial roll {initial.roll} rad is beyond the roll limit '
                             f'{params.roll_limit} rad')
        self.model = model
        self.params = params
        self.truth_names = tuple(model.truth_names) + COMMAND_TRUTH_NAMES
        self.steps = steps_per_period(rate_hz, params.dt)
        self.period = self.steps * params.dt
        self.period_ns = int(round(self.period * _NS))
        self.failsafe_config = failsafe
        self.t0_ns = int(t0_ns)
        self.k = 0
        self.plant = model.plant
        self.sensors = sensors.SensorModel(
            params if isinstance(params, LagrangianParams) else None, noise, seed)
        self.reset(initial, seed)

    @property
    def front_passive(self) -> bool:
        """Return True when the plant's front wheel is passive (front commands ignored)."""
        return bool(getattr(self.params, 'front_passive', False))

    # --- time ---
    @property
    def t_ns(self) -> int:
        """Sim time of the current sample [ns]."""
        return self.t0_ns + self.k * self.period_ns

    @property
    def t(self) -> float:
        """Sim time of the current sample [s]."""
        return self.t_ns / _NS

    # --- state changes ---
    def reset(self, initial: InitialState, seed: int = None) -> None:
        """
        Put the bike back to ``initial`` at the current time (time never runs backwards).

        :param initial: initial state (ENU)
        :param seed: restart the noise stream from this seed (None: keep the stream)
        """
        if abs(initial.roll) >= self.params.roll_limit:
            raise ValueError(f'initial roll {initial.roll} rad is beyond the roll limit')
        self.initial = initial
        self.model.reset(initial, t=self.t)
        if seed is not None:
            self.sensors.reset(seed)
        omega0 = initial.v0 / self.params.r
        self.held = np.array([0.0, 0.0 if self.front_passive else omega0, omega0])
        if initial.curvature != 0.0:     # the command that holds the steady turn
            self.held = frames.command_from_sae(steady_command(self.params, self.plant.x))
            if self.front_passive:
                self.held[1] = 0.0
        self.last_command_ns = self.t_ns
        self.failsafe = False
        self._failsafe_start = (0.0, 0.0, 0.0)

    def command(self, names, velocity) -> CommandResult:
        """Check a ``/moto/command`` and hold it if it is good (see :func:`check_command`)."""
        result = check_command(names, velocity, self.params)
        if result.accepted:
            self.held = result.command
            self.last_command_ns = self.t_ns
            self.failsafe = False
        return result

    def _update_failsafe(self) -> None:
        """Start the failsafe once no good command came for longer than the timeout."""
        timeout_ns = int(round(self.failsafe_config.timeout * _NS))
        if not self.failsafe and self.t_ns - self.last_command_ns > timeout_ns:
            self.failsafe = True
            om_f, om_r = self.model.wheel_rates()
            self._failsafe_start = (self.t, om_f, om_r)

    def applied_command(self) -> np.ndarray:
        """Return the command (ROS triple) the plant gets now: held, or the failsafe's."""
        if not self.failsafe:
            return self.held.copy()
        t_fs, om_f, om_r = self._failsafe_start
        drop = self.failsafe_config.brake_decel / self.params.r * (self.t - t_fs)
        front = 0.0 if self.front_passive else max(om_f - drop, 0.0)
        return np.array([0.0, front, max(om_r - drop, 0.0)])

    def advance(self) -> None:
        """Advance one control period with the applied command held."""
        self._update_failsafe()
        self.model.step(self.applied_command(), self.period)
        self.k += 1
        self._update_failsafe()

    def warm_up(self) -> None:
        """
        Run one period on a copy of the plant, so that its compiled code (numba) is built now.

        A fresh numba cache compiles the step on its first call (seconds): without this the
        first period of a run would be that late. The simulator itself is not changed.
        """
        copy.deepcopy(self.model).step(self.applied_command(), self.period)

    def skip_period(self) -> None:
        """Advance the clock one period without integrating (keeps stamps unique on reset)."""
        self.k += 1

    @property
    def fallen(self) -> bool:
        """Return True once the bike has fallen or its state went non-finite."""
        return bool(self.model.fallen)

    # --- output ---
    def sample(self) -> SimSample:
        """Return the samples of the current time (draws one set of noise)."""
        m = self.model
        applied = self.applied_command()
        truth = np.concatenate([m.ground_truth(), applied, [1.0 if self.failsafe else 0.0]])
        sat_f, sat_r = m.saturation()
        return SimSample(
            k=self.k, t_ns=self.t_ns,
            imu=self.sensors.noisy_imu(m.imu_truth()),
            odom=self.sensors.noisy_odom(m.odom_truth()),
            encoders=self.sensors.noisy_encoders(m.encoder_truth()),
            truth_odom=m.odom_truth(full_attitude=True), truth=truth,
            fallen=self.fallen, status=int(m.status), failsafe=self.failsafe,
            saturated_front=sat_f, saturated_rear=sat_r,
            plant_values=tuple(m.diagnostics().items()))
