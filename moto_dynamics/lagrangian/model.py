"""
Constrained-Lagrangian riderless motorcycle with tyre slip (Yi and Zhang, Secs. 2, 3, 5.1-5.2).

Frame: SAE (x forward, y right, z down), as the paper. ROS conversions live in
:mod:`moto_dynamics.frames` only.

State ``x`` (index constants in :data:`S`, units SI):

==  ============  =========  ====================================================
 0  X             m          C2 position, ground frame N
 1  Y             m          C2 position, ground frame N
 2  psi           rad        yaw (3-1-2 Euler, eq. 1)
 3  phi           rad        roll, positive right side down
 4  phi_dot       rad/s      roll rate
 5  v_rx          m/s        C2 velocity along x (wheel-base frame)
 6  v_ry          m/s        C2 velocity along y (lateral sliding)
 7  steer         rad        steer angle phi_s about the steering axis (eq. 3)
 8  steer_rate    rad/s      steer rate
 9  omega_f       rad/s      front wheel spin
10  omega_r       rad/s      rear wheel spin
11  lam_g_f       1          relaxed side-slip ratio tan(gamma_f), front
12  lam_g_r       1          relaxed side-slip ratio tan(gamma_r), rear
13  a_Gx          m/s^2      lagged longitudinal acceleration of G for load transfer (32)
14  steer_ref     rad        the steering servo's angle reference: its rate command integrated
==  ============  =========  ====================================================

Input ``u`` = ``[steer_rate_cmd, omega_f_cmd, omega_r_cmd]`` (rad/s, SAE steer sign): what
``/moto/command`` carries. With ``front_passive`` (the pocket bike: rear-wheel drive, no front
brake) ``omega_f_cmd`` is ignored and the front wheel always rolls freely.

Equations (derivation in docs/model.md, checked by sympy in test/test_lagrangian_derivation.py):

- kinematic steering variable ``sigma = tan(phi_g) = tan(steer) c_xi / c_phi`` (eqs. 2-3);
  ``omega_sigma`` is its exact time derivative (eq. 4 is its small-angle form);
- yaw constraint ``psi_dot = sigma v_rx / l`` (eq. 5);
- ``M q_ddot = K_m + B_m [omega_sigma, F_fx, F_fy, F_rx, F_ry]`` for
  ``q_dot = [phi_dot, v_rx, v_ry]`` (eqs. 18-22) by the Lagrange-d'Alembert principle, with
  the corrections listed in docs/errata.md: the centripetal and yaw-coupling terms the printed
  (19)-(20) omit, the roll inertia ``I_x`` (eq. 22 is singular upright without it), and forces
  that are all "on the bike, along +axes" (front ones in the front-wheel frame).
- tyres: slip kinematics (23)-(28) with a regularised speed ``max(|v|, v_reg)`` that removes
  the 1/v_rx stiffness at the paper's 0.1 m/s start: the longitudinal slip is quasi-static
  (algebraic), the side slip has first-order relaxation (length ``sigma_g``); forces (29)-(31)
  or coupled (62)-(63); camber via lam_eq; loads (32) with the lagged ``a_Gx``, limited to
  wheel lift (each load in [0, m g]); load-proportional stiffness.
- actuators: steering-rate servo (first order, rate and angle limits) or the full steering
  dynamics (16) with the trail moment (13) and a servo torque; wheel-speed loops (first order,
  acceleration-limited); the front wheel only brakes (it cannot spin faster than free rolling).
- free front wheel (released brake, or always with ``front_passive``): the model has no wheel
  spin inertia, so a free wheel's spin follows the rolling speed ``v_fxw / r`` of its contact
  point: feed-forward of ``d(v_fxw)/dt`` at constant steer plus a fast first-order correction
  (``_TAU_FREE`` = 5 ms). Its slip, hence its longitudinal force, stays ~0: the force that
  spins up a real wheel, ``I_w a / r^2`` (about 1.5 N for a 3 kg, 0.141 m pocket-bike wheel at
  1 m/s^2), and bearing drag are neglected. A physical spin state ``I_w omega' = -r F_fx`` would
  be stiff: its slip time constant ``I_w max(v, v_reg) / (r^2 k_lambda)`` is 0.13 ms for the
  pocket bike at ``v_reg``, below the 1 ms RK4 step.
"""

import enum
import math

import numpy as np

from .tyre import coupled_lateral, coupled_longitudinal, piecewise_force
from .._jit import njit
from ..params import LagrangianParams, P

__all__ = ['S', 'STATE_NAMES', 'STATE_UNITS', 'OUT', 'OUTPUT_NAMES', 'rhs', 'evaluate',
           'eom_matrices', 'tyre_forces', 'rk4_integrate', 'point_acceleration', 'initial_state',
           'LagrangianPlant']

STATE_NAMES = ('X', 'Y', 'psi', 'phi', 'phi_dot', 'v_rx', 'v_ry', 'steer', 'steer_rate',
               'omega_f', 'omega_r', 'lam_g_f', 'lam_g_r', 'a_Gx', 'steer_ref')
STATE_UNITS = ('m', 'm', 'rad', 'rad', 'rad/s', 'm/s', 'm/s', 'rad', 'rad/s', 'rad/s',
               'rad/s', '1', '1', 'm/s^2', 'rad')

OUTPUT_NAMES = ('phi_ddot', 'v_rx_dot', 'v_ry_dot', 'psi_dot', 'psi_ddot', 'sigma',
                'omega_sigma', 'F_fz', 'F_rz', 'F_fx', 'F_fy', 'F_rx', 'F_ry', 'gamma_f',
                'gamma_r', 'a_Gx_true', 'M_s', 'tau_s', 'steer_rate_cmd_eff', 'omega_f_target',
                'omega_r_target', 'sat_f', 'sat_r', 'camber_f', 'v_fxw', 'lam_s_f', 'lam_s_r')


#: State indices, e.g. ``x[S.phi]`` (IntEnum: numba folds them to constants).
S = enum.IntEnum('S', [(n, i) for i, n in enumerate(STATE_NAMES)])
#: Output indices of :func:`evaluate`.
OUT = enum.IntEnum('OUT', [(n, i) for i, n in enumerate(OUTPUT_NAMES)])

_NX = len(STATE_NAMES)
_NO = len(OUTPUT_NAMES)
#: Time constant of a free-rolling front wheel's spin following the rolling speed [s].
_TAU_FREE = 0.005


@njit
def _eom_terms(phi, sigma, phi_dot, v_rx, v_ry, omega_sigma, p):
    """
    Return the entries of :func:`eom_matrices` as floats (no arrays: the plant's inner loop).

    ``(M_00, M_01, M_02, M_11, M_12, K_0, K_1, K_2, B_00, B_10, B_11, B_13, B_20, B_21, B_22,
    B_24)``: ``M`` is symmetric with ``M_22 = 1``; the other entries of ``B`` are 0.
    """
    m = p[P.m]
    b = p[P.b]
    l = p[P.l]  # noqa: E741
    h = p[P.h]
    g = p[P.g]
    c = math.cos(phi)
    s = math.sin(phi)
    cxi = math.cos(p[P.xi])
    e = 1.0 - h * sigma * s / l          # (1 - h sigma s_phi / l)
    rt = math.sqrt(1.0 + sigma * sigma)  # sqrt(1 + sigma^2)
    M_00 = h * h + p[P.I_x] / m
    M_01 = b * h * sigma * c / l
    M_02 = h * c
    M_11 = e * e + b * b * sigma * sigma / (l * l)
    M_12 = b * sigma / l
    K_0 = (g * (h * s + b * p[P.l_t] * cxi * sigma * c / l)
           - e * h * sigma * c * v_rx * v_rx / l
           - p[P.J_s] * c * s * omega_sigma * omega_sigma / (m * cxi * cxi))
    K_1 = (2.0 * e * h * sigma * c * phi_dot * v_rx / l
           + b * h * sigma * s * phi_dot * phi_dot / l
           + e * sigma * v_rx * v_ry / l
           - p[P.C_d] * v_rx * abs(v_rx) / m)
    K_2 = h * s * phi_dot * phi_dot - e * sigma * v_rx * v_rx / l
    B_00 = -b * h * c * v_rx / l
    B_10 = (e * h * s / l - b * b * sigma / (l * l)) * v_rx
    B_11 = rt / m
    B_13 = 1.0 / m
    B_20 = -b * v_rx / l
    B_21 = sigma / (m * rt)
    B_22 = 1.0 / (m * rt)
    B_24 = 1.0 / m
    return (M_00, M_01, M_02, M_11, M_12, K_0, K_1, K_2, B_00, B_10, B_11, B_13, B_20, B_21,
            B_22, B_24)


@njit
def eom_matrices(phi, sigma, phi_dot, v_rx, v_ry, omega_sigma, p):
    """
    Return ``(M, K_m, B_m)`` of ``M q_ddot = K_m + B_m [omega_sigma, F_fx, F_fy, F_rx, F_ry]``.

    ``q_dot = [phi_dot, v_rx, v_ry]``; eqs. (18)-(22), corrected (docs/errata.md). Forces are on
    the bike along +axes (SAE): ``F_fx, F_fy`` in the front-wheel frame rotated by
    ``phi_g = atan(sigma)``, ``F_rx, F_ry`` in the wheel-base frame. Drag is in ``K_m``. The
    entries are :func:`_eom_terms`'.
    """
    (M_00, M_01, M_02, M_11, M_12, K_0, K_1, K_2, B_00, B_10, B_11, B_13, B_20, B_21, B_22,
     B_24) = _eom_terms(phi, sigma, phi_dot, v_rx, v_ry, omega_sigma, p)
    M = np.empty((3, 3))
    M[0, 0] = M_00
    M[0, 1] = M_01
    M[0, 2] = M_02
    M[1, 0] = M_01
    M[1, 1] = M_11
    M[1, 2] = M_12
    M[2, 0] = M_02
    M[2, 1] = M_12
    M[2, 2] = 1.0
    K = np.empty(3)
    K[0] = K_0
    K[1] = K_1
    K[2] = K_2
    B = np.zeros((3, 5))
    B[0, 0] = B_00
    B[1, 0] = B_10
    B[1, 1] = B_11
    B[1, 3] = B_13
    B[2, 0] = B_20
    B[2, 1] = B_21
    B[2, 2] = B_22
    B[2, 4] = B_24
    return M, K, B


@njit
def _solve3(a, b_, c_, d, e, f_, f0, f1, f2):
    """
    Solve the 3x3 symmetric system ``M q = f`` by Cramer's rule; return ``q`` (3 floats).

    ``M``'s upper triangle is ``a, b_, c_`` (row 0), ``d, e`` (row 1), ``f_`` (row 2).
    """
    c00 = d * f_ - e * e
    c01 = c_ * e - b_ * f_
    c02 = b_ * e - c_ * d
    det = a * c00 + b_ * c01 + c_ * c02
    c11 = a * f_ - c_ * c_
    c12 = b_ * c_ - a * e
    c22 = a * d - b_ * b_
    return ((c00 * f0 + c01 * f1 + c02 * f2) / det,
            (c01 * f0 + c11 * f1 + c12 * f2) / det,
            (c02 * f0 + c12 * f1 + c22 * f2) / det)


@njit
def _clamp(v, lo, hi):
    return lo if v < lo else (hi if v > hi else v)


@njit
def tyre_forces(lam_s, lam_g, camber, F_z, p):
    """Return ``(F_x, F_y, saturated)`` on the bike for one tyre."""
    scale = F_z / p[P.F_z0]
    k_l0 = p[P.k_lambda] * scale
    k_g0 = p[P.k_gamma] * scale
    k_ph = p[P.k_phi] * scale
    if p[P.coupled] > 0.5:
        k_x, lam_sm = coupled_longitudinal(k_l0, p[P.lam_sm], lam_g, p[P.a_1])
        k_y, lam_gm = coupled_lateral(k_g0, p[P.lam_gm], lam_s, p[P.a_2], p[P.a_3])
    else:
        k_x, lam_sm = k_l0, p[P.lam_sm]
        k_y, lam_gm = k_g0, p[P.lam_gm]
    lam_smax = p[P.lam_smax] * lam_sm / p[P.lam_sm]
    lam_gmax = p[P.lam_gmax] * lam_gm / p[P.lam_gm]
    F_x = -piecewise_force(lam_s, k_x, lam_sm, lam_smax, p[P.alpha_s])
    lam_eq = lam_g
    if k_g0 > 0.0:
        lam_eq = lam_g + (k_ph / k_g0) * math.tan(camber)
    F_y = piecewise_force(lam_eq, k_y, lam_gm, lam_gmax, p[P.alpha_g])
    sat = 1.0 if (abs(lam_eq) > lam_gm or abs(lam_s) > lam_sm) else 0.0
    return F_x, F_y, sat


@njit
def evaluate(x, u, p, dx, out):
    """Fill ``dx`` (state derivative) and ``out`` (named outputs, :data:`OUT`); return None."""
    if dx.shape[0] != _NX or out.shape[0] != _NO or x.shape[0] != _NX or u.shape[0] != 3:
        raise ValueError('evaluate: x and dx need len(S), out len(OUT) and u 3 entries')
    m = p[P.m]
    b = p[P.b]
    l = p[P.l]  # noqa: E741
    h = p[P.h]
    g = p[P.g]
    r = p[P.r]
    xi = p[P.xi]
    cxi = math.cos(xi)
    sxi = math.sin(xi)

    psi = x[2]
    phi = x[3]
    phi_dot = x[4]
    v_rx = x[5]
    v_ry = x[6]
    steer = x[7]
    steer_rate = x[8]
    om_f = x[9]
    om_r = x[10]
    c = math.cos(phi)
    s = math.sin(phi)

    # --- steering geometry, eqs. (2)-(4), (8) ---
    tst = math.tan(steer)
    cst = math.cos(steer)
    sigma = tst * cxi / c
    omega_sigma = cxi * (steer_rate / (cst * cst * c) + tst * s * phi_dot / (c * c))
    psi_dot = sigma * v_rx / l
    rt = math.sqrt(1.0 + sigma * sigma)
    cg = 1.0 / rt
    camber_f = phi + steer * sxi

    # --- contact-point velocities, eqs. (25), (28) ---
    v_fx = v_rx
    v_fy = v_ry + sigma * v_rx - r * steer_rate * sxi * c
    v_fxw = cg * (v_fx + sigma * v_fy)
    v_fyw = cg * (-sigma * v_fx + v_fy)

    # --- normal loads (32) on the lagged a_Gx, limited to wheel lift: F_fz, F_rz in [0, m g]
    a_lt = _clamp(x[S.a_Gx], -g * (l - b) / h, g * b / h)
    F_fz = m * g * b / l - m * h * a_lt / l
    F_rz = m * g - F_fz

    # --- slips: quasi-static longitudinal (23), (28) with the regularised speed; relaxed
    # side slips. The front wheel has no motor: only braking slip counts ---
    vr_eff = max(abs(v_rx), p[P.v_reg])
    vf_eff = max(abs(v_fxw), p[P.v_reg])
    free_f = max(v_fxw / r, 0.0)
    lam_s_f = max(v_fxw - r * om_f, 0.0) / vf_eff
    lam_s_r = (v_rx - r * om_r) / vr_eff

    # --- tyre forces (29)-(31)/(62)-(63) ---
    F_fx, F_fy, sat_f = tyre_forces(lam_s_f, x[S.lam_g_f], camber_f, F_fz, p)
    F_rx, F_ry, sat_r = tyre_forces(lam_s_r, x[S.lam_g_r], phi, F_rz, p)

    # --- equations of motion (18)-(21) ---
    # M q_ddot = f = K + B [omega_sigma, F_fx, F_fy, F_rx, F_ry] in floats (no arrays in
    # the inner loop); the products with B's zero entries are kept: the same sums, bit for
    # bit, as the matrix form of eom_matrices
    (M_00, M_01, M_02, M_11, M_12, K_0, K_1, K_2, B_00, B_10, B_11, B_13, B_20, B_21, B_22,
     B_24) = _eom_terms(phi, sigma, phi_dot, v_rx, v_ry, omega_sigma, p)
    f0 = K_0 + B_00 * omega_sigma + 0.0 * F_fx + 0.0 * F_fy + 0.0 * F_rx + 0.0 * F_ry
    f1 = K_1 + B_10 * omega_sigma + B_11 * F_fx + 0.0 * F_fy + B_13 * F_rx + 0.0 * F_ry
    f2 = K_2 + B_20 * omega_sigma + B_21 * F_fx + B_22 * F_fy + 0.0 * F_rx + B_24 * F_ry
    phi_ddot, v_rx_dot, v_ry_dot = _solve3(M_00, M_01, M_02, M_11, M_12, 1.0, f0, f1, f2)
    psi_ddot = (omega_sigma * v_rx + sigma * v_rx_dot) / l
    # acceleration of G along x (Appendix B, x component)
    a_Gx = (v_rx_dot - v_ry * psi_dot - h * psi_ddot * s - b * psi_dot * psi_dot
            - 2.0 * h * psi_dot * phi_dot * c)

    # --- steering actuator ---
    cmd = _clamp(u[0], -p[P.steer_rate_max], p[P.steer_rate_max])
    k_stop = 1.0 / (2.5 * p[P.tau_steer])
    cmd = min(cmd, k_stop * (p[P.steer_max] - steer))
    cmd = max(cmd, k_stop * (-p[P.steer_max] - steer))
    # trail moment (13) of the lateral force: a rightward front force aligns (steers left).
    # The F_fz term of (13) is the same moment as the trail term of V (7) (tan xi = l_t/r
    # makes l_t/sqrt(1 + (l_t/r)^2) = l_t c_xi); it enters once, through tau_g below.
    M_s = -p[P.l_t] / math.sqrt(1.0 + (p[P.l_t] / r) ** 2) * F_fy * math.cos(camber_f)
    tau_s = 0.0
    if p[P.steer_dynamic] > 0.5:
        # position servo on the integrated rate command, with rate feedback (PD)
        tau_s = _clamp(p[P.K_servo_p] * (x[S.steer_ref] - steer)
                       + p[P.K_servo] * (cmd - steer_rate), -p[P.tau_s_max], p[P.tau_s_max])
        tau_g = m * g * b * p[P.l_t] * cxi * cxi * s / (l * c * cst * cst)
        steer_acc = (tau_s + M_s + tau_g) / p[P.J_s]
    else:
        steer_acc = (cmd - steer_rate) / p[P.tau_steer]

    # --- wheel-speed loops; the front wheel only brakes ---
    om_max = p[P.omega_max]
    acc = p[P.wheel_acc_max]
    tgt_r = _clamp(u[2], 0.0, om_max)
    passive = p[P.front_passive] > 0.5    # no front brake: the command is ignored
    tgt_f = free_f if passive else min(_clamp(u[1], 0.0, om_max), free_f)
    if not passive and u[1] < free_f:     # braking: the brake pulls the wheel to the command
        dom_f = _clamp((tgt_f - om_f) / p[P.tau_wheel], -acc, acc)
    elif free_f > 0.0:    # released: the tyre spins the wheel at the rolling speed (its
        # inertia force, I_w a / r^2 ~ 30 N, neglected): feed-forward of d(v_fxw)/dt at
        # constant steer, and a fast correction, so no lag slip brakes an accelerating bike
        dom_f = (cg * ((1.0 + sigma * sigma) * v_rx_dot + sigma * v_ry_dot) / r
                 + (free_f - om_f) / _TAU_FREE)
    else:
        dom_f = -om_f / _TAU_FREE
    dom_r = _clamp((tgt_r - om_r) / p[P.tau_wheel], -acc, acc)

    # --- side-slip relaxation with the regularised speed (low-speed handling) ---
    cpsi = math.cos(psi)
    spsi = math.sin(psi)
    dx[0] = v_rx * cpsi - v_ry * spsi
    dx[1] = v_rx * spsi + v_ry * cpsi
    dx[2] = psi_dot
    dx[3] = phi_dot
    dx[4] = phi_ddot
    dx[5] = v_rx_dot
    dx[6] = v_ry_dot
    dx[7] = steer_rate
    dx[8] = steer_acc
    dx[9] = dom_f
    dx[10] = dom_r
    dx[11] = (-v_fyw - vf_eff * x[S.lam_g_f]) / p[P.sigma_g]
    dx[12] = (-v_ry - vr_eff * x[S.lam_g_r]) / p[P.sigma_g]
    dx[13] = (a_Gx - x[S.a_Gx]) / p[P.tau_lt]
    ref = x[S.steer_ref]
    dx[14] = 0.0 if ((ref >= p[P.steer_max] and cmd > 0.0)
                     or (ref <= -p[P.steer_max] and cmd < 0.0)) else cmd

    out[0] = phi_ddot
    out[1] = v_rx_dot
    out[2] = v_ry_dot
    out[3] = psi_dot
    out[4] = psi_ddot
    out[5] = sigma
    out[6] = omega_sigma
    out[7] = F_fz
    out[8] = F_rz
    out[9] = F_fx
    out[10] = F_fy
    out[11] = F_rx
    out[12] = F_ry
    out[13] = math.atan(x[S.lam_g_f])
    out[14] = math.atan(x[S.lam_g_r])
    out[15] = a_Gx
    out[16] = M_s
    out[17] = tau_s
    out[18] = cmd
    out[19] = tgt_f
    out[20] = tgt_r
    out[21] = sat_f
    out[22] = sat_r
    out[23] = camber_f
    out[24] = v_fxw
    out[25] = lam_s_f
    out[26] = lam_s_r


@njit
def rhs(t, x, u, p):
    """Return ``dx/dt = f(t, x, u, p)`` (time-invariant; ``t`` kept for the protocol)."""
    dx = np.empty(_NX)
    out = np.empty(_NO)
    evaluate(x, u, p, dx, out)
    return dx


@njit
def rk4_integrate(x, u, p, dt, n):
    """
    Advance ``x`` by ``n`` RK4 steps of ``dt`` with ``u`` held.

    Stops early when ``|phi|`` exceeds the roll limit (fallen) or the state stops being
    finite. Returns ``(x_new, steps_done, status)`` with status 0 ok, 1 fallen, 2 non-finite
    (``x_new`` is then the last finite state).
    """
    k1 = np.empty(_NX)
    k2 = np.empty(_NX)
    k3 = np.empty(_NX)
    k4 = np.empty(_NX)
    out = np.empty(_NO)
    xt = np.empty(_NX)
    xc = x.copy()
    lim = p[P.roll_limit]
    for i in range(n):
        evaluate(xc, u, p, k1, out)
        for j in range(_NX):
            xt[j] = xc[j] + 0.5 * dt * k1[j]
        evaluate(xt, u, p, k2, out)
        for j in range(_NX):
            xt[j] = xc[j] + 0.5 * dt * k2[j]
        evaluate(xt, u, p, k3, out)
        for j in range(_NX):
            xt[j] = xc[j] + dt * k3[j]
        evaluate(xt, u, p, k4, out)
        ok = True
        for j in range(_NX):
            xt[j] = xc[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            if not math.isfinite(xt[j]):
                ok = False
        if not ok:
            return xc, i, 2
        for j in range(_NX):
            xc[j] = xt[j]
        if abs(xc[3]) > lim:
            return xc, i + 1, 1
    return xc, n, 0


@njit
def rk4_integrate_evaluate(x, u, p, dt, n, dx, out):
    """Return :func:`rk4_integrate`'s result; fill ``dx``, ``out`` at the state reached."""
    x_new, done, status = rk4_integrate(x, u, p, dt, n)
    evaluate(x_new, u, p, dx, out)
    return x_new, done, status


@njit
def point_acceleration(x, out, px, pz):
    """
    Acceleration [m/s^2] of a rear-frame point in the wheel-base frame (SAE x, y, z).

    The point sits ``px`` forward of C2 and ``pz`` above the ground in the rear frame (G is
    ``px = b, pz = h``). Its velocity is ``(v_rx - pz s psi_dot, v_ry + px psi_dot +
    pz c phi_dot, pz s phi_dot)``; the frame yaws at ``psi_dot``.
    """
    phi = x[3]
    phi_dot = x[4]
    v_rx = x[5]
    v_ry = x[6]
    c = math.cos(phi)
    s = math.sin(phi)
    psi_dot = out[3]
    psi_ddot = out[4]
    vx = v_rx - pz * s * psi_dot
    vy = v_ry + px * psi_dot + pz * c * phi_dot
    dvx = out[1] - pz * (c * phi_dot * psi_dot + s * psi_ddot)
    dvy = out[2] + px * psi_ddot + pz * (c * out[0] - s * phi_dot * phi_dot)
    dvz = pz * (c * phi_dot * phi_dot + s * out[0])
    a = np.empty(3)
    a[0] = dvx - psi_dot * vy
    a[1] = dvy + psi_dot * vx
    a[2] = dvz
    return a


def initial_state(params: LagrangianParams, v0: float = 0.1, X: float = 0.0, Y: float = 0.0,
                  psi: float = 0.0, phi: float = 0.0, steer: float = 0.0) -> np.ndarray:
    """Return a consistent SAE state: rolling freely at ``v0`` [m/s], zero slip."""
    x = np.zeros(_NX)
    x[S.X] = X
    x[S.Y] = Y
    x[S.psi] = psi
    x[S.phi] = phi
    x[S.v_rx] = v0
    x[S.steer] = steer
    x[S.steer_ref] = steer
    x[S.omega_f] = v0 / params.r
    x[S.omega_r] = v0 / params.r
    return x


class LagrangianPlant:
    """Stateful wrapper: fixed-step RK4 at ``params.dt``, fallen detection, named outputs."""

    def __init__(self, params: LagrangianParams, x0: np.ndarray = None):
        """Create the plant at ``x0`` (default: :func:`initial_state` at 0.1 m/s)."""
        self.params = params
        self.p = params.to_array()
        self.dt = params.dt
        self.reset(initial_state(params) if x0 is None else x0)

    def reset(self, x0: np.ndarray, t: float = 0.0) -> None:
        """Set the state (SAE, :data:`S` order) and the time [s]."""
        x0 = np.asarray(x0, dtype=np.float64)
        if x0.shape != (_NX,) or not np.all(np.isfinite(x0)):
            raise ValueError(f'initial state must be {_NX} finite numbers')
        self.x = x0.copy()
        self.t0 = float(t)
        self.steps = 0
        self.u = np.zeros(3)
        self.fallen = abs(self.x[S.phi]) > self.params.roll_limit
        self.status = 1 if self.fallen else 0

    def step(self, u, duration: float, evaluated=None) -> int:
        """
        Hold ``u`` for ``duration`` [s] (rounded to whole steps); return steps done.

        :param evaluated: ``(dx, out)``: arrays that :func:`evaluate` fills at the state
            reached, with ``u`` (in the same compiled call as the steps: a sampled loop's
            next outputs)
        """
        self.u = np.asarray(u, dtype=np.float64).reshape(3)
        n = int(round(duration / self.dt))
        if self.fallen or n <= 0:
            if evaluated is not None:
                evaluate(self.x, self.u, self.p, evaluated[0], evaluated[1])
            return 0
        if evaluated is None:
            x, done, status = rk4_integrate(self.x, self.u, self.p, self.dt, n)
        else:
            x, done, status = rk4_integrate_evaluate(self.x, self.u, self.p, self.dt, n,
                                                     evaluated[0], evaluated[1])
        self.x = x
        self.steps += done
        if status:
            self.status = int(status)
            self.fallen = True
        return int(done)

    @property
    def t(self) -> float:
        """Plant time [s]: start time plus whole steps (no float drift)."""
        return self.t0 + self.steps * self.dt

    def outputs(self) -> dict:
        """Evaluate every named output of :data:`OUTPUT_NAMES`, and dx, at the state."""
        dx = np.empty(_NX)
        out = np.empty(_NO)
        evaluate(self.x, self.u, self.p, dx, out)
        d = dict(zip(OUTPUT_NAMES, out.tolist()))
        d['_out'] = out
        d['_dx'] = dx
        return d
