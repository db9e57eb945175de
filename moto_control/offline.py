"""
Offline closed loop: plant, sensors, estimator and controller without ROS (tests and bench).

One control period ``dt`` (default 10 ms, 100 Hz): sample the sensors at the plant state (or
take the true state when ``noise`` is None), estimate, run the controller (EIC tracking of a
time reference, or velocity-field path following), hold the command over the period while
the plant integrates (RK4 at its own step). The controller never reads the plant state when
sensors are used. All coordinates SAE; scenario numbers given in ENU are used as SAE numbers
unchanged (the curves come out mirrored, as the interface contract says).
"""

from collections import deque
from dataclasses import dataclass
import math
import time
from typing import Optional

from moto_dynamics.lagrangian.model import evaluate, LagrangianPlant, OUT, S
from moto_dynamics.lagrangian.steady_turn import start_state
from moto_dynamics.params import LagrangianParams
from moto_dynamics.sensors import NoiseConfig, SensorModel
import numpy as np

from .eic import BikeState, eic_init, eic_step, EICConfig, EICFlags
from .estimator import estimator_init, estimator_update, EstimatorConfig
from .estimator import reading_from_samples
from .velocity_field import VelocityFieldGains, vf_step

__all__ = ['LoopLog', 'true_bike_state', 'run_closed_loop']

_COLS = ('t', 'X', 'Y', 'psi', 'phi', 'phi_dot', 'v_rx', 'v_ry', 'steer', 'phi_e', 'tau',
         'tau_dot', 'gamma_f', 'gamma_r', 'lam_s_f', 'lam_s_r', 'sat_flags', 'ref_X', 'ref_Y',
         'flags')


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


def true_bike_state(x) -> BikeState:
    """Return the plant state as the controller's :class:`BikeState` (noise-free runs)."""
    return BikeState(float(x[S.X]), float(x[S.Y]), float(x[S.psi]), float(x[S.phi]),
                     float(x[S.phi_dot]), float(x[S.v_rx]), float(x[S.v_ry]),
                     float(x[S.steer]), float(x[S.steer_rate]), float(x[S.omega_f]),
                     float(x[S.omega_r]))


def run_closed_loop(plant_params: LagrangianParams, cfg: EICConfig, x0: np.ndarray,
                    T: float, reference=None, path=None,
                    vf_gains: Optional[VelocityFieldGains] = None,
                    noise: Optional[NoiseConfig] = None, seed: int = 0,
                    est_cfg: Optional[EstimatorConfig] = None, dt: float = 0.01,
                    record_every: int = 1, command_delay: int = 0) -> LoopLog:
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
    """
    if (reference is None) == (path is None):
        raise ValueError('give exactly one of reference (tracking) or path (path following)')
    if x0 is None:
        if reference is None:
            raise ValueError('x0=None (start on the reference) needs a tracking reference')
        x0 = start_state(plant_params, reference.evaluate(0.0))
    vf = vf_gains or VelocityFieldGains()
    plant = LagrangianPlant(plant_params, x0)
    sensors = None
    if noise is not None:
        sensors = SensorModel(plant_params, noise, seed)
        if est_cfg is None:
            est_cfg = EstimatorConfig(dt=dt, roll=max(noise.roll, 1e-4),
                                      yaw=max(noise.yaw, 1e-4),
                                      velocity=max(noise.velocity, 1e-3))

    o = np.empty(len(OUT))
    dx = np.empty(len(S))

    def measure():
        evaluate(plant.x, plant.u, plant.p, dx, o)     # outputs at the sample instant
        if sensors is None:
            return None, true_bike_state(plant.x)
        return reading_from_samples(sensors.imu(plant.x, o), sensors.odom(plant.x, o),
                                    sensors.encoders(plant.x)), None

    z, xb = measure()
    est = None
    if z is not None:
        est = estimator_init(est_cfg, z)
        est, xb = estimator_update(est_cfg, est, z)
    st = eic_init(cfg, xb)
    pending = deque([(0.0, float(plant.x[S.omega_f]), float(plant.x[S.omega_r]))]
                    * int(command_delay))
    tau = 0.0
    n = int(round(T / dt))
    rows, step_us = [], np.empty(n)
    wall0 = time.perf_counter()
    k = 0
    for k in range(n):
        t = k * dt
        if k > 0:
            z, xb = measure()
        t0 = time.perf_counter()
        if k > 0 and z is not None:
            est, xb = estimator_update(est_cfg, est, z)
        tau_dot = 1.0
        if path is not None:
            c, s = math.cos(xb.psi), math.sin(xb.psi)
            Xd, Yd = c * xb.v_rx - s * xb.v_ry, s * xb.v_rx + c * xb.v_ry
            tau_n, ref, fp = vf_step(path, vf, tau, xb.X, xb.Y, dt, Xd, Yd)
            tau_dot = fp.lambda1
        else:
            ref = reference.evaluate(t)
        st, out = eic_step(cfg, st, xb, ref, dt)
        step_us[k] = (time.perf_counter() - t0) * 1e6
        if k % record_every == 0:
            x = plant.x
            refp = path.evaluate(tau)[0] if path is not None else ref[0]
            rows.append((t, x[S.X], x[S.Y], x[S.psi], x[S.phi], x[S.phi_dot], x[S.v_rx],
                         x[S.v_ry], x[S.steer], out.phi_e, tau, tau_dot, o[OUT.gamma_f],
                         o[OUT.gamma_r], o[OUT.lam_s_f], o[OUT.lam_s_r],
                         float(out.flags.front_saturated or out.flags.rear_saturated),
                         refp[0], refp[1], float(sum(1 << i for i, f in enumerate(out.flags)
                                                     if f))))
        # a passive front (nan command: none): the brake released, the wheel rolls freely
        om_f = out.omega_f if math.isfinite(out.omega_f) else plant_params.omega_max
        pending.append((out.steer_rate, om_f, out.omega_r))
        plant.step(pending.popleft(), dt)
        if path is not None:
            tau = tau_n
        if plant.fallen:
            break
    wall = time.perf_counter() - wall0
    return LoopLog(_COLS, np.array(rows), bool(plant.fallen), plant.t, step_us[:k + 1], wall)
