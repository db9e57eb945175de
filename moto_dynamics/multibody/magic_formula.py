"""
Motorcycle Magic Formula (MF-MC) tyres with relaxation (Nehaoua et al. 2013, Sec. 4.2, eqs. 49-55).

The form is the motorcycle Magic Formula of Sharp, Evangelou and Limebeer (2004), ref. [20] of
Nehaoua et al. (2013), as implemented in MBSim's ``MagicFormulaSharp`` (mbsim-env, LGPL) and
parameterised for the 120/70 ZR17 front and 180/55 ZR17 rear tyres in TUMFTM/motorcycle_model
(``Data/Group_Front_wheel.xml``, ``Group_Rear_wheel.xml``). Coefficient names follow Pacejka;
``C_ga``/``E_ga`` are the camber shape and curvature factors of the separate camber term.

Sign conventions (ISO, as the paper; z up, y left):

- ``kappa`` > 0 drives (eq. 53: ``kappa = -(V_c - r zeta_dot) / max(V_c, r zeta_dot)``);
- ``alpha`` > 0 when the contact point moves to the right of the wheel heading (eq. 53:
  ``alpha = -atan(j . v_c / i . v_c)``); the lateral force is then positive (to the left);
- ``gamma`` from eq. (49), ``sin(gamma) = j_zeta . k_T``: positive for a lean to the right;
  the camber force then points right (negative ``F_y``);
- ``M_z`` about ``k_T`` (up).

The published coefficients are positive ``pKy1`` and ``pKy6`` (a fit convention in which both
the cornering and the camber force carry the sign of their slip). :func:`mf_forces` maps the ISO
quantities onto that native form in one place: ``F_y = F_native(alpha, -gamma)`` and
``M_z = -M_native(alpha, -gamma)``. Flipping gamma is what the paper's appendix 8 does by
inverting the camber-odd coefficients; its inversion of ``pKy1`` as well would, with eq. (53)'s
alpha, make the cornering force push the tyre along its slip (docs/errata.md).

Relaxation (first-order lags, Pacejka's transient slip) replaces the algebraic slips of eq. (53),
which are singular at standstill::

    sigma_x dkappa/dt   = -V_sx - max(|V_cx|, rho |Omega|, v_low) kappa
    sigma_y dtan_a/dt   = -V_cy - max(|V_cx|, v_low) tan_a,     alpha = atan(tan_a)

Their steady states are eq. (53) above ``v_low``; at standstill they are carcass springs.
"""

import enum
import math

import numpy as np

from .._jit import njit

__all__ = ['MF_NAMES', 'MF_DOC', 'MF', 'mf_forces', 'mf_native', 'slip_rates',
           'cornering_stiffness', 'camber_stiffness']

#: Coefficient order of the packed tyre vector (see :class:`moto_dynamics.multibody.params`).
MF_NAMES = (
    'Fz0', 'R0',
    'pDx1', 'pDx2', 'pEx1', 'pEx2', 'pEx3', 'pEx4', 'pKx1', 'pKx2', 'pKx3', 'Cx',
    'rBx1', 'rBx2', 'Cxal',
    'pKy1', 'pKy2', 'pKy3', 'pKy4', 'pKy5', 'pKy6', 'pKy7',
    'pDy1', 'pDy2', 'pDy3', 'pEy1', 'pEy2', 'pEy4', 'Cy', 'Cga', 'Ega',
    'rBy1', 'rBy2', 'rBy3', 'Cyka',
    'qBz1', 'qBz2', 'qBz5', 'qBz6', 'qBz9', 'qBz10',
    'qDz1', 'qDz2', 'qDz3', 'qDz4', 'qDz8', 'qDz9', 'qDz10', 'qDz11',
    'qEz1', 'qEz2', 'qEz5', 'qHz3', 'qHz4', 'Ct',
)

#: ``{name: (unit, meaning)}`` of every coefficient, as :func:`mf_native` uses it (Pacejka's
#: names; ``dfz = (F_z - Fz0) / Fz0``, ``gamma`` the camber, ``alpha`` the slip angle,
#: ``kappa`` the longitudinal slip).
MF_DOC = {
    'Fz0': ('N', 'nominal load of the coefficients'),
    'R0': ('m', 'crown radius of the tyre section (lever of the aligning moment)'),
    'pDx1': ('1', 'longitudinal friction coefficient at Fz0'),
    'pDx2': ('1', 'variation of the longitudinal friction with load (per dfz)'),
    'pEx1': ('1', 'longitudinal curvature factor at Fz0'),
    'pEx2': ('1', 'variation of the longitudinal curvature with load'),
    'pEx3': ('1', 'variation of the longitudinal curvature with load squared'),
    'pEx4': ('1', 'longitudinal curvature asymmetry, driving against braking'),
    'pKx1': ('1', 'longitudinal slip stiffness per unit load at Fz0'),
    'pKx2': ('1', 'variation of the longitudinal slip stiffness per unit load with load'),
    'pKx3': ('1', 'exponential variation of the longitudinal slip stiffness with load'),
    'Cx': ('1', 'longitudinal shape factor'),
    'rBx1': ('1/rad', 'stiffness factor of the weighting of F_x by the slip angle'),
    'rBx2': ('1', 'variation of that stiffness factor with the longitudinal slip'),
    'Cxal': ('1', 'shape factor of the weighting of F_x by the slip angle'),
    'pKy1': ('1/rad', 'maximum cornering stiffness per unit nominal load'),
    'pKy2': ('1', 'shape of the cornering stiffness over the load'),
    'pKy3': ('1', 'load of the cornering stiffness knee, per Fz0'),
    'pKy4': ('1/rad^2', 'variation of the knee load with camber squared'),
    'pKy5': ('1/rad^2', 'reduction of the cornering stiffness with camber squared'),
    'pKy6': ('1/rad', 'camber stiffness per unit load at Fz0'),
    'pKy7': ('1/rad', 'variation of the camber stiffness per unit load with load'),
    'pDy1': ('1', 'lateral friction coefficient at Fz0'),
    'pDy2': ('1', 'exponential variation of the lateral friction with load'),
    'pDy3': ('1/rad^2', 'reduction of the lateral friction with camber squared'),
    'pEy1': ('1', 'lateral curvature factor'),
    'pEy2': ('1/rad^2', 'variation of the lateral curvature with camber squared'),
    'pEy4': ('1/rad', 'variation of the lateral curvature with camber (sign of the slip '
                      'angle)'),
    'Cy': ('1', 'lateral shape factor'),
    'Cga': ('1', 'shape factor of the camber force'),
    'Ega': ('1', 'curvature factor of the camber force'),
    'rBy1': ('1', 'stiffness factor of the weighting of F_y by the longitudinal slip'),
    'rBy2': ('1/rad', 'variation of that stiffness factor with the slip angle'),
    'rBy3': ('rad', 'slip-angle shift of that stiffness factor'),
    'Cyka': ('1', 'shape factor of the weighting of F_y by the longitudinal slip'),
    'qBz1': ('1/rad', 'stiffness factor of the pneumatic trail at Fz0'),
    'qBz2': ('1/rad', 'variation of the trail stiffness factor with load'),
    'qBz5': ('1/rad', 'variation of the trail stiffness factor with |camber|'),
    'qBz6': ('1/rad^2', 'variation of the trail stiffness factor with camber squared'),
    'qBz9': ('1/rad', 'stiffness factor of the residual aligning torque'),
    'qBz10': ('1', 'share of the lateral stiffness factor B_y C_y in the residual torque'),
    'qDz1': ('1', 'peak pneumatic trail per crown radius at Fz0'),
    'qDz2': ('1', 'variation of the peak trail with load'),
    'qDz3': ('1/rad', 'variation of the peak trail with |camber|'),
    'qDz4': ('1/rad^2', 'variation of the peak trail with camber squared'),
    'qDz8': ('1/rad', 'residual aligning torque per camber, per load and crown radius'),
    'qDz9': ('1/rad', 'variation of the residual torque per camber with load'),
    'qDz10': ('1/rad^2', 'residual aligning torque per camber times |camber|'),
    'qDz11': ('1/rad^2', 'variation of that residual torque with load'),
    'qEz1': ('1', 'curvature factor of the pneumatic trail'),
    'qEz2': ('1', 'variation of the trail curvature with load'),
    'qEz5': ('1/rad', 'variation of the trail curvature with camber'),
    'qHz3': ('1', 'slip-angle shift of the residual torque per camber'),
    'qHz4': ('1', 'variation of that shift with load'),
    'Ct': ('1', 'shape factor of the pneumatic trail'),
}

#: Indices into the packed coefficient vector, e.g. ``c[MF.pKy1]``.
MF = enum.IntEnum('MF', [(n, i) for i, n in enumerate(MF_NAMES)])

#: Loads below this [N] produce no force (wheel lift): the formulas are 0/0 at Fz = 0.
FZ_MIN = 1e-3


@njit
def _sgn(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@njit
def mf_native(kappa, alpha, gamma, fz, c):
    """
    Evaluate MF-MC in the native convention of the published fit.

    :param kappa: longitudinal slip [1]
    :param alpha: slip angle [rad]
    :param gamma: camber angle, native sign (force toward +y for gamma > 0) [rad]
    :param fz: normal load [N]
    :param c: packed coefficients (order :data:`MF_NAMES`)
    :returns: ``(F_x, F_y, M_z)`` [N, N, N m]; all zero for ``fz`` below ``FZ_MIN``
    """
    if fz < FZ_MIN:
        return 0.0, 0.0, 0.0
    fz0 = c[MF.Fz0]
    dfz = (fz - fz0) / fz0
    # --- longitudinal, pure slip ---
    d_x = (c[MF.pDx1] + c[MF.pDx2] * dfz) * fz
    e_x = ((c[MF.pEx1] + c[MF.pEx2] * dfz + c[MF.pEx3] * dfz * dfz)
           * (1.0 - c[MF.pEx4] * _sgn(kappa)))
    k_xk = fz * (c[MF.pKx1] + c[MF.pKx2] * dfz) * math.exp(c[MF.pKx3] * dfz)
    b_x = k_xk / (c[MF.Cx] * d_x)
    bk = b_x * kappa
    f_x0 = d_x * math.sin(c[MF.Cx] * math.atan(bk - e_x * (bk - math.atan(bk))))
    # --- combined slip weighting of F_x by alpha ---
    b_xa = c[MF.rBx1] * math.cos(math.atan(c[MF.rBx2] * kappa))
    g_xa = math.cos(c[MF.Cxal] * math.atan(b_xa * alpha))
    f_x = g_xa * f_x0
    # --- lateral, pure slip with camber ---
    g2 = gamma * gamma
    k_ya = (c[MF.pKy1] * fz0 * math.sin(c[MF.pKy2] * math.atan(
        fz / ((c[MF.pKy3] + c[MF.pKy4] * g2) * fz0))) / (1.0 + c[MF.pKy5] * g2))
    d_y = fz * c[MF.pDy1] * math.exp(c[MF.pDy2] * dfz) / (1.0 + c[MF.pDy3] * g2)
    e_y = c[MF.pEy1] + c[MF.pEy2] * g2 + c[MF.pEy4] * gamma * _sgn(alpha)
    b_y = k_ya / (c[MF.Cy] * d_y)
    k_yg = (c[MF.pKy6] + c[MF.pKy7] * dfz) * fz
    b_g = k_yg / (c[MF.Cga] * d_y)
    ba = b_y * alpha
    bg = b_g * gamma
    f_y0 = d_y * math.sin(c[MF.Cy] * math.atan(ba - e_y * (ba - math.atan(ba)))
                          + c[MF.Cga] * math.atan(bg - c[MF.Ega] * (bg - math.atan(bg))))
    # --- combined slip weighting of F_y by kappa ---
    b_yk = c[MF.rBy1] * math.cos(math.atan(c[MF.rBy2] * (alpha - c[MF.rBy3])))
    g_yk = math.cos(c[MF.Cyka] * math.atan(b_yk * kappa))
    f_y = g_yk * f_y0
    # --- aligning moment: pneumatic trail on the camber-free force, residual torque ---
    d_y0 = fz * c[MF.pDy1] * math.exp(c[MF.pDy2] * dfz)
    k_ya0 = c[MF.pKy1] * fz0 * math.sin(c[MF.pKy2] * math.atan(fz / (c[MF.pKy3] * fz0)))
    b_y0 = k_ya0 / (c[MF.Cy] * d_y0)
    ba0 = b_y0 * alpha
    f_y00 = d_y0 * math.sin(c[MF.Cy] * math.atan(ba0 - c[MF.pEy1] * (ba0 - math.atan(ba0))))
    s_hr = (c[MF.qHz3] + c[MF.qHz4] * dfz) * gamma
    b_t = ((c[MF.qBz1] + c[MF.qBz2] * dfz)
           * (1.0 + c[MF.qBz5] * abs(gamma) + c[MF.qBz6] * g2))
    d_t = (fz * (c[MF.R0] / fz0) * (c[MF.qDz1] + c[MF.qDz2] * dfz)
           * (1.0 + c[MF.qDz3] * abs(gamma) + c[MF.qDz4] * g2))
    e_t = ((c[MF.qEz1] + c[MF.qEz2] * dfz)
           * (1.0 + c[MF.qEz5] * gamma * (2.0 / math.pi) * math.atan(b_t * c[MF.Ct] * alpha)))
    b_r = c[MF.qBz9] + c[MF.qBz10] * b_y0 * c[MF.Cy]
    cos_a = 1.0 / math.sqrt(1.0 + alpha * alpha)
    d_r = (fz * c[MF.R0] * ((c[MF.qDz8] + c[MF.qDz9] * dfz) * gamma
                            + (c[MF.qDz10] + c[MF.qDz11] * dfz) * gamma * abs(gamma)) * cos_a)
    kk = k_xk * kappa / k_ya0
    a_t = math.sqrt(alpha * alpha + kk * kk) * _sgn(alpha)
    a_r = math.sqrt((alpha + s_hr) ** 2 + kk * kk) * _sgn(alpha + s_hr)
    m_zr = d_r * math.cos(math.atan(b_r * a_r))
    bt = b_t * a_t
    trail = d_t * math.cos(c[MF.Ct] * math.atan(bt - e_t * (bt - math.atan(bt)))) * cos_a
    m_z = trail * g_yk * f_y00 - m_zr
    return f_x, f_y, m_z


@njit
def mf_forces(kappa, alpha, gamma, fz, c):
    """
    Evaluate the tyre forces in the paper's ISO convention (see the module docstring).

    :param kappa: longitudinal slip, positive driving [1]
    :param alpha: slip angle of eq. (53) [rad]
    :param gamma: camber angle of eq. (49), positive leaning right [rad]
    :param fz: normal load [N]
    :param c: packed coefficients (order :data:`MF_NAMES`)
    :returns: ``(F_x, F_y, M_z)`` along ``i_T``, ``j_T`` and about ``k_T`` [N, N, N m]
    """
    f_x, f_y, m_z = mf_native(kappa, alpha, -gamma, fz, c)
    return f_x, f_y, -m_z


@njit
def slip_rates(kappa, tan_a, v_cx, v_sx, v_cy, roll_speed, sigma_x, sigma_y, v_low):
    """
    Return the relaxation rates ``(dkappa/dt, dtan_alpha/dt)`` [1/s].

    :param kappa: relaxed longitudinal slip [1]
    :param tan_a: relaxed tangent of the slip angle [1]
    :param v_cx: contact-point speed along ``i_T`` [m/s]
    :param v_sx: longitudinal slip speed of the wheel's material contact point [m/s]
    :param v_cy: lateral speed of the contact point along ``j_T`` [m/s]
    :param roll_speed: rolling speed ``rho |Omega|`` [m/s]
    :param sigma_x: longitudinal relaxation length [m]
    :param sigma_y: lateral relaxation length [m]
    :param v_low: speed floor of the slip denominators [m/s]
    """
    den_x = max(abs(v_cx), roll_speed, v_low)
    den_y = max(abs(v_cx), v_low)
    return (-v_sx - den_x * kappa) / sigma_x, (-v_cy - den_y * tan_a) / sigma_y


def cornering_stiffness(c: np.ndarray, fz: float, h: float = 1e-6) -> float:
    """Return ``dF_y/dalpha`` at zero slip and camber [N/rad] (central difference)."""
    fp = mf_forces(0.0, h, 0.0, fz, c)[1]
    fm = mf_forces(0.0, -h, 0.0, fz, c)[1]
    return (fp - fm) / (2.0 * h)


def camber_stiffness(c: np.ndarray, fz: float, h: float = 1e-6) -> float:
    """Return ``dF_y/dgamma`` at zero slip and camber [N/rad] (ISO: negative)."""
    fp = mf_forces(0.0, 0.0, h, fz, c)[1]
    fm = mf_forces(0.0, 0.0, -h, fz, c)[1]
    return (fp - fm) / (2.0 * h)
