"""
The offline closed loop without ROS: one harness, two plants' paths (tests, sweeps, benches).

Both entry points run the same controller core each period (:func:`_reference_point`:
the velocity field in path following, the time reference in tracking; then the EIC step)
after the same estimator set-up (:func:`_estimator_config`), and log into a
:class:`LoopLog`:

- :func:`run_closed_loop`: the Lagrangian plant stepped directly (the fast path: >= 100x
  real time with the compiled EIC step).
- :func:`run_sim_loop`: any plant through the simulator core that ``sim_node`` wraps.

:func:`run_closed_loop`, one control period ``dt`` (default 10 ms, 100 Hz): sample the
sensors at the plant state (or take the true state when ``noise`` is None), estimate, run
the controller (EIC tracking of a time reference, or velocity-field path following), hold
the command over the period while the plant integrates (RK4 at its own step). The
controller never reads the plant state when sensors are used. All coordinates SAE; scenario
numbers given in ENU are used as SAE numbers unchanged (the curves come out mirrored, as the
interface contract says).
"""

from collections import deque
from dataclasses import dataclass
from functools import lru_cache
import math
import operator
import time
from typing import Optional

from moto_dynamics import frames
from moto_dynamics.lagrangian.model import evaluate, LagrangianPlant, OUT, S
from moto_dynamics.lagrangian.steady_turn import start_state
from moto_dynamics.params import LagrangianParams
from moto_dynamics.sensors import NoiseConfig, SensorModel
import numpy as np

from ..eic import BikeState, eic_init, eic_step_function, EICConfig, EICFlags
from ..estimator import estimator_init, estimator_update, EstimatorConfig
from ..estimator import reading_from_samples, SensorReading
from ..velocity_field import VelocityFieldGains, vf_step

__all__ = ['LoopLog', 'SIM_COLS', 'true_bike_state', 'sensor_reading', 'run_closed_loop',
           'run_sim_loop']

_COLS = ('t', 'X', 'Y', 'psi', 'phi', 'phi_dot', 'v_rx', 'v_ry', 'steer', 'phi_e', 'tau',
         'tau_dot', 'gamma_f', 'gamma_r', 'lam_s_f', 'lam_s_r', 'sat_flags', 'ref_X', 'ref_Y',
         'flags')
#: Columns of the log of :func:`run_sim_loop`.
SIM_COLS = ('t', 'X', 'Y', 'phi', 'steer', 'v_rx', 'tau', 'ref_X', 'ref_Y')


@dataclass
class LoopLog:
    """
    Recorded run: ``data[:, i]`` is column ``cols[i]``.

    ``step_us``: wall time of each controller step (estimator, velocity field, EIC) [us].
    Column ``flags`` is the step's :class:`~moto_control.eic.EICFlags` as a bit mask (bit
    ``i``: ``EICFlags._fields[i]``); :meth:`flag` reads one of them.
    """

    cols: tuple
    data: np.ndarray
    fallen: bool
    t_end: float
    step_us: np.ndarray
    wall: float

    def col(self, name: str) -> np.ndarray:
        """Return one column by name."""
        return self.data[:, self.cols.index(name)]

    def flag(self, name: str) -> np.ndarray:
        """Return one :class:`~moto_control.eic.EICFlags` field per sample (bool array)."""
        bit = 1 << EICFlags._fields.index(name)
        return (self.col('flags').astype(np.int64) & bit) != 0


# plain-int indices (an IntEnum index costs several times a plain int)
_X, _Y, _PSI, _PHI, _PHI_DOT = int(S.X), int(S.Y), int(S.psi), int(S.phi), int(S.phi_dot)
_V_RX, _V_RY, _STEER, _STEER_RATE = int(S.v_rx), int(S.v_ry), int(S.steer), int(S.steer_rate)
_OMEGA_F, _OMEGA_R = int(S.omega_f), int(S.omega_r)
_PSI_DOT = int(OUT.psi_dot)
_GAMMA_F, _GAMMA_R = int(OUT.gamma_f), int(OUT.gamma_r)
_LAM_S_F, _LAM_S_R = int(OUT.lam_s_f), int(OUT.lam_s_r)
_FLAG_BITS = tuple(1 << i for i in range(len(EICFlags._fields)))
_FLAG_MASKS = {}        # EICFlags -> its bit mask (at most 2^10 entries)
#: the state and output columns of the log, in _COLS order
_LOG_STATE = [_X, _Y, _PSI, _PHI, _PHI_DOT, _V_RX, _V_RY, _STEER]
_LOG_OUT = [_GAMMA_F, _GAMMA_R, _LAM_S_F, _LAM_S_R]
#: standard normals of one sample set: IMU, odometry, encoders (SensorModel's fixed counts)
_N_SAMPLES = SensorModel.N_IMU + SensorModel.N_ODOM + SensorModel.N_ENC


def true_bike_state(x) -> BikeState:
    """Return the plant state as the controller's :class:`BikeState` (noise-free runs)."""
    x = x.tolist()
    return BikeState(x[_X], x[_Y], x[_PSI], x[_PHI], x[_PHI_DOT], x[_V_RX], x[_V_RY],
                     x[_STEER], x[_STEER_RATE], x[_OMEGA_F], x[_OMEGA_R])


def sensor_reading(sensors: SensorModel, x: np.ndarray, out: np.ndarray,
                   e: Optional[list] = None) -> SensorReading:
    """
    Return the estimator's SAE reading of one noisy IMU, odometry and encoder sample set.

    The numbers of ``reading_from_samples(sensors.imu(x, out), sensors.odom(x, out),
    sensors.encoders(x))`` (:mod:`moto_control.estimator`), bit for bit, from the same
    noise draws (one ``standard_normal`` call for the three samples' 8 + 6 + 4, the stream
    of three calls), without the message samples: the ROS sign flips of
    :mod:`moto_dynamics.frames` and back are exact negations, written out here, and the
    specific force (not fused by the estimator) is not computed, its noise still drawn.
    test/test_offline_fast.py checks the identity.

    :param sensors: the sensor model (its generator advances by one sample set without ``e``)
    :param x: plant state (SAE)
    :param out: plant outputs at ``x``
    :param e: the sample set's standard normals, if already drawn from ``sensors.rng``
        (:func:`_noise_draws`; the generator is then not advanced here)
    """
    n = sensors.noise
    if e is None:
        e = sensors.rng.standard_normal(_N_SAMPLES).tolist()
    x = x.tolist()
    phi = x[_PHI]
    yaw_rate = -out[_PSI_DOT].item()                 # ROS yaw rate
    # IMU (e[0:8]): roll, yaw, angular velocity in imu_link (ROS), specific force (unused)
    w_av = n.angular_velocity
    w_x = x[_PHI_DOT] + w_av * e[2]
    w_y = -(yaw_rate * math.sin(phi) + w_av * e[3])
    w_z = -(yaw_rate * math.cos(phi) + w_av * e[4])
    # odometry (e[8:14]): ENU position, yaw, twist; encoders (e[14:18])
    return SensorReading(
        x[_X] + n.position * e[8], -(-x[_Y] + n.position * e[9]),
        -(-x[_PSI] + n.yaw * e[10]), x[_V_RX] + n.velocity * e[11],
        -(-x[_V_RY] + n.velocity * e[12]), -(yaw_rate + n.yaw_rate * e[13]),
        phi + n.roll * e[0], -(-x[_PSI] + n.yaw * e[1]), w_x, w_y, w_z,
        -(-x[_STEER] + n.steer * e[14]), -(-x[_STEER_RATE] + n.steer_rate * e[15]),
        x[_OMEGA_F] + n.wheel_speed * e[16], x[_OMEGA_R] + n.wheel_speed * e[17])


def _noise_draws(rng: np.random.Generator, count: int, chunk: int = 256):
    """
    Yield ``count`` sample sets of standard normals (lists of :data:`_N_SAMPLES`).

    Drawn ``chunk`` sets at a time: the generator fills an array in order, so these are the
    numbers of one ``standard_normal(_N_SAMPLES)`` call per set, and after all ``count``
    sets the generator is where those calls would have left it.
    """
    while count > 0:
        m = min(chunk, count)
        yield from rng.standard_normal((m, _N_SAMPLES)).tolist()
        count -= m


class _LastEvaluation:
    """A trajectory whose last ``evaluate`` is kept: the log reads the point vf_step read."""

    def __init__(self, traj):
        self.traj = traj
        self.t = None
        self.value = None

    def evaluate(self, t: float) -> np.ndarray:
        if t != self.t:
            self.value = self.traj.evaluate(t)
            self.t = t
        return self.value


def _check_mode(reference, path) -> None:
    """Refuse anything but exactly one of a tracking reference or a path."""
    if (reference is None) == (path is None):
        raise ValueError('give exactly one of reference (tracking) or path (path following)')


def _estimator_config(noise: NoiseConfig, dt: float) -> EstimatorConfig:
    """
    Return the estimator's default configuration for sensors with ``noise`` at ``dt``.

    Kept per ``(noise, dt)`` (both frozen): its steady-state gains (three Riccati equations)
    are worked out once, not once a run.
    """
    if type(noise) is NoiseConfig:
        return _estimator_config_of(noise, float(dt))
    return _estimator_config_of.__wrapped__(noise, dt)


@lru_cache(maxsize=64)
def _estimator_config_of(noise, dt):
    return EstimatorConfig(dt=dt, roll=max(noise.roll, 1e-4), yaw=max(noise.yaw, 1e-4),
                           velocity=max(noise.velocity, 1e-3))


def _reference_point(reference, path, vf, tau: float, xb: BikeState, t: float, dt: float):
    """
    Return ``(tau_next, ref, tau_dot)``: the reference the EIC step tracks this period.

    Path following (``path``): the velocity field's point at the estimate, tau advanced by
    it; tracking: ``reference`` at ``t``, tau unchanged and ``tau_dot`` 1.
    """
    if path is not None:
        c, s = math.cos(xb.psi), math.sin(xb.psi)
        Xd, Yd = c * xb.v_rx - s * xb.v_ry, s * xb.v_rx + c * xb.v_ry
        tau_n, ref, fp = vf_step(path, vf, tau, xb.X, xb.Y, dt, Xd, Yd)
        return tau_n, ref, fp.lambda1
    return tau, reference.evaluate(t), 1.0


def run_closed_loop(plant_params: LagrangianParams, cfg: EICConfig, x0: np.ndarray,
                    T: float, reference=None, path=None,
                    vf_gains: Optional[VelocityFieldGains] = None,
                    noise: Optional[NoiseConfig] = None, seed: int = 0,
                    est_cfg: Optional[EstimatorConfig] = None, dt: float = 0.01,
                    record_every: int = 1, command_delay: int = 0,
                    compiled: Optional[bool] = None) -> LoopLog:
    """
    Run the closed loop for ``T`` [s]; stop early if the bike falls.

    :param plant_params: the plant's parameters (may differ from ``cfg.params``)
    :param cfg: controller configuration (its ``params`` are the controller's model)
    :param x0: initial plant state (SAE); None: the start of
        :func:`moto_dynamics.lagrangian.steady_turn.start_state` on ``reference`` at t = 0 (in
        its steady turn where it curves; tracking mode only)
    :param T: duration [s]
    :param reference: time-parameterised ``Trajectory`` (tracking mode)
    :param path: path ``Trajectory`` in tau (path-following mode, with ``vf_gains``)
    :param vf_gains: velocity-field gains
    :param noise: sensor noise (None: the controller reads the true state)
    :param seed: noise seed
    :param est_cfg: estimator configuration (default: from ``noise`` levels)
    :param dt: control period [s]
    :param record_every: log every n-th step
    :param command_delay: control periods between a command and the period it is applied in,
        beyond the one-period hold of the sampled loop (a sensor-to-actuator latency of
        ``command_delay * dt``); until the first command arrives the steering rate is 0 and
        the wheel-speed commands are the wheels' initial spin rates [1]
    :param compiled: the EIC step compiled (:func:`moto_control.eic.compiled.eic_step_jit`,
        the same commands to rounding) or the plain-Python reference
        (:func:`moto_control.eic.eic_step`); None: compiled where numba is on
        (``MOTO_NO_JIT`` unset) and :mod:`moto_control.eic.compiled` knows the configuration
        (:func:`moto_control.eic.eic_step_function`)
    """
    _check_mode(reference, path)
    if x0 is None:
        if reference is None:
            raise ValueError('x0=None (start on the reference) needs a tracking reference')
        x0 = start_state(plant_params, reference.evaluate(0.0))
    vf = vf_gains or VelocityFieldGains()
    step = eic_step_function(compiled)
    plant = LagrangianPlant(plant_params, x0)
    sensors = None
    if noise is not None:
        sensors = SensorModel(plant_params, noise, seed)
        if est_cfg is None:
            est_cfg = _estimator_config(noise, dt)

    o = np.empty(len(OUT))
    dx = np.empty(len(S))
    if path is not None:
        path = _LastEvaluation(path)
    n = int(round(T / dt))
    # one noise sample set per period (the first measurement and n - 1 in the loop)
    draws = _noise_draws(sensors.rng, max(n, 1)) if sensors is not None else None

    def measure(evaluated=False):
        if not evaluated:          # outputs at the sample instant (else: the step's)
            evaluate(plant.x, plant.u, plant.p, dx, o)
        if sensors is None:
            return None, true_bike_state(plant.x)
        return sensor_reading(sensors, plant.x, o, next(draws)), None

    z, xb = measure()
    est = None
    if z is not None:
        est = estimator_init(est_cfg, z)
        est, xb = estimator_update(est_cfg, est, z)
    st = eic_init(cfg, xb)
    pending = deque([(0.0, float(plant.x[S.omega_f]), float(plant.x[S.omega_r]))]
                    * int(command_delay))
    tau = 0.0
    rows, xs, outs, step_us = [], [], [], np.empty(n)
    omega_max = plant_params.omega_max
    isfinite, perf_counter = math.isfinite, time.perf_counter
    wall0 = perf_counter()
    k = 0
    for k in range(n):
        t = k * dt
        if k > 0:
            z, xb = measure(True)
        t0 = perf_counter()
        if k > 0 and z is not None:
            est, xb = estimator_update(est_cfg, est, z)
        tau_n, ref, tau_dot = _reference_point(reference, path, vf, tau, xb, t, dt)
        st, out = step(cfg, st, xb, ref, dt)
        step_us[k] = (perf_counter() - t0) * 1e6
        if k % record_every == 0:
            refp = path.evaluate(tau)[0] if path is not None else ref[0]
            fl = out.flags
            mask = _FLAG_MASKS.get(fl)
            if mask is None:
                mask = _FLAG_MASKS[fl] = float(sum(map(operator.mul, fl, _FLAG_BITS)))
            xs.append(plant.x)      # not copied: each plant step makes a new array
            outs.append(o.copy())   # the logged outputs picked in _log_table
            rows.append((t, out.phi_e, tau, tau_dot,
                         float(fl.front_saturated or fl.rear_saturated), refp[0], refp[1],
                         mask))
        # a passive front (nan command: none): the brake released, the wheel rolls freely
        om_f = out.omega_f if isfinite(out.omega_f) else omega_max
        pending.append((out.steer_rate, om_f, out.omega_r))
        plant.step(pending.popleft(), dt, (dx, o))      # and the next sample's outputs
        tau = tau_n
        if plant.fallen:
            break
    wall = time.perf_counter() - wall0
    return LoopLog(_COLS, _log_table(rows, xs, outs), bool(plant.fallen), plant.t,
                   step_us[:k + 1], wall)


def run_sim_loop(sim, cfg: EICConfig, T: float, reference=None, path=None,
                 vf_gains: Optional[VelocityFieldGains] = None,
                 est_cfg: Optional[EstimatorConfig] = None,
                 compiled: Optional[bool] = False) -> LoopLog:
    """
    Run the controller against a :class:`~moto_dynamics.simulator.Simulator` for ``T`` [s].

    The simulator core (the one ``sim_node`` wraps: a Lagrangian or a multibody plant,
    :func:`moto_dynamics.simulator.make_plant`, its sensors in ROS axes with their noise)
    against the controller core as ``controller_node`` runs it, in lockstep at the
    simulator's rate: each period the samples are read in the controller's SAE axes
    (:func:`~moto_control.estimator.reading_from_samples`, through
    :mod:`moto_dynamics.frames`), estimated, the reference taken (:func:`_reference_point`)
    and the EIC step's command goes back in ROS signs (``frames.command_from_sae``; a
    passive front wheel's command names only ``steering`` and ``rear_wheel``), held over
    the period. Stops early when the plant falls.

    The reference (``reference`` or ``path``) is in the controller's SAE axes (for a
    scenario's ENU curve: :class:`~moto_control.references.spec.SaeReference`). The log has
    the columns :data:`SIM_COLS`: ``t, X, Y, phi, steer, v_rx, tau`` (ground truth, SAE: the
    multibody plant's C2; ``steer`` the estimate) and ``ref_X, ref_Y`` (the reference point,
    SAE); no step timings (``step_us`` empty).

    :param sim: the simulator at its start (plant, initial state, noise and seed set)
    :param cfg: controller configuration (its ``params`` are the controller's model)
    :param T: duration [s]
    :param reference: time-parameterised ``Trajectory`` in SAE axes (tracking mode)
    :param path: path ``Trajectory`` in tau, SAE axes (path following, with ``vf_gains``)
    :param vf_gains: velocity-field gains
    :param est_cfg: estimator configuration (default: from the simulator's noise levels)
    :param compiled: the EIC step, as :func:`run_closed_loop` takes it (default the
        plain-Python reference, as ``sim_node``'s lockstep partner ran it)
    """
    from moto_dynamics.simulator import ACTUATED_NAMES, COMMAND_NAMES  # the sim's, on use
    _check_mode(reference, path)
    vf = vf_gains or VelocityFieldGains()
    step = eic_step_function(compiled)
    dt = float(sim.period)
    if est_cfg is None:
        est_cfg = _estimator_config(sim.sensors.noise, dt)
    if path is not None:
        path = _LastEvaluation(path)
    names = ACTUATED_NAMES if sim.front_passive else COMMAND_NAMES
    n = int(round(T / dt))
    rows = []
    tau = 0.0
    est = st = None
    wall0 = time.perf_counter()
    for k in range(n):
        s = sim.sample()
        gt = s.truth_odom
        X, Y = frames.position_from_ros(gt.x, gt.y)
        z = reading_from_samples(s.imu, s.odom, s.encoders)
        if est is None:
            est = estimator_init(est_cfg, z)
        est, xb = estimator_update(est_cfg, est, z)
        if st is None:
            st = eic_init(cfg, xb)
        tau_n, ref, _ = _reference_point(reference, path, vf, tau, xb, k * dt, dt)
        st, out = step(cfg, st, xb, ref, dt)
        refp = path.evaluate(tau)[0] if path is not None else ref[0]
        rows.append((k * dt, X, Y, frames.roll_from_ros(gt.roll), xb.steer, gt.v_x, tau,
                     refp[0], refp[1]))
        u = frames.command_from_sae((out.steer_rate, out.omega_f, out.omega_r))
        if sim.front_passive:
            cmd = (u[0], u[2])
        else:
            cmd = tuple(u)
        sim.command(names, [float(c_) for c_ in cmd])
        sim.advance()
        tau = tau_n
        if sim.fallen:
            break
    wall = time.perf_counter() - wall0
    return LoopLog(SIM_COLS, np.array(rows), bool(sim.fallen), sim.t, np.zeros(0), wall)


def _log_table(rows, xs, outs) -> np.ndarray:
    """Return the (n, len(_COLS)) log from the per-sample scalars, states and outputs."""
    if not rows:
        return np.array([])
    r, x, o = np.array(rows), np.array(xs)[:, _LOG_STATE], np.array(outs)[:, _LOG_OUT]
    # _COLS: t, 8 states, phi_e, tau, tau_dot, 4 outputs, sat_flags, ref_X, ref_Y, flags
    return np.column_stack([r[:, :1], x, r[:, 1:4], o, r[:, 4:]])
