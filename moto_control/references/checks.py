"""
Smoothness and feasibility check of a reference (:func:`check_reference`).

:func:`check_reference` refuses a reference that is not C^4 (its stated derivatives must
integrate to its values, which also catches jumps) or that asks for a roll, steer angle,
longitudinal acceleration or speed beyond the limits (:class:`ReferenceLimits`), with a
message naming the time, the value and the limit.
"""

from dataclasses import dataclass
import math

import numpy as np

from .base import Trajectory
from ..errors import InfeasibleReferenceError, ReferenceNotSmoothError, TrajectoryError

__all__ = ['ReferenceLimits', 'ReferenceReport', 'check_reference']


@dataclass(frozen=True)
class ReferenceLimits:
    """Limits a reference must respect (defaults: the Table 1 bike)."""

    roll_max: float = math.radians(40.0)     #: steady roll implied by a_lat [rad]
    steer_max: float = math.radians(35.0)    #: steer angle implied by curvature, eq. (3) [rad]
    a_long_max: float = 6.0                  #: longitudinal acceleration [m/s^2]
    v_min: float = 0.5                       #: minimum speed (tracking mode) [m/s]
    v_max: float = 40.0                      #: maximum speed [m/s]
    l: float = 1.37                          #: wheelbase [m]
    xi: float = math.radians(26.1)           #: caster angle [rad]
    g: float = 9.80665                       #: gravity [m/s^2]
    smooth_tol: float = 1e-3                 #: relative derivative-consistency tolerance [1]

    @classmethod
    def from_params(cls, params, **overrides) -> 'ReferenceLimits':
        """Take ``l``, ``xi``, ``g`` and ``steer_max`` from a ``LagrangianParams``."""
        kw = {'l': params.l, 'xi': params.xi, 'g': params.g, 'steer_max': params.steer_max}
        kw.update(overrides)
        return cls(**kw)


@dataclass(frozen=True)
class ReferenceReport:
    """What :func:`check_reference` measured."""

    roll_max: float          #: largest implied steady roll [rad]
    steer_max: float         #: largest implied steer angle [rad]
    a_long_max: float        #: largest |tangential acceleration| [m/s^2]
    v_min: float             #: smallest speed [m/s]
    v_max: float             #: largest speed [m/s]
    kappa_max: float         #: largest |curvature| [1/m]
    smooth_residual: float   #: largest relative derivative mismatch [1]
    tau_dot_max: float       #: largest tau-rate keeping the roll limit (path mode) [1]


def _mismatch(D, dt, scales):
    """Return the (4, n) relative trapezoid mismatch of ``D_{k+1}`` against ``D_k``."""
    out = np.empty((4, D.shape[0] - 1))
    for k in range(4):
        lhs = D[1:, k] - D[:-1, k]
        rhs = 0.5 * dt * (D[1:, k + 1] + D[:-1, k + 1])
        out[k] = np.max(np.abs(lhs - rhs), axis=1) / (dt * scales[k])   # scales > 0
    return out


def _smoothness(traj, T, samples, tol):
    """
    Return ``(worst, order, t)``: the largest mismatch that survives local refinement.

    A smooth reference's trapezoid mismatch is O(dt^2) (relative); a jump's does not shrink.
    One that is C^4 but not C^5 (its snap has a kink, e.g. where a smoothstep7 ramp of the
    curvature speed profile ends) shrinks only as O(dt): at a steep kink the coarse grid, and
    finer ones, can read it above ``tol``. Points over ``tol`` on the coarse grids are
    re-checked on 10x, 100x and (around the worst step) 1000x finer local grids: a jump's
    mismatch is the same on each, a kink's shrinks (10-fold once the grid resolves it; how
    much on one level depends on where the kink falls between the nodes). A point is a jump
    when the 100x mismatch is over ``tol``, at least half the 10x one, and the 1000x one at
    least half the 100x one.
    """
    worst = (0.0, 0, 0.0)
    jumps = []
    grids = []
    for frac in (1.0, 0.73):
        ts = np.linspace(0.0, T, int(samples * frac) + 1)
        D = traj.evaluate_many(ts)
        if not np.all(np.isfinite(D)):
            bad = int(np.argmax(~np.all(np.isfinite(D.reshape(len(ts), -1)), axis=1)))
            raise ReferenceNotSmoothError(f'{traj.name}: non-finite value at t = {ts[bad]:.3f} s')
        grids.append((ts, D))
    scales = [float(np.max(np.abs(grids[0][1][:, k + 1]))) + 1e-9 for k in range(4)]
    periodic = math.isfinite(traj.period)
    for ts, D in grids:
        dt = ts[1] - ts[0]
        err = _mismatch(D, dt, scales)
        for k in range(4):
            idx = np.flatnonzero(err[k] > tol)
            if idx.size == 0:
                continue
            for i in idx[np.argsort(err[k, idx])[::-1][:20]]:
                tl = np.linspace(ts[i] - dt, ts[i + 1] + dt, 301)
                if not periodic:    # a periodic reference is evaluated across its wrap as is
                    tl = tl[(tl >= 0.0) & (tl <= T)]
                if tl.size < 21:
                    tl = np.linspace(ts[i], ts[i + 1], 301)
                e10 = float(np.max(_mismatch(traj.evaluate_many(tl[::10]), tl[10] - tl[0],
                                             scales)[k]))
                err100 = _mismatch(traj.evaluate_many(tl), tl[1] - tl[0], scales)[k]
                e = float(np.max(err100))
                if e > tol and e > 0.5 * e10:      # did not shrink: once more, 10x finer
                    j = int(np.argmax(err100))
                    tf = np.linspace(tl[max(j - 1, 0)], tl[min(j + 2, tl.size - 1)], 31)
                    e1000 = float(np.max(_mismatch(traj.evaluate_many(tf), tf[1] - tf[0],
                                                   scales)[k]))
                    if e1000 > 0.5 * e:                 # does not shrink: a jump
                        jumps.append((k, float(ts[i]), e))
    if jumps:       # the largest; of those within 10 % of it, the earliest
        e_max = max(e for _, _, e in jumps)
        t, k, e = min((t, k, e) for k, t, e in jumps if e >= 0.9 * e_max)
        worst = (e, k, t)
    return worst


def check_reference(traj: Trajectory, limits: ReferenceLimits = ReferenceLimits(),
                    mode: str = 'tracking', samples: int = 6000) -> ReferenceReport:
    """
    Refuse a reference that is not C^4 or is infeasible; return what was measured.

    Smoothness: on two offset grids, each stated derivative ``D_k`` (k = 0..3) must
    integrate (trapezoid) to the change of ``D_{k-1}``; a jump in any of position ... snap,
    or a wrong derivative, breaks this. Feasibility, from the sampled derivatives: speed
    within ``[v_min, v_max]``, implied steady roll ``atan(a_n / g)``, implied steer angle from
    ``sigma = l kappa`` by eq. (3), and tangential acceleration. In ``mode='path'`` (a
    velocity-field reference, whose time law is tau) only the geometry is enforced (steer
    angle, smoothness); the roll limit is reported as ``tau_dot_max``.

    :param traj: the reference
    :param limits: the limits
    :param mode: ``'tracking'`` or ``'path'``
    :param samples: grid size per check
    :raises ReferenceNotSmoothError: not C^4 (names the order and the time)
    :raises InfeasibleReferenceError: a limit is exceeded (names the value, limit and time)
    """
    if mode not in ('tracking', 'path'):
        raise TrajectoryError(f"mode must be 'tracking' or 'path', got {mode!r}")
    T = traj.span
    worst = _smoothness(traj, T, samples, limits.smooth_tol)
    names = ('position', 'velocity (1st derivative)', 'acceleration (2nd derivative)',
             'jerk (3rd derivative)', 'snap (4th derivative)')
    if worst[0] > limits.smooth_tol:
        k = worst[1]
        raise ReferenceNotSmoothError(
            f'{traj.name}: not C^4: the change of the {names[k]} near t = {worst[2]:.3f} s '
            f'is not the integral of the stated {names[k + 1]} (relative mismatch '
            f'{worst[0]:.2e} > {limits.smooth_tol:.0e}, also on a 100x finer grid): one of them '
            'jumps there, or the stated derivative is wrong')
    tgrid = np.linspace(0.0, T, samples + 1)
    D = traj.evaluate_many(tgrid)
    vel, acc = D[:, 1], D[:, 2]
    speed = np.hypot(vel[:, 0], vel[:, 1])
    cross = vel[:, 0] * acc[:, 1] - vel[:, 1] * acc[:, 0]
    sp = np.maximum(speed, 1e-9)
    a_n = np.abs(cross) / sp
    a_t = (vel[:, 0] * acc[:, 0] + vel[:, 1] * acc[:, 1]) / sp
    kappa = np.abs(cross) / sp ** 3
    roll = np.arctan(a_n / limits.g)
    c_phi = np.cos(roll) if mode == 'tracking' else np.ones_like(roll)
    steer = np.arctan(limits.l * kappa * c_phi / math.cos(limits.xi))
    a_n_max = float(a_n.max())
    tau_dot = (math.sqrt(limits.g * math.tan(limits.roll_max) / a_n_max) if a_n_max > 0.0
               else math.inf)
    rep = ReferenceReport(float(roll.max()), float(steer.max()), float(np.abs(a_t).max()),
                          float(speed.min()), float(speed.max()), float(kappa.max()),
                          worst[0], tau_dot)

    def refuse(what, vals, lim, unit, conv=1.0):
        i = int(np.argmax(vals))
        raise InfeasibleReferenceError(
            f'{traj.name}: infeasible: {what} {vals[i] * conv:.2f} {unit} at t = '
            f'{tgrid[i]:.2f} s exceeds the limit {lim * conv:.2f} {unit} (speed '
            f'{speed[i]:.2f} m/s, radius {1.0 / max(kappa[i], 1e-12):.1f} m)')

    deg = 180.0 / math.pi
    if rep.steer_max > limits.steer_max:
        refuse('implied steer angle', steer, limits.steer_max, 'deg', deg)
    if mode == 'tracking':
        if rep.roll_max > limits.roll_max:
            refuse('implied steady roll', roll, limits.roll_max, 'deg', deg)
        if rep.a_long_max > limits.a_long_max:
            refuse('longitudinal acceleration', np.abs(a_t), limits.a_long_max, 'm/s^2')
        if rep.v_min < limits.v_min:
            i = int(np.argmin(speed))
            raise InfeasibleReferenceError(
                f'{traj.name}: infeasible: speed {speed[i]:.3f} m/s at t = {tgrid[i]:.2f} s '
                f'is below the minimum {limits.v_min:.2f} m/s (the EIC divides by v_rx)')
        if rep.v_max > limits.v_max:
            refuse('speed', speed, limits.v_max, 'm/s')
    return rep
