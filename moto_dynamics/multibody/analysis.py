"""
Experiments on the 11-DoF multibody plant: trim, Sec. 5.1 braking, counter-steer, Fig. 12.

Nehaoua et al. (2013), Sec. 5. ISO axes as :mod:`moto_dynamics.multibody.model`: x
forward,
y left, z up; roll ``phi`` > 0 leans right, steer ``delta`` > 0 steers left, rider torque
``tau_r`` > 0 turns the handlebar to the left (about ``k_eps``, up), yaw rate > 0 turns left.

- :func:`trim_straight`: upright straight running at speed ``v``. Solves the in-plane
  equilibrium (``z``, ``theta``, ``lam_f``, ``mu``, wheel spins, relaxed slips and the drive
  torque) for zero accelerations. The plant has no aerodynamic drag or rolling resistance
  (docs/multibody.md), so the drive torque comes out zero and the suspensions sit at their
  static sag at every speed; the trim would carry resistances if they were added.
- :func:`braking_run`: the brake scenarios of Sec. 5.1 from 20 m/s, with the quasi-steady
  decelerations and loads and the load transfer of eq. (60) (corrected, docs/errata.md).
- :func:`countersteer_run`: a steer-torque step at speed.
- :func:`lateral_problem`: straight running as a
  :class:`~moto_dynamics.stability.linear.StraightRunning` for the eigenvalue sweep of Fig. 12;
  :func:`fig12` runs it and names capsize, weave and wobble.

Reproduce every number and figure with ``.venv/bin/python tools/multibody_runs.py``.
"""

from dataclasses import dataclass
from typing import Callable, Dict, Optional, Tuple

import numpy as np
from scipy.optimize import fsolve

from . import model as mb
from .params import load_multibody_params, MFMCTyre, MultibodyParams
from ..stability import linear as ls

__all__ = ['MultibodyModel', 'trim_straight', 'centre_of_mass', 'brake_profile',
           'RollStabiliser', 'simulate', 'eq60_loads', 'braking_run', 'countersteer_run',
           'LATERAL_STATES', 'lateral_problem', 'fig12', 'BRAKE_SCENARIOS']

S = mb.S
_NO = len(mb.OUTPUT_NAMES)
#: Brake scenarios of Sec. 5.1: name -> (front, rear) peak torque [N m] (brakes, sign as
#: printed). The 70/30 split is 70 % of the front-only and 30 % of the rear-only torque.
BRAKE_SCENARIOS = {
    'rear': (0.0, -600.0),
    'front': (-280.0, 0.0),
    'split_70_30': (0.7 * -280.0, 0.3 * -600.0),
}


@dataclass(frozen=True)
class MultibodyModel:
    """A parameter set with its packed vectors."""

    params: MultibodyParams
    front: MFMCTyre
    rear: MFMCTyre
    p: np.ndarray
    cf: np.ndarray
    cr: np.ndarray

    @classmethod
    def load(cls, name: str = 'nehaoua_2013', params: Optional[MultibodyParams] = None
             ) -> 'MultibodyModel':
        """Load ``config/params/<name>.yaml``; ``params`` overrides the scalar set."""
        base, front, rear = load_multibody_params(name)
        params = base if params is None else params
        p, cf, cr = mb.pack(params, front, rear)
        return cls(params, front, rear, p, cf, cr)

    def f(self, x: np.ndarray, u: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """Return ``(dx, out)`` at state ``x`` and input ``u``."""
        dx = np.empty(mb.NX)
        out = np.empty(_NO)
        mb.evaluate(np.ascontiguousarray(x, dtype=float), np.asarray(u, dtype=float), self.p,
                    self.cf, self.cr, dx, out)
        return dx, out


# ----------------------------------------------------------------------------- trim
_TRIM_STATES = (S.z, S.theta, S.lam_f, S.mu, S.zeta_f_dot, S.zeta_r_dot, S.kappa_f, S.kappa_r)
_TRIM_EQS = (S.v_x, S.z_dot, S.theta_dot, S.lam_f_dot, S.mu_dot, S.zeta_f_dot, S.zeta_r_dot)


def trim_straight(model: MultibodyModel, v: float, tol: float = 1e-8
                  ) -> Tuple[np.ndarray, np.ndarray]:
    """
    Return ``(x_e, u_e)``: upright straight running at ``v`` [m/s] with zero accelerations.

    Unknowns: ``z``, ``theta``, ``lam_f``, ``mu``, both wheel spin rates, both relaxed
    longitudinal slips and the drive torque ``u[1]``; equations: the accelerations of ``v_x``,
    ``z``, ``theta``, ``lam_f``, ``mu``, ``zeta_f``, ``zeta_r`` and the slip rates. Lateral
    states are zero (a symmetric equilibrium). Raises ``RuntimeError`` if the residual exceeds
    ``tol`` (scaled units).
    """
    prm = model.params
    x0 = mb.initial_state(v)
    x0[S.zeta_f_dot] = v / prm.rho_f
    x0[S.zeta_r_dot] = v / prm.rho_r
    idx = list(_TRIM_STATES)
    # scales: 1 cm, 10 mrad, rad/s of the rolling speed, 1e-3 slip, 10 N m
    w = max(v, 1.0) / min(prm.rho_f, prm.rho_r)
    sc = np.array([0.01, 0.01, 0.01, 0.01, w, w, 1e-3, 1e-3, 10.0])
    weight = prm.m_Gr * prm.g

    def unpack(y):
        x = x0.copy()
        x[idx] = y[:8] * sc[:8]
        return x, np.array([0.0, y[8] * sc[8], 0.0, 0.0])

    def res(y):
        x, u = unpack(y)
        dx, _ = model.f(x, u)
        acc = dx[list(_TRIM_EQS)]
        return np.concatenate([acc, dx[[S.kappa_f, S.kappa_r]] * 1e3])

    # start from a static guess on the ground (the tyres must touch for a useful Jacobian)
    guess = np.zeros(9)
    guess[0] = -weight / (prm.k_zr + prm.k_zf) / sc[0]
    guess[4] = x0[S.zeta_f_dot] / sc[4]
    guess[5] = x0[S.zeta_r_dot] / sc[5]
    y, _, ier, msg = fsolve(res, guess, full_output=True, xtol=1e-14)
    r = np.abs(res(y)).max()
    if r > tol:
        raise RuntimeError(f'trim at v = {v} m/s failed: residual {r:.2e} ({msg})')
    return unpack(y)


def centre_of_mass(model: MultibodyModel, x: np.ndarray) -> np.ndarray:
    """Return the CoG of the six bodies in R_v (x forward from v, height above ground) [m]."""
    jv = np.zeros((6, 3, 11))
    jw = np.zeros((6, 3, 11))
    rot = np.zeros((6, 3, 3))
    pos = np.zeros((6, 3))
    ctc = np.zeros((2, 5, 3))
    sus = np.zeros(3)
    mb.kinematics(x[3], x[4], x[5], x[6], x[7], x[8], model.p, jv, jw, rot, pos, ctc, sus)
    m = mb.body_masses(model.params)
    return m @ pos / m.sum()


# ----------------------------------------------------------------------------- runs
def brake_profile(t: float, peak: float, t_on: float = 4.0, t_off: float = 7.0,
                  ramp: float = 0.2) -> float:
    """
    Return the brake torque of Fig. 8 at ``t`` [s]: a trapezoid of height ``peak`` [N m].

    The figure is lost; the text gives the peak and the 4-7 s window. The ramps (``ramp``
    seconds up from ``t_on`` and down to ``t_off``) are an assumption.
    """
    if t <= t_on or t >= t_off:
        return 0.0
    return peak * min(1.0, (t - t_on) / ramp, (t_off - t) / ramp)


@dataclass(frozen=True)
class RollStabiliser:
    """
    Rider steer torque ``tau_r = -k_p phi - k_d phi_dot`` [N m] holding the bike upright.

    A positive steer torque leans the bike right (counter-steering), so torque against the lean
    rights it. Gains in N m/rad and N m s/rad.
    """

    k_p: float = 60.0
    k_d: float = 10.0

    def __call__(self, x: np.ndarray) -> float:
        """Return the steer torque at state ``x``."""
        return -self.k_p * x[S.phi] - self.k_d * x[S.phi_dot]


def simulate(model: MultibodyModel, x0: np.ndarray,
             inputs: Callable[[float, np.ndarray], np.ndarray], t_end: float,
             record_dt: float = 0.01) -> Dict[str, np.ndarray]:
    """
    Integrate with RK4 at the model's ``dt``, the input ``inputs(t, x)`` updated every step.

    :returns: ``t`` [s], ``x`` (n, NX), ``u`` (n, 4), ``out`` (n, outputs), ``dx`` (n, NX),
        recorded every ``record_dt``; ``status`` (0 ok, 1 fallen, 2 non-finite).
    """
    dt = model.params.dt
    n = int(round(t_end / dt))
    every = max(1, int(round(record_dt / dt)))
    x = np.array(x0, dtype=float)
    rec = {k: [] for k in ('t', 'x', 'u', 'out', 'dx')}
    status = 0
    for k in range(n + 1):
        t = k * dt
        u = np.asarray(inputs(t, x), dtype=float)
        if k % every == 0:
            dx, out = model.f(x, u)
            for key, val in (('t', t), ('x', x.copy()), ('u', u), ('out', out), ('dx', dx)):
                rec[key].append(val)
        if k == n:
            break
        x, _, status = mb.rk4_integrate(x, u, model.p, model.cf, model.cr, dt, 1)
        if status:
            break
    res = {k: np.array(v) for k, v in rec.items()}
    res['status'] = status
    return res


def eq60_loads(model: MultibodyModel, x: np.ndarray, f_b: float) -> Tuple[float, float]:
    """
    Return ``(F_zf, F_zr)`` [N] of eq. (60), corrected (docs/errata.md), at configuration ``x``.

    ``F_zf = (W (x_G - x_cr) + F_B h_G) / p``, ``F_zr = W - F_zf``, with the CoG of all six
    bodies and the contact points and wheelbase ``p`` of ``x``; ``f_b`` > 0 brakes.
    """
    _, out = model.f(x, np.zeros(4))
    g = centre_of_mass(model, x)
    weight = mb.body_masses(model.params).sum() * model.params.g
    wheelbase = out[mb.OUT.x_cf] - out[mb.OUT.x_cr]
    fzf = (weight * (g[0] - out[mb.OUT.x_cr]) + f_b * g[2]) / wheelbase
    return fzf, weight - fzf


def braking_run(model: MultibodyModel, tau_f: float, tau_r: float, v0: float = 20.0,
                t_end: float = 9.0, window: Tuple[float, float] = (5.0, 6.8),
                roll0: float = 0.0, stabiliser: Optional[RollStabiliser] = None) -> dict:
    """
    Run a Sec. 5.1 brake scenario from the straight-running trim at ``v0`` [m/s].

    ``tau_f``, ``tau_r`` are the peak brake torques [N m] (as printed, negative brakes) of
    :func:`brake_profile`; the drive torque stays at its trim value. ``roll0`` [rad] starts the
    run leaning (to show the stabiliser at work); ``stabiliser`` adds its steer torque.

    :returns: the recorded run (:func:`simulate`) and, averaged over ``window`` (the quasi-steady
        part of the 4-7 s braking), ``decel_g``, loads ``Fz_f``, ``Fz_r``, braking force ``F_B``
        (``-(F_xf + F_xr)``), eq. (60) at the static geometry (``rigid``: the printed assumption,
        rigid suspensions) and at the deflected one (``deflected``), and the wheel-spin inertia
        share ``spin``; ``Fz_r_min`` over the run, speeds at 4 and 7 s.
    """
    x0, u0 = trim_straight(model, v0)
    x0 = x0.copy()
    x0[S.phi] = roll0

    def inputs(t, x):
        tau = stabiliser(x) if stabiliser is not None else 0.0
        return np.array([tau, u0[1], abs(brake_profile(t, tau_f)), abs(brake_profile(t, tau_r))])

    run = simulate(model, x0, inputs, t_end)
    t = run['t']
    sel = (t >= window[0]) & (t <= window[1])
    out = run['out']
    xs = run['x']
    mean = {n: float(out[sel, mb.OUT[n]].mean()) for n in ('Fz_f', 'Fz_r', 'Fx_f', 'Fx_r')}
    f_b = -(mean['Fx_f'] + mean['Fx_r'])
    decel = -float(run['dx'][sel, S.v_x].mean())
    rigid = eq60_loads(model, x0, f_b)
    k_mid = np.flatnonzero(sel)[len(np.flatnonzero(sel)) // 2]
    deflected = eq60_loads(model, xs[k_mid], f_b)
    # wheel angular momentum about j: d/dt (I_f w_f + I_r w_r) changes the pitch balance
    prm = model.params
    h_dot = (prm.I_Rf_yy * run['dx'][sel, S.zeta_f_dot].mean()
             + prm.I_Rr_yy * run['dx'][sel, S.zeta_r_dot].mean())
    _, out0 = model.f(xs[k_mid], np.zeros(4))
    spin = -h_dot / (out0[mb.OUT.x_cf] - out0[mb.OUT.x_cr])

    def speed_at(tq):
        return float(np.interp(tq, t, xs[:, S.v_x]))

    return {
        'run': run, 'decel': decel, 'decel_g': decel / prm.g, 'F_B': f_b,
        'Fz_f': mean['Fz_f'], 'Fz_r': mean['Fz_r'], 'Fx_f': mean['Fx_f'], 'Fx_r': mean['Fx_r'],
        'rigid': rigid, 'deflected': deflected, 'spin': float(spin),
        'static': (float(out[0, mb.OUT.Fz_f]), float(out[0, mb.OUT.Fz_r])),
        'Fz_r_min': float(out[:, mb.OUT.Fz_r].min()), 'Fz_f_min': float(out[:, mb.OUT.Fz_f].min()),
        'v_4': speed_at(4.0), 'v_7': speed_at(7.0), 'status': run['status'],
        'dz': float(xs[sel, S.z].mean() - x0[S.z]),
        'dtheta': float(xs[sel, S.theta].mean() - x0[S.theta]),
        'dmu': float(xs[sel, S.mu].mean() - x0[S.mu]),
        'dlam_f': float(xs[sel, S.lam_f].mean() - x0[S.lam_f]),
        'rear_slip': float(xs[sel, S.kappa_r].mean()),
        'front_slip': float(xs[sel, S.kappa_f].mean()),
        'phi_max': float(np.abs(xs[:, S.phi]).max()),
    }


def countersteer_run(model: MultibodyModel, v: float = 15.0, tau: float = 2.0,
                     t_step: float = 0.5, t_end: float = 6.0) -> dict:
    """
    Apply a rider steer-torque step ``tau`` [N m] at ``t_step`` [s] from straight running at ``v``.

    :returns: the run, the first steer excursion (``delta_first``, the steer angle 0.1 s after
        the step), and the final roll, steer and yaw rate (``phi_end``, ``delta_end``,
        ``psi_dot_end``), the steady-turn check ``tan_phi`` against ``v psi_dot / g``.
    """
    x0, u0 = trim_straight(model, v)

    def inputs(t, x):
        return np.array([tau if t >= t_step else 0.0, u0[1], 0.0, 0.0])

    run = simulate(model, x0, inputs, t_end)
    xs = run['x']
    t = run['t']
    k1 = int(np.argmin(np.abs(t - (t_step + 0.1))))
    xe = xs[-1]
    return {
        'run': run, 'delta_first': float(xs[k1, S.delta]), 'phi_end': float(xe[S.phi]),
        'delta_end': float(xe[S.delta]), 'psi_dot_end': float(xe[S.psi_dot]),
        'tan_phi': float(np.tan(xe[S.phi])),
        'v_psi_dot_g': float(xe[S.v_x] * xe[S.psi_dot] / model.params.g),
        'status': run['status'],
    }


# ----------------------------------------------------------------------------- Fig. 12
#: The lateral states of straight running (x, y, psi are cyclic; the in-plane states
#: decouple at the symmetric equilibrium, which :func:`linear_stability.state_matrix` checks).
LATERAL_STATES = ('v_y', 'psi_dot', 'phi', 'phi_dot', 'delta', 'delta_dot', 'tan_a_f',
                  'tan_a_r')


def lateral_problem(model: Optional[MultibodyModel] = None, name: str = ''
                    ) -> ls.StraightRunning:
    """
    Return the multibody plant about straight running (lateral states) for the sweep tool.

    The equilibrium at ``v`` is :func:`trim_straight` (cached per speed); the Jacobian is
    central differences (numba code is not complex-safe).
    """
    model = MultibodyModel.load() if model is None else model
    cache = {}

    def f(x, u, v):
        return model.f(x, u)[0]

    def equilibrium(v):
        key = float(v)
        if key not in cache:
            cache[key] = trim_straight(model, key)
        return cache[key]

    states = tuple(mb.STATE_NAMES.index(n) for n in LATERAL_STATES)
    return ls.StraightRunning(f=f, equilibrium=equilibrium, state_names=tuple(mb.STATE_NAMES),
                              states=states, method='central',
                              name=name or 'Multibody plant (Nehaoua et al. 2013), lateral')


def _label(sweep: ls.EigenSweep, k: int, grp) -> str:
    """Name a mode at speed index ``k`` from its frequency and eigenvector."""
    lam = sweep.eigenvalues[k, grp[0]]
    vec = np.abs(sweep.eigenvectors[k, :, grp[0]])
    names = sweep.state_names
    amp = {n: vec[names.index(n)] for n in names}
    # angle amplitudes: rates folded in, lateral speed as a sideslip angle
    lean = max(amp['phi'], amp['phi_dot'] / max(abs(lam), 1e-9))
    steer = max(amp['delta'], amp['delta_dot'] / max(abs(lam), 1e-9))
    if len(grp) == 2:
        hz = abs(lam.imag) / (2 * np.pi)
        if hz > 5.0 and steer > lean:
            return 'wobble'
        if lean >= 0.3 * steer and hz < 5.0:
            return 'weave'
        return 'other'
    if abs(lam.real) < 3.0 and lean > steer:
        return 'capsize'
    return 'other'


def fig12(model: Optional[MultibodyModel] = None, speeds=None, v_label: float = 20.0):
    """
    Sweep the lateral eigenvalues over ``speeds`` (0-30 m/s by 0.1 if None).

    :returns: ``(sweep, changes, labels)`` with ``labels`` ``{branch: 'capsize' | 'weave' |
        'wobble'}`` named at ``v_label`` [m/s] (:func:`_label`: wobble is the steer-dominated
        pair above 5 Hz, weave the lean-steer pair below 5 Hz, capsize the slow real lean mode).
    """
    prob = lateral_problem(model)
    speeds = np.linspace(0.0, 30.0, 301) if speeds is None else np.asarray(speeds, float)
    sweep = ls.eigen_sweep(prob, speeds)
    changes = ls.stability_changes(prob, sweep, xtol=1e-10)
    k = int(np.argmin(np.abs(speeds - v_label)))
    labels = {}
    for grp in ls.mode_groups(sweep, k):
        name = _label(sweep, k, grp)
        if name != 'other' and name not in labels.values():
            labels[grp[0]] = name
            if len(grp) == 2:
                labels[grp[1]] = name
    return sweep, changes, labels
