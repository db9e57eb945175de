"""
Piecewise-linear tyre friction, Yi and Zhang eqs. (29)-(31) and the coupled model (62)-(63).

All functions are pure, scalar and numba-compiled (they also run as plain Python through
``.py_func``).

Conventions (SAE, forces on the bike):
- longitudinal slip ``lam_s = (v_cx - r*omega)/v_cx`` is positive when braking (eq. 23); the
  longitudinal force on the bike is ``-F(lam_s)``, i.e. backwards when braking;
- side-slip ratio ``lam_g = tan(gamma) = -v_cy/v_cx`` (eq. 23) and equivalent ratio
  ``lam_eq = lam_g + (k_phi/k_gamma)*tan(camber)`` (after eq. 31); the lateral force on the
  bike along +y is ``+F(lam_eq)``.

Errata applied (see docs/errata.md):
- eq. (29): the printed second-branch ``a_1`` reduces to ``x_m`` and breaks continuity at
  ``x_m``; the correct value is ``a_1 = x_m (x_max - alpha x_m)/(x_max - x_m)``.
- eqs. (30)-(31): ``k[a_1 + a_2 sign(x) x]`` is not odd; we use ``sign(x) k (a_1 + a_2|x|)``.
- beyond ``x_max`` the force holds at ``alpha F_m`` (the paper leaves it undefined).
"""

from .._jit import njit

__all__ = ['piecewise_force', 'piecewise_coeffs', 'coupled_longitudinal',
           'coupled_lateral']


@njit
def piecewise_coeffs(x_abs: float, x_m: float, x_max: float, alpha: float):
    """Return ``(a_1, a_2)`` of eq. (29) for ``|x|`` (corrected, continuous at ``x_m``)."""
    if x_abs <= x_m:
        return 0.0, 1.0
    if x_abs <= x_max:
        a_2 = -(1.0 - alpha) * x_m / (x_max - x_m)
        a_1 = x_m * (x_max - alpha * x_m) / (x_max - x_m)
        return a_1, a_2
    return alpha * x_m, 0.0


@njit
def piecewise_force(x: float, k: float, x_m: float, x_max: float, alpha: float) -> float:
    """
    Odd piecewise-linear force ``sign(x) k (a_1 + a_2 |x|)`` [N], eqs. (29)-(31).

    :param x: slip variable (slip ratio or tan of slip angle) [1]
    :param k: stiffness [N per unit x]
    :param x_m: slip at the peak force ``F_m = k x_m`` [1]
    :param x_max: slip where the force has fallen to ``alpha F_m`` [1]
    :param alpha: tail fraction, 0..1 [1]
    """
    x_abs = abs(x)
    a_1, a_2 = piecewise_coeffs(x_abs, x_m, x_max, alpha)
    f = k * (a_1 + a_2 * x_abs)
    return f if x >= 0.0 else -f


@njit
def coupled_longitudinal(k_0x: float, lam_sm0: float, lam_g: float, a_1: float):
    """Return ``(k_x, lam_sm)`` of eq. (62): ``k_x = k_0x (a_1 |lam_g| + 1)``, floored at 0."""
    k_x = k_0x * max(a_1 * abs(lam_g) + 1.0, 0.0)
    return k_x, lam_sm0


@njit
def coupled_lateral(k_0y: float, lam_gm0: float, lam_s: float, a_2: float, a_3: float):
    """Return ``(k_y, lam_gm)`` of eq. (63) with ``|lam_s|``; ``k_y`` floored at 0."""
    s = abs(lam_s)
    k_y = k_0y * max(a_2 * s + 1.0, 0.0) / (a_3 * s + 1.0)
    return k_y, (a_3 * s + 1.0) * lam_gm0
