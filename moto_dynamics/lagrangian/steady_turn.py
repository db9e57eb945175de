"""
Steady turns of the Lagrangian plant, and consistent start states (no ROS; Yi and Zhang).

Frame and signs: SAE, as :mod:`moto_dynamics.lagrangian.model` (x forward, y right, z down). The
path curvature ``kappa`` [1/m] of the rear contact C2 is positive for a right turn
(``psi`` increasing: ``psi_dot = v kappa > 0``); such a turn has roll ``phi > 0`` (right side
down), steer > 0 and ``sigma > 0``, and C2 slides outwards (``v_ry < 0``). A left turn is the
mirror image (``kappa < 0``). ROS (``odom``, ENU) numbers convert in
:mod:`moto_dynamics.frames` only (:func:`~moto_dynamics.frames.curvature_from_ros`).

:func:`steady_state` returns the full plant state (:data:`moto_dynamics.lagrangian.model.S` order)
of the turn at speed ``v`` (of C2, ``hypot(v_rx, v_ry)``) and curvature ``kappa`` that the plant
itself holds with constant commands (:func:`steady_command`): it solves the plant's own
equations (:func:`moto_dynamics.lagrangian.model.evaluate`) for

- unknowns: roll ``phi``, steer, ``v_rx``, ``v_ry``, both wheel spins, the two relaxed
  side-slip ratios, the lagged ``a_Gx`` (and, with ``steer_dynamic``, the servo's angle
  reference ``steer_ref``: its torque then balances the trail moment and the gravity torque);
- equations: ``phi_ddot = v_rx' = v_ry' = 0`` (roll rate and steer rate zero), the front
  wheel released and settled (``omega_f' = 0``: free rolling; a passive front the same), the
  side-slip relaxations and the load-transfer lag settled, ``psi_dot = v kappa`` and
  ``hypot(v_rx, v_ry) = v``. The rear wheel-speed loop is commanded its own spin, so it holds
  the drive slip that balances drag.

This is the turn of test/test_plant_physics.py (there at a given ``sigma``); its roll is the
root of (55) at the turn's ``sigma`` and yaw rate. The turn is unstable in roll (capsize), so
a run from it stays near it only for a fraction of a second without a controller.

:func:`start_state` turns a reference's derivatives at t = 0 into the start state: on the
path, with C2's velocity along the path tangent (``psi`` = course minus the side-slip angle
``atan2(v_ry, v_rx)``) and, where the path curves (``|kappa| > KAPPA_MIN``), in its steady
turn; elsewhere rolling freely upright (:func:`moto_dynamics.lagrangian.model.initial_state`).
"""

import math

import numpy as np

from .model import evaluate, initial_state, OUTPUT_NAMES, S, STATE_NAMES
from ..errors import SteadyTurnError
from ..params import LagrangianParams

__all__ = ['KAPPA_MIN', 'steady_state', 'steady_command', 'path_curvature', 'start_state']

#: Below this |path curvature| [1/m] a start is straight (upright).
KAPPA_MIN = 1e-6

_NX = len(STATE_NAMES)
_NO = len(OUTPUT_NAMES)


def steady_command(params: LagrangianParams, x: np.ndarray) -> np.ndarray:
    """
    Return the plant input (SAE) that holds a steady state ``x``: no steering, front released.

    :param params: plant parameters
    :param x: plant state (:data:`~moto_dynamics.lagrangian.model.S` order)
    :return: ``[steer_rate_cmd, omega_f_cmd, omega_r_cmd]`` [rad/s]: zero, ``omega_max`` (the
        front brake released; ignored by a passive front), the rear wheel's own spin
    """
    return np.array([0.0, params.omega_max, float(x[S.omega_r])])


def _state(z, params: LagrangianParams, X: float, Y: float, psi: float) -> np.ndarray:
    """Return the plant state of the unknowns ``z`` (zero roll and steer rates)."""
    x = np.zeros(_NX)
    x[S.X], x[S.Y], x[S.psi] = X, Y, psi
    (x[S.phi], x[S.steer], x[S.v_rx], x[S.v_ry], x[S.omega_f], x[S.omega_r], x[S.lam_g_f],
     x[S.lam_g_r], x[S.a_Gx]) = z[:9]
    x[S.steer_ref] = z[9] if len(z) > 9 else x[S.steer]
    return x


#: Newton's acceptance: the largest scaled residual [1]
NEWTON_TOL = 1e-12


def _newton(residual, z0, max_iter: int = 30):
    """
    Return the root of ``residual`` near ``z0`` by damped Newton steps, or None.

    The Jacobian is central differences (steps ``1e-6 max(1, |z_j|)``); a step is halved
    until the largest residual shrinks. None when it does not reach :data:`NEWTON_TOL`
    within ``max_iter`` steps (the caller then falls back to MINPACK's hybrid method).
    """
    z = np.array(z0, dtype=float)
    r = np.asarray(residual(z), dtype=float)
    err = np.max(np.abs(r))
    n = len(z)
    J = np.empty((n, n))
    for _ in range(max_iter):
        if err <= NEWTON_TOL:
            return z
        for j in range(n):
            h = 1e-6 * max(1.0, abs(z[j]))
            zp, zm = z.copy(), z.copy()
            zp[j] += h
            zm[j] -= h
            J[:, j] = (np.asarray(residual(zp)) - np.asarray(residual(zm))) / (2.0 * h)
        try:
            dz = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(dz)):
            return None
        step = 1.0
        for _ in range(20):
            z_new = z + step * dz
            r_new = np.asarray(residual(z_new), dtype=float)
            err_new = np.max(np.abs(r_new))
            if np.isfinite(err_new) and err_new < err:
                break
            step *= 0.5
        else:
            return None
        z, r, err = z_new, r_new, err_new
    return z if err <= NEWTON_TOL else None


def steady_state(params: LagrangianParams, v: float, kappa: float, X: float = 0.0,
                 Y: float = 0.0, psi: float = 0.0, tol: float = 1e-12) -> np.ndarray:
    """
    Return the plant state (SAE) of the steady turn the plant holds at ``v`` and ``kappa``.

    :param params: plant parameters
    :param v: speed of C2, ``hypot(v_rx, v_ry)`` [m/s], > 0
    :param kappa: path curvature of C2 [1/m], SAE: > 0 turns right (0: straight, trimmed)
    :param X: C2 position [m]
    :param Y: C2 position [m]
    :param psi: yaw [rad] (C2's course is ``psi + atan2(v_ry, v_rx)``)
    :param tol: MINPACK's tolerance, where it is the fallback (Newton stops at
        :data:`NEWTON_TOL` on the largest scaled residual) [1]
    :raises SteadyTurnError: no such turn (too tight for the steering lock, beyond the roll
        limit or the tyres' grip, or the solver did not converge)
    """
    v, kappa = float(v), float(kappa)
    if not (math.isfinite(v) and v > 0.0 and math.isfinite(kappa)):
        raise SteadyTurnError(f'need a finite speed v > 0 and curvature, got v = {v} m/s, '
                              f'kappa = {kappa} 1/m')
    p = params.to_array()
    dx = np.empty(_NX)
    out = np.empty(_NO)
    cxi = math.cos(params.xi)
    dynamic = params.steer_dynamic > 0.5
    psi_dot = v * kappa
    # residual scales: accelerations against g, rates against the turn's, slips against 1
    acc = params.g
    om = max(v, params.v_reg) / params.r

    def residual(z):
        x = _state(z, params, X, Y, psi)
        evaluate(x, steady_command(params, x), p, dx, out)
        res = [dx[S.phi_dot] / acc, dx[S.v_rx] / acc, dx[S.v_ry] / acc, dx[S.omega_f] / om,
               dx[S.lam_g_f], dx[S.lam_g_r], dx[S.a_Gx] / acc,
               (out[3] - psi_dot) * v / acc,                       # OUT.psi_dot
               (math.hypot(x[S.v_rx], x[S.v_ry]) - v) / max(v, params.v_reg)]
        if dynamic:
            res.append(dx[S.steer_rate] * params.tau_steer / max(abs(kappa), 1e-3))
        return res

    sigma0 = params.l * kappa
    phi0 = math.atan(v * v * kappa / params.g)
    z0 = [phi0, math.atan(sigma0 * math.cos(phi0) / cxi), v, 0.0, v / params.r, v / params.r,
          0.0, 0.0, 0.0]
    if abs(z0[1]) >= params.steer_max:
        raise SteadyTurnError(f'the turn of radius {1.0 / abs(kappa):.4g} m needs steer about '
                              f'{abs(z0[1]):.4g} rad, beyond the lock {params.steer_max:.4g} rad')
    if dynamic:
        z0.append(z0[1])
    z = _newton(residual, z0)
    if z is None:
        # Newton's steps did not settle from the guess: MINPACK's hybrid method (its import
        # costs ~0.7 s, which a node's start-up does not pay when Newton converges)
        from scipy.optimize import root
        sol = root(residual, z0, method='hybr', tol=tol)
        z = sol.x
        err = float(np.max(np.abs(residual(z))))
        if not sol.success and err > 1e-9:
            raise SteadyTurnError(f'no steady turn at v = {v} m/s, kappa = {kappa} 1/m: '
                                  f'{sol.message} (residual {err:.3g})')
    x = _state(z, params, X, Y, psi)
    evaluate(x, steady_command(params, x), p, dx, out)
    if abs(x[S.steer]) >= params.steer_max:
        raise SteadyTurnError(f'the turn of radius {1.0 / abs(kappa):.4g} m at {v} m/s needs '
                              f'steer {x[S.steer]:.4g} rad, beyond the lock {params.steer_max}')
    if abs(x[S.phi]) >= params.roll_limit:
        raise SteadyTurnError(f'the turn at {v} m/s, kappa = {kappa} 1/m needs roll '
                              f'{x[S.phi]:.4g} rad, beyond the roll limit {params.roll_limit}')
    if out[21] > 0.5 or out[22] > 0.5:                    # OUT.sat_f, OUT.sat_r
        raise SteadyTurnError(f'the turn at {v} m/s, kappa = {kappa} 1/m saturates a tyre')
    if x[S.v_rx] <= 0.0:
        raise SteadyTurnError(f'no forward steady turn at v = {v} m/s, kappa = {kappa} 1/m')
    return x


def path_curvature(d) -> tuple:
    """
    Return ``(v, course, kappa)`` of the planar derivatives ``d`` of a path point.

    :param d: (k >= 3, 2) ``[[X, Y], [X', Y'], [X'', Y''], ...]``: position and time
        derivatives, any right-handed planar axes
    :return: speed ``|X'|`` [m/s], course ``atan2(Y', X')`` [rad] and curvature
        ``(X' Y'' - Y' X'') / v^3`` [1/m] (positive turning from +X towards +Y; all 0 when
        v = 0)
    """
    d = np.asarray(d, dtype=float)
    vx, vy = d[1]
    ax, ay = d[2]
    v = math.hypot(vx, vy)
    if v <= 0.0:
        return 0.0, 0.0, 0.0
    return v, math.atan2(vy, vx), (vx * ay - vy * ax) / v ** 3


def start_state(params: LagrangianParams, d, steady: bool = True) -> np.ndarray:
    """
    Return the plant start state (SAE) on a reference with derivatives ``d`` at t = 0.

    :param params: plant parameters
    :param d: (k >= 3, 2) reference ``[pos, vel, acc, ...]`` at t = 0 in SAE axes (ENU
        numbers convert with :func:`moto_dynamics.frames.planar_derivatives_from_ros`)
    :param steady: start in the steady turn where ``|kappa| > KAPPA_MIN`` (False: upright)
    :return: C2 at the reference point, its velocity along the tangent at the reference
        speed; upright and rolling freely when straight (or ``steady`` is False or the speed
        is 0), else the plant's steady turn (:func:`steady_state`)
    :raises SteadyTurnError: the reference's turn at t = 0 is not one the plant can hold
    """
    d = np.asarray(d, dtype=float)
    X, Y = float(d[0, 0]), float(d[0, 1])
    v, course, kappa = path_curvature(d)
    if not steady or v <= 0.0 or abs(kappa) <= KAPPA_MIN:
        return initial_state(params, v0=v, X=X, Y=Y, psi=course)
    x = steady_state(params, v, kappa, X, Y)
    x[S.psi] = course - math.atan2(x[S.v_ry], x[S.v_rx])
    return x
