"""
The Nehaoua et al. (2013) virtual rider: Lyapunov speed control and backstepping roll tracking.

Its Sec. 5. Pure Python (no ROS), SI units, ISO axes of :mod:`moto_dynamics.multibody.model`:
x forward, y left, z up; roll ``phi`` > 0 leans right, steer ``delta`` > 0 steers left, rider
torque ``tau_r`` > 0 turns the handlebar left, yaw rate ``psi_dot`` > 0 and road curvature
``kappa`` > 0 turn left.

- :class:`SpeedController`: eqs. (56)-(59). The simplified longitudinal model (57) with the
  equivalent mass ``m_eq = sum m_i + i_yf / rho_f^2 + i_yr / rho_r^2`` and the control (59)
  make ``V = m_eq e^2 / 2`` decrease as ``V_dot = -k_x e^2``, so ``e_dot = -(k_x / m_eq) e``
  (not ``-k_x e`` as printed; docs/errata.md).
- :class:`LateralModel`: the linear lateral model (61), ``x_dot = A_L x + B tau_r`` with
  ``x = [v_y, psi_dot, phi_dot, delta_dot, phi, delta]``. Derived by **linearising the
  multibody plant** (central differences, :func:`moto_dynamics.stability.linear.numeric_jacobian`)
  about :func:`moto_dynamics.multibody.analysis.trim_straight` on a speed grid, with the two
  tyre relaxation states (``tan_a_f``, ``tan_a_r``) residualised (quasi-steady, which is what
  (61), having no tyre states, assumes). Between grid speeds ``A_L`` and ``B`` are interpolated
  linearly in speed.
- :class:`RollController`: the backstepping law (62)-(64),
  ``B_3 tau_r = -k_z z - A_L(3,:) x + beta_dot``, ``beta = -k_phi e + phi_ref_dot``,
  ``z = phi_dot - beta``. With ``cross_term=True`` it adds the textbook ``-e`` (Krstic et al.)
  that makes ``V = (e^2 + z^2) / 2`` strictly decrease for any positive gains; as printed
  (default) ``V_dot = -k_phi e^2 + e z - k_z z^2``, negative definite only if
  ``4 k_phi k_z > 1`` (the cascade ``e``/``z`` is exponentially stable for any positive gains).
- :func:`steady_turn_roll` and :class:`TurnReference`: the reference roll from the road
  curvature, ``phi_ref = -atan(v^2 kappa / g)`` (the steady-turn balance; minus: ISO lean right
  is positive, a left turn leans left), with its first and second time derivatives.
- :class:`SpeedProfile`, :class:`CurvatureProfile`: smooth (quintic-step, C2) references for the
  runs of Figs. 6-7 and 13-14, whose plots are lost.
- :func:`closed_loop`: both controllers on the multibody plant, sampled at every plant step.

Runs and figures: ``.venv/bin/python tools/nehaoua_runs.py --out runs/nehaoua``.
"""

from dataclasses import dataclass, field
import math
from typing import Callable, Dict, Optional, Tuple

from moto_dynamics.multibody import analysis as ma
from moto_dynamics.multibody import model as mb
from moto_dynamics.multibody.params import MultibodyParams
from moto_dynamics.stability import linear as ls
import numpy as np

__all__ = ['SpeedGains', 'SpeedModel', 'SpeedController', 'LateralModel', 'RollGains',
           'RollController', 'steady_turn_roll', 'TurnReference', 'SpeedProfile',
           'CurvatureProfile', 'LATERAL_STATES', 'lateral_state', 'closed_loop',
           'speed_profile_run', 'cornering_run']

S = mb.S
#: The state vector of eq. (61), in its printed order.
LATERAL_STATES = ('v_y', 'psi_dot', 'phi_dot', 'delta_dot', 'phi', 'delta')
_TYRE_STATES = ('tan_a_f', 'tan_a_r')


# ----------------------------------------------------------------------------- speed, (56)-(59)
@dataclass(frozen=True)
class SpeedGains:
    """Gain of the Lyapunov speed control (59): ``k_x`` > 0 [N s/m] (force per speed error)."""

    k_x: float = 400.0

    def __post_init__(self):
        """Reject a non-positive or non-finite gain."""
        if not (math.isfinite(self.k_x) and self.k_x > 0.0):
            raise ValueError(f'k_x must be positive and finite, got {self.k_x}')


@dataclass(frozen=True)
class SpeedModel:
    """
    Parameters of the simplified longitudinal model (57).

    ``sum_m`` total mass [kg] (``sum m_i``), ``i_yf``, ``i_yr`` wheel spin inertias [kg m^2],
    ``rho_f``, ``rho_r`` wheel radii [m].
    """

    sum_m: float
    i_yf: float
    i_yr: float
    rho_f: float
    rho_r: float

    @classmethod
    def from_params(cls, params: MultibodyParams) -> 'SpeedModel':
        """Take the six body masses, the wheel polar inertias and the radii of the plant."""
        return cls(float(mb.body_masses(params).sum()), params.I_Rf_yy, params.I_Rr_yy,
                   params.rho_f, params.rho_r)

    @property
    def m_eq(self) -> float:
        """Return the equivalent mass of eq. (57), ``sum m_i + i_yf/rho_f^2 + i_yr/rho_r^2``."""
        return self.sum_m + self.i_yf / self.rho_f ** 2 + self.i_yr / self.rho_r ** 2

    def v_x_dot(self, tau_D: float, tau_bf: float, tau_br: float, v_y: float,
                psi_dot: float) -> float:
        """
        Return ``v_x_dot`` of eq. (57) [m/s^2].

        ``m_eq v_x_dot = tau_bf/rho_f + (tau_D + tau_br)/rho_r + sum m_i v_y psi_dot``; brake
        torques signed as in the paper (negative brakes).
        """
        return (tau_bf / self.rho_f + (tau_D + tau_br) / self.rho_r
                + self.sum_m * v_y * psi_dot) / self.m_eq


@dataclass(frozen=True)
class SpeedController:
    """Lyapunov speed control, eq. (59): the drive torque ``tau_D`` that tracks ``v_x,ref``."""

    model: SpeedModel
    gains: SpeedGains = field(default_factory=SpeedGains)

    def __call__(self, v_x: float, v_x_ref: float, v_x_ref_dot: float, v_y: float = 0.0,
                 psi_dot: float = 0.0, tau_bf: float = 0.0, tau_br: float = 0.0) -> float:
        """
        Return ``tau_D`` [N m] of eq. (59).

        ``tau_D = rho_r (-k_x e - tau_bf/rho_f - sum m_i v_y psi_dot + m_eq v_x,ref_dot)
        - tau_br`` with ``e = v_x - v_x,ref``. Signed: negative is engine braking. ``tau_bf``,
        ``tau_br`` are the rider's brake torques (negative brakes), compensated by (59).
        """
        m = self.model
        e = v_x - v_x_ref
        return (m.rho_r * (-self.gains.k_x * e - tau_bf / m.rho_f - m.sum_m * v_y * psi_dot
                           + m.m_eq * v_x_ref_dot) - tau_br)


# ----------------------------------------------------------------------------- lateral, (61)
def _lateral_matrices(model: ma.MultibodyModel, v: float) -> Tuple[np.ndarray, np.ndarray]:
    """Return ``(A_L, B)`` of eq. (61) at ``v``: plant Jacobians, tyre lags residualised."""
    x_e, u_e = ma.trim_straight(model, v)
    keep = [S[n] for n in LATERAL_STATES]
    tyre = [S[n] for n in _TYRE_STATES]
    jx = ls.numeric_jacobian(lambda x: model.f(x, u_e)[0], x_e)
    ju = ls.numeric_jacobian(lambda u: model.f(x_e, u)[0], u_e)[:, 0]
    a_kk = jx[np.ix_(keep, keep)]
    a_kt = jx[np.ix_(keep, tyre)]
    a_tk = jx[np.ix_(tyre, keep)]
    a_tt = jx[np.ix_(tyre, tyre)]
    # quasi-steady tyres: 0 = A_tk x + A_tt t + B_t tau
    a_l = a_kk - a_kt @ np.linalg.solve(a_tt, a_tk)
    b = ju[keep] - a_kt @ np.linalg.solve(a_tt, ju[tyre])
    return a_l, b


@dataclass(frozen=True)
class LateralModel:
    """
    The linear lateral model (61) on a speed grid: ``x_dot = A_L(v) x + B(v) tau_r``.

    ``speeds`` [m/s] (increasing), ``A_L`` (n, 6, 6), ``B`` (n, 6), states
    :data:`LATERAL_STATES`. :meth:`from_plant` linearises the multibody plant.
    """

    speeds: np.ndarray
    A_L: np.ndarray
    B: np.ndarray

    @classmethod
    def from_plant(cls, model: Optional[ma.MultibodyModel] = None,
                   speeds=None) -> 'LateralModel':
        """Linearise the plant about straight running at ``speeds`` (2-32 m/s by 1 if None)."""
        model = ma.MultibodyModel.load() if model is None else model
        speeds = np.arange(2.0, 32.5, 1.0) if speeds is None else np.asarray(speeds, float)
        mats = [_lateral_matrices(model, float(v)) for v in speeds]
        return cls(speeds, np.array([m[0] for m in mats]), np.array([m[1] for m in mats]))

    def at(self, v: float) -> Tuple[np.ndarray, np.ndarray]:
        """Return ``(A_L, B)`` at ``v``, interpolated linearly (clamped to the grid)."""
        sp = self.speeds
        v = min(max(v, sp[0]), sp[-1])
        k = int(np.clip(np.searchsorted(sp, v) - 1, 0, len(sp) - 2))
        w = (v - sp[k]) / (sp[k + 1] - sp[k])
        return ((1.0 - w) * self.A_L[k] + w * self.A_L[k + 1],
                (1.0 - w) * self.B[k] + w * self.B[k + 1])


def lateral_state(x: np.ndarray) -> np.ndarray:
    """Return the state of eq. (61) from a plant state (trim lateral states are zero)."""
    return np.array([x[S[n]] for n in LATERAL_STATES])


# ----------------------------------------------------------------------------- roll, (62)-(64)
@dataclass(frozen=True)
class RollGains:
    """
    Gains of the backstepping roll tracking (63)-(64), both [1/s] and positive.

    ``cross_term`` adds ``-e`` to (63) (the standard backstepping step; not in the paper).
    """

    k_phi: float = 5.0
    k_z: float = 20.0
    cross_term: bool = False

    def __post_init__(self):
        """Reject non-positive gains."""
        for n in ('k_phi', 'k_z'):
            val = getattr(self, n)
            if not (math.isfinite(val) and val > 0.0):
                raise ValueError(f'{n} must be positive and finite, got {val}')


@dataclass(frozen=True)
class RollController:
    """Backstepping roll tracking, eqs. (62)-(64), on the model (61)."""

    model: LateralModel
    gains: RollGains = field(default_factory=RollGains)

    def __call__(self, x_l: np.ndarray, v: float, phi_ref: float, phi_ref_dot: float,
                 phi_ref_ddot: float) -> float:
        """
        Return the rider steer torque ``tau_r`` [N m] at lateral state ``x_l`` and speed ``v``.

        (62): ``e = phi - phi_ref``, ``phi_ddot = A_L(3,:) x + B_3 tau_r``. (64):
        ``beta = -k_phi e + phi_ref_dot``, so ``beta_dot = -k_phi (phi_dot - phi_ref_dot) +
        phi_ref_ddot``. (63): ``B_3 tau_r = -k_z z - A_L(3,:) x + beta_dot`` with
        ``z = phi_dot - beta`` (row 3 is ``phi_ddot``, index 2 here).
        """
        g = self.gains
        a_l, b = self.model.at(v)
        phi, phi_dot = x_l[4], x_l[2]
        e = phi - phi_ref
        beta = -g.k_phi * e + phi_ref_dot
        beta_dot = -g.k_phi * (phi_dot - phi_ref_dot) + phi_ref_ddot
        z = phi_dot - beta
        rhs = -g.k_z * z - a_l[2] @ x_l + beta_dot
        if g.cross_term:
            rhs -= e
        return float(rhs / b[2])


# ----------------------------------------------------------------------------- references
def steady_turn_roll(v: float, kappa: float, g: float = 9.81) -> float:
    """Return the steady-turn roll ``-atan(v^2 kappa / g)`` [rad] (ISO: a left turn leans left)."""
    return -math.atan(v * v * kappa / g)


def _smooth_step(t: float, t0: float, t1: float) -> Tuple[float, float, float]:
    """
    Return the quintic step 0 -> 1 over ``[t0, t1]`` and its two time derivatives.

    ``s = 10 u^3 - 15 u^4 + 6 u^5``, ``u = (t - t0)/(t1 - t0)``: first and second derivatives
    vanish at both ends, so a roll reference built on it has a continuous ``phi_ref_ddot``
    and the torque of (63), which contains it through ``beta_dot``, does not jump.
    """
    if t <= t0:
        return 0.0, 0.0, 0.0
    if t >= t1:
        return 1.0, 0.0, 0.0
    h = t1 - t0
    u = (t - t0) / h
    return (u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u),
            30.0 * u * u * (1.0 - u) ** 2 / h,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (h * h))


@dataclass(frozen=True)
class SpeedProfile:
    """
    Speed reference of Fig. 6-a: ``v0`` until ``t0``, a quintic step to ``v1`` at ``t1`` [s].

    The acceleration rises and then falls back to zero (the printed "acceleration phase to
    reach 23 m/s followed by a deceleration phase to keep a constant speed"); Fig. 6 is lost,
    the timing is an assumption.
    """

    v0: float = 5.0
    v1: float = 23.0
    t0: float = 2.0
    t1: float = 14.0

    def __call__(self, t: float) -> Tuple[float, float, float]:
        """Return ``(v_ref, v_ref_dot, v_ref_ddot)`` at ``t``."""
        s, sd, sdd = _smooth_step(t, self.t0, self.t1)
        dv = self.v1 - self.v0
        return self.v0 + dv * s, dv * sd, dv * sdd


@dataclass(frozen=True)
class CurvatureProfile:
    """
    Road curvature of Fig. 13 (lost): 0, a quintic step to ``kappa0`` [1/m], hold, back to 0.

    Ramps over ``[t0, t1]`` and ``[t2, t3]`` [s]; ``kappa0`` > 0 is a left turn.
    """

    kappa0: float = 0.01
    t0: float = 1.0
    t1: float = 3.0
    t2: float = 7.0
    t3: float = 9.0

    def __call__(self, t: float) -> Tuple[float, float, float]:
        """Return ``(kappa, kappa_dot, kappa_ddot)`` at ``t``."""
        a = _smooth_step(t, self.t0, self.t1)
        b = _smooth_step(t, self.t2, self.t3)
        return tuple(self.kappa0 * (p - q) for p, q in zip(a, b))


@dataclass(frozen=True)
class TurnReference:
    """
    Reference roll from the road curvature and the reference speed (steady-turn balance).

    ``phi_ref = -atan(a)``, ``a = v^2 kappa / g``, differentiated twice in time:
    ``phi_ref_dot = -a_dot / (1 + a^2)``,
    ``phi_ref_ddot = -(a_ddot (1 + a^2) - 2 a a_dot^2) / (1 + a^2)^2``.
    """

    curvature: Callable[[float], Tuple[float, float, float]]
    speed: Callable[[float], Tuple[float, float, float]]
    g: float = 9.81

    def __call__(self, t: float) -> Tuple[float, float, float]:
        """Return ``(phi_ref, phi_ref_dot, phi_ref_ddot)`` [rad, rad/s, rad/s^2] at ``t``."""
        k, kd, kdd = self.curvature(t)
        v, vd, vdd = self.speed(t)
        a = v * v * k / self.g
        ad = (2.0 * v * vd * k + v * v * kd) / self.g
        add = (2.0 * (vd * vd + v * vdd) * k + 4.0 * v * vd * kd + v * v * kdd) / self.g
        q = 1.0 + a * a
        return -math.atan(a), -ad / q, -(add * q - 2.0 * a * ad * ad) / (q * q)


# ----------------------------------------------------------------------------- closed loop
def closed_loop(model: ma.MultibodyModel, x0: np.ndarray, speed_ref, roll_ref,
                speed: SpeedController, roll: RollController, t_end: float,
                record_dt: float = 0.01) -> Dict[str, np.ndarray]:
    """
    Run both controllers on the multibody plant (RK4 at the plant's ``dt``, control every step).

    ``speed_ref(t)`` and ``roll_ref(t)`` return a value and two derivatives. The drive torque
    (59) goes to ``u[1]`` signed (no brakes are used); the steer torque (63) to ``u[0]``.

    :returns: ``t``, ``x``, ``u``, ``out``, ``dx`` recorded every ``record_dt`` as
        :func:`moto_dynamics.multibody.analysis.simulate`, plus ``v_ref``, ``phi_ref``,
        ``status``.
    """
    dt = model.params.dt
    n = int(round(t_end / dt))
    every = max(1, int(round(record_dt / dt)))
    x = np.array(x0, dtype=float)
    rec = {k: [] for k in ('t', 'x', 'u', 'out', 'dx', 'v_ref', 'phi_ref')}
    status = 0
    u = np.zeros(4)
    for k in range(n + 1):
        t = k * dt
        v_ref, v_ref_dot, _ = speed_ref(t)
        phi_ref, phi_ref_dot, phi_ref_ddot = roll_ref(t)
        u[1] = speed(x[S.v_x], v_ref, v_ref_dot, x[S.v_y], x[S.psi_dot])
        u[0] = roll(lateral_state(x), x[S.v_x], phi_ref, phi_ref_dot, phi_ref_ddot)
        if k % every == 0:
            dx, out = model.f(x, u)
            for key, val in (('t', t), ('x', x.copy()), ('u', u.copy()), ('out', out),
                             ('dx', dx), ('v_ref', v_ref), ('phi_ref', phi_ref)):
                rec[key].append(val)
        if k == n:
            break
        x, _, status = mb.rk4_integrate(x, u, model.p, model.cf, model.cr, dt, 1)
        if status:
            break
    res = {k: np.array(v) for k, v in rec.items()}
    res['status'] = status
    return res


def _controllers(model: ma.MultibodyModel, lateral: Optional[LateralModel],
                 speed_gains: SpeedGains, roll_gains: RollGains):
    lateral = LateralModel.from_plant(model) if lateral is None else lateral
    return (SpeedController(SpeedModel.from_params(model.params), speed_gains),
            RollController(lateral, roll_gains))


def speed_profile_run(model: Optional[ma.MultibodyModel] = None,
                      profile: SpeedProfile = SpeedProfile(), t_end: float = 20.0,
                      phi0: float = 0.01, lateral: Optional[LateralModel] = None,
                      speed_gains: SpeedGains = SpeedGains(),
                      roll_gains: RollGains = RollGains()) -> Dict[str, np.ndarray]:
    """
    Run Figs. 6-7: track ``profile`` (5 -> 23 m/s) from the trim at ``profile.v0``.

    The roll controller holds ``phi_ref = 0`` from a start lean ``phi0`` [rad] (weave is
    unstable below 8.08 m/s, docs/stability.md). Returns :func:`closed_loop`'s record.
    """
    model = ma.MultibodyModel.load() if model is None else model
    speed, roll = _controllers(model, lateral, speed_gains, roll_gains)
    x0, _ = ma.trim_straight(model, profile.v0)
    x0 = x0.copy()
    x0[S.phi] = phi0
    return closed_loop(model, x0, profile, lambda t: (0.0, 0.0, 0.0), speed, roll, t_end)


def cornering_run(model: Optional[ma.MultibodyModel] = None, v: float = 15.0,
                  curvature: CurvatureProfile = CurvatureProfile(), t_end: float = 11.0,
                  lateral: Optional[LateralModel] = None,
                  speed_gains: SpeedGains = SpeedGains(),
                  roll_gains: RollGains = RollGains()) -> Dict[str, np.ndarray]:
    """
    Run Figs. 13-14: hold ``v`` [m/s] and track the roll of the road ``curvature``.

    Returns :func:`closed_loop`'s record plus ``kappa`` (the road curvature at each record).
    """
    model = ma.MultibodyModel.load() if model is None else model
    speed, roll = _controllers(model, lateral, speed_gains, roll_gains)
    x0, _ = ma.trim_straight(model, v)

    def v_ref(t):
        return v, 0.0, 0.0

    ref = TurnReference(curvature, v_ref, model.params.g)
    run = closed_loop(model, x0, v_ref, ref, speed, roll, t_end)
    run['kappa'] = np.array([curvature(t)[0] for t in run['t']])
    return run
