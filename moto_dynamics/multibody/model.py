"""
11-DoF, six-body motorcycle by Jourdain's principle (Nehaoua et al. 2013, Secs. 2-4, appendix 9).

Frame: ISO (x forward, y left, z up), as the paper. Everything is expressed in the vehicle frame
R_v, which follows the yaw of the rear body and has its origin v on the ground (Sec. 2.2).

Bodies (index ``BODY``): 0 ``G_r`` rear body with rider, 1 ``G_f`` upper front body, 2 ``G_l``
lower front body (telescopic travel), 3 ``G_s`` swing arm, 4 ``R_r`` rear wheel, 5 ``R_f`` front
wheel.

State ``x`` (index constants in :data:`S`, SI units; 26 entries):

==  ============  =======  ===========================================================
 0  x, y          m        position of v in the ground frame (1: y)
 2  psi           rad      yaw of R_v
 3  z             m        vertical displacement of P along k_phi (eq. 15)
 4  phi           rad      roll about i_v (positive: lean right)
 5  theta         rad      pitch of the rear body about j_phi (positive: nose down)
 6  delta         rad      steer about the steering axis k_eps (positive: steer left)
 7  lam_f         m        front travel along the steering axis (positive: compression)
 8  mu            rad      absolute swing-arm pitch about j_phi
 9  zeta_f        rad      front wheel spin relative to the fork
10  zeta_r        rad      rear wheel spin relative to R_phi (absolute about its axle)
11  vartheta      ...      the 11 generalised velocities (9): v_x, v_y, psi_dot, z_dot,
                           phi_dot, theta_dot, delta_dot, lam_f_dot, mu_dot, zeta_f_dot,
                           zeta_r_dot (indices 11-21)
22  kappa_f, _r   1        relaxed longitudinal slips (22, 23)
24  tan_a_f, _r   1        relaxed tangents of the slip angles (24, 25)
==  ============  =======  ===========================================================

Input ``u`` = ``[tau_r, tau_D, tau_Bf, tau_Br]`` [N m]: rider steer torque, drive torque on the
rear wheel (reacted by the rear body), front and rear brake torques (magnitudes; a brake
always opposes the wheel's spin relative to its carrier, saturating as ``tanh(w/omega_b)``).

Formulation: Jacobian assembly in compiled scalar code. The 3x11 linear and angular
Jacobians of appendix 9 are filled per body (with the errata of docs/errata.md: the pitch
column of ``G_l`` and ``R_f``, and the contact-point vector of eq. 52) once per right-hand side,
into preallocated scratch (no temporaries: 3-vectors are scalar tuples);
``M = sum m J_v^T J_v + J_w^T I J_w`` (11); the residual accelerations of (8) are
``a_R = (dJ_v/dt) vartheta + psi_dot e_z x v`` and ``eps_R = (dJ_w/dt) vartheta + psi_dot e_z x
w`` (R_v rotates with psi_dot), where ``(dJ/dt) vartheta`` is analytic: each Jacobian column
is a frame vector (``e_zp, e_th, e_d, e_zf``) or a cross product with a body vector, and these
change with the frames' angular velocities ``phi_dot e_x``, ``+ theta_dot e_th``,
``+ delta_dot e_d`` and the bodies' configuration velocities ``J_v[:, 3:9] q_dot``. Then Q_R
(13), gravity (42), steer torque and damper (43), drive and brakes (44), suspensions (45)-(48)
and tyres (49)-(55) with :mod:`moto_dynamics.multibody.magic_formula`. ``M vartheta_dot = Q_a -
Q_R`` is
solved by an in-place Cholesky. All of it is numba-compiled (cached); :func:`rk4_integrate`
allocates the scratch once per call. :mod:`moto_dynamics.multibody.reference` keeps the original
straightforward numpy formulation (central-difference ``dJ/dt``) as the benchmark's baseline
and as a test reference.
"""

import enum
import math

import numpy as np

from .magic_formula import mf_forces, slip_rates
from .params import MB, MFMCTyre, MultibodyParams
from .._jit import njit

__all__ = ['S', 'STATE_NAMES', 'BODY', 'OUT', 'OUTPUT_NAMES', 'NX', 'kinematics',
           'mass_matrix', 'evaluate', 'rhs', 'rk4_integrate', 'energy', 'pack',
           'rear_motion_ratio', 'initial_state', 'body_masses', 'MultibodyPlant']

STATE_NAMES = ('x', 'y', 'psi', 'z', 'phi', 'theta', 'delta', 'lam_f', 'mu', 'zeta_f',
               'zeta_r', 'v_x', 'v_y', 'psi_dot', 'z_dot', 'phi_dot', 'theta_dot',
               'delta_dot', 'lam_f_dot', 'mu_dot', 'zeta_f_dot', 'zeta_r_dot',
               'kappa_f', 'kappa_r', 'tan_a_f', 'tan_a_r')
#: State indices, e.g. ``x[S.phi]``.
S = enum.IntEnum('S', [(n, i) for i, n in enumerate(STATE_NAMES)])
BODY = enum.IntEnum('BODY', [('Gr', 0), ('Gf', 1), ('Gl', 2), ('Gs', 3), ('Rr', 4), ('Rf', 5)])
OUTPUT_NAMES = ('Fz_f', 'Fz_r', 'Fx_f', 'Fx_r', 'Fy_f', 'Fy_r', 'Mz_f', 'Mz_r',
                'alpha_f', 'alpha_r', 'gamma_f', 'gamma_r', 'pen_f', 'pen_r',
                'lam_r', 'F_shock', 'x_cf', 'x_cr')
#: Output indices of ``evaluate``'s ``out`` vector.
OUT = enum.IntEnum('OUT', [(n, i) for i, n in enumerate(OUTPUT_NAMES)])
NX = len(STATE_NAMES)
_NQ = 11
_NO = len(OUTPUT_NAMES)
#: Number of extra packed parameters appended by :func:`pack` (rear shock values).
_NEXTRA = 4


# ----------------------------------------------------------------------------- small algebra
# Scalar helpers returning tuples: numba keeps them in registers (no array temporaries).
@njit
def _cr(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit
def _rxry(cp, sp, a, out):
    """Write ``R_x(phi) R_y(a)`` into ``out`` (``cp, sp`` = cos, sin of phi)."""
    ca, sa = math.cos(a), math.sin(a)
    out[0, 0] = ca
    out[0, 1] = 0.0
    out[0, 2] = sa
    out[1, 0] = sp * sa
    out[1, 1] = cp
    out[1, 2] = -sp * ca
    out[2, 0] = -cp * sa
    out[2, 1] = sp
    out[2, 2] = cp * ca


@njit
def _xz(r, x, z, out):
    """Write ``r [x, 0, z]`` into ``out``."""
    out[0] = r[0, 0] * x + r[0, 2] * z
    out[1] = r[1, 0] * x + r[1, 2] * z
    out[2] = r[2, 0] * x + r[2, 2] * z


@njit
def _setc(jac, k, v0, v1, v2):
    jac[0, k] = v0
    jac[1, k] = v1
    jac[2, k] = v2


@njit
def _setv(jac, k, v):
    jac[0, k] = v[0]
    jac[1, k] = v[1]
    jac[2, k] = v[2]


@njit
def _jcross(jac, k, a, b):
    """Set column ``k`` of ``jac`` to ``a x b``."""
    c0, c1, c2 = _cr(a[0], a[1], a[2], b[0], b[1], b[2])
    _setc(jac, k, c0, c1, c2)


# ----------------------------------------------------------------------------- kinematics
# Rows of the kinematic scratch ``kv`` (shape (_NKV, 3)) filled by _kin_core.
_KV_EZP, _KV_ETH, _KV_ED, _KV_EZF, _KV_RVP, _KV_RPB, _KV_RP, _KV_RB = 0, 1, 2, 3, 4, 5, 6, 12
_NKV = 18


@njit
def _kin_core(z, phi, th, de, lam, mu, p, jv, jw, rot, pos, ctc, sus, kv, rte):
    """
    Fill the structurally non-zero Jacobian entries and the geometry, allocation-free.

    ``kv`` receives the frame vectors ``e_zp, e_th, e_d, e_zf``, ``r_vP``, ``r_PB`` and the
    body vectors from P and from B (rows ``_KV_*``); ``rte`` is 3x3 scratch (``R_phi R_y(theta
    + eps)``). The zero entries of ``jv``/``jw`` are not touched.
    """
    cp, sp = math.cos(phi), math.sin(phi)
    r_phi = rot[4]
    r_phi[0, 0] = 1.0
    r_phi[0, 1] = 0.0
    r_phi[0, 2] = 0.0
    r_phi[1, 0] = 0.0
    r_phi[1, 1] = cp
    r_phi[1, 2] = -sp
    r_phi[2, 0] = 0.0
    r_phi[2, 1] = sp
    r_phi[2, 2] = cp
    r_pt = rot[0]
    r_pm = rot[3]
    _rxry(cp, sp, th, r_pt)
    _rxry(cp, sp, mu, r_pm)
    _rxry(cp, sp, th + p[MB.eps], rte)
    cd, sd = math.cos(de), math.sin(de)
    r_d = rot[1]
    for r in range(3):
        r_d[r, 0] = rte[r, 0] * cd + rte[r, 1] * sd
        r_d[r, 1] = rte[r, 1] * cd - rte[r, 0] * sd
        r_d[r, 2] = rte[r, 2]
    for r in range(3):
        for c in range(3):
            rot[2, r, c] = r_d[r, c]
            rot[5, r, c] = r_d[r, c]
    e_zp = kv[_KV_EZP]
    e_th = kv[_KV_ETH]
    e_d = kv[_KV_ED]
    e_zf = kv[_KV_EZF]
    r_vp = kv[_KV_RVP]
    r_pb = kv[_KV_RPB]
    hz = z + p[MB.h_p]
    l_pb = p[MB.l_PB]
    for r in range(3):
        e_zp[r] = r_phi[r, 2]
        e_th[r] = r_phi[r, 1]
        e_d[r] = rte[r, 2]
        e_zf[r] = r_d[r, 1]
        r_vp[r] = r_phi[r, 2] * hz
        r_pb[r] = rte[r, 0] * l_pb
    _xz(r_pt, p[MB.x_Gr], p[MB.z_Gr], kv[_KV_RP + 0])
    _xz(r_d, p[MB.x_Gf], p[MB.z_Gf], kv[_KV_RB + 1])
    _xz(r_d, p[MB.x_Gl], lam + p[MB.z_Gl], kv[_KV_RB + 2])
    _xz(r_pm, p[MB.x_Gs], p[MB.z_Gs], kv[_KV_RP + 3])
    _xz(r_pm, p[MB.x_Rr], p[MB.z_Rr], kv[_KV_RP + 4])
    _xz(r_d, p[MB.x_Rf], lam + p[MB.z_Rf], kv[_KV_RB + 5])
    for i in (1, 2, 5):
        for r in range(3):
            kv[_KV_RP + i, r] = r_pb[r] + kv[_KV_RB + i, r]
    for i in range(6):
        rp = kv[_KV_RP + i]
        for r in range(3):
            pos[i, r] = r_vp[r] + rp[r]
        ji = jv[i]
        _setc(ji, 0, 1.0, 0.0, 0.0)
        _setc(ji, 1, 0.0, 1.0, 0.0)
        _setc(ji, 2, -pos[i, 1], pos[i, 0], 0.0)
        _setv(ji, 3, e_zp)
        _setc(ji, 4, 0.0, -pos[i, 2], pos[i, 1])
        _setc(jw[i], 2, 0.0, 0.0, 1.0)
        _setc(jw[i], 4, 1.0, 0.0, 0.0)
    # pitch theta: rear body and everything on the steering head
    for i in (0, 1, 2, 5):
        _jcross(jv[i], 5, e_th, kv[_KV_RP + i])
        _setv(jw[i], 5, e_th)
    # steer delta and front travel lambda_f
    for i in (1, 2, 5):
        _jcross(jv[i], 6, e_d, kv[_KV_RB + i])
        _setv(jw[i], 6, e_d)
    for i in (2, 5):
        _setv(jv[i], 7, e_d)
    # swing arm mu (the rear wheel's angular velocity excludes mu_dot: zeta_r is absolute)
    for i in (3, 4):
        _jcross(jv[i], 8, e_th, kv[_KV_RP + i])
    _setv(jw[3], 8, e_th)
    _setv(jw[5], 9, e_zf)
    _setv(jw[4], 10, e_th)
    # tyre contact geometry (eqs. 49-52; thin disc on the flat road, k_T = e_z)
    for w in range(2):
        j = e_zf if w == 0 else e_th
        rho = p[MB.rho_f] if w == 0 else p[MB.rho_r]
        c = 5 if w == 0 else 4
        it0, it1, it2 = _cr(j[0], j[1], j[2], 0.0, 0.0, 1.0)
        n = math.sqrt(it0 * it0 + it1 * it1 + it2 * it2)
        it0, it1, it2 = it0 / n, it1 / n, it2 / n
        jt0, jt1, jt2 = _cr(0.0, 0.0, 1.0, it0, it1, it2)
        c0, c1, c2 = _cr(it0, it1, it2, j[0], j[1], j[2])
        cw = ctc[w]
        for r in range(3):
            cw[0, r] = j[r]
        cw[1, 0], cw[1, 1], cw[1, 2] = it0, it1, it2
        cw[2, 0], cw[2, 1], cw[2, 2] = jt0, jt1, jt2
        cw[3, 0], cw[3, 1], cw[3, 2] = -rho * c0, -rho * c1, -rho * c2
        for r in range(3):
            cw[4, r] = pos[c, r] + cw[3, r]
    # rear shock between S_l (swing arm) and S_u (rear body), eqs. (46)-(48)
    xu, zu = p[MB.x_Su], p[MB.z_Su]
    xl, zl = p[MB.x_Sl], p[MB.z_Sl]
    su0 = r_pt[0, 0] * xu + r_pt[0, 2] * zu
    su1 = r_pt[1, 0] * xu + r_pt[1, 2] * zu
    su2 = r_pt[2, 0] * xu + r_pt[2, 2] * zu
    sl0 = r_pm[0, 0] * xl + r_pm[0, 2] * zl
    sl1 = r_pm[1, 0] * xl + r_pm[1, 2] * zl
    sl2 = r_pm[2, 0] * xl + r_pm[2, 2] * zl
    d0, d1, d2 = su0 - sl0, su1 - sl1, su2 - sl2
    length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    e0, e1, e2 = d0 / length, d1 / length, d2 / length
    a0, a1, a2 = _cr(e_th[0], e_th[1], e_th[2], su0, su1, su2)
    b0, b1, b2 = _cr(e_th[0], e_th[1], e_th[2], sl0, sl1, sl2)
    sus[0] = length
    sus[1] = e0 * a0 + e1 * a1 + e2 * a2
    sus[2] = -(e0 * b0 + e1 * b1 + e2 * b2)


@njit
def kinematics(z, phi, th, de, lam, mu, p, jv, jw, rot, pos, ctc, sus):
    """
    Fill the body Jacobians and positions for the configuration ``(z, phi, th, de, lam, mu)``.

    :param p: packed parameters (:func:`pack`)
    :param jv: out, ``(6, 3, 11)`` linear-velocity Jacobians ``dv_oi/dvartheta`` (appendix 9)
    :param jw: out, ``(6, 3, 11)`` angular-velocity Jacobians ``domega_oi/dvartheta``
    :param rot: out, ``(6, 3, 3)`` body-frame orientations in R_v (for the inertias)
    :param pos: out, ``(6, 3)`` centres of mass ``r_vi`` [m]
    :param ctc: out, ``(2, 5, 3)`` per wheel (0 front, 1 rear): spin axis ``j_zeta``, ``i_T``,
        ``j_T``, ``r_Rc`` (centre to contact, eq. 52 corrected) and ``r_vc`` (eqs. 50-51)
    :param sus: out, ``(3,)`` rear shock length ``lambda_r`` and its rates per ``theta_dot``
        and ``mu_dot`` (eqs. 46-48)
    """
    jv[:] = 0.0
    jw[:] = 0.0
    _kin_core(z, phi, th, de, lam, mu, p, jv, jw, rot, pos, ctc, sus, np.zeros((_NKV, 3)),
              np.zeros((3, 3)))


@njit
def _mass(p, i):
    if i == 0:
        return p[MB.m_Gr]
    if i == 1:
        return p[MB.m_Gf]
    if i == 2:
        return p[MB.m_Gl]
    if i == 3:
        return p[MB.m_Gs]
    if i == 4:
        return p[MB.m_Rr]
    return p[MB.m_Rf]


@njit
def _world_inertia(p, i, r, iw):
    """Write ``R I R^T`` of body ``i`` (orientation ``r``) into ``iw``."""
    ixz = 0.0
    if i == 0:
        ixx, iyy, izz = p[MB.I_Gr_xx], p[MB.I_Gr_yy], p[MB.I_Gr_zz]
        ixz = p[MB.I_Gr_xz]
    elif i == 1:
        ixx, iyy, izz = p[MB.I_Gf_xx], p[MB.I_Gf_yy], p[MB.I_Gf_zz]
    elif i == 3:
        ixx, iyy, izz = p[MB.I_Gs_xx], p[MB.I_Gs_yy], p[MB.I_Gs_zz]
    elif i == 4:
        ixx, iyy, izz = p[MB.I_Rr_xx], p[MB.I_Rr_yy], p[MB.I_Rr_xx]
    elif i == 5:
        ixx, iyy, izz = p[MB.I_Rf_xx], p[MB.I_Rf_yy], p[MB.I_Rf_xx]
    else:
        ixx, iyy, izz = 0.0, 0.0, 0.0
    for a in range(3):
        b0 = r[a, 0] * ixx + r[a, 2] * ixz
        b1 = r[a, 1] * iyy
        b2 = r[a, 0] * ixz + r[a, 2] * izz
        for b in range(a, 3):
            s = b0 * r[b, 0] + b1 * r[b, 1] + b2 * r[b, 2]
            iw[a, b] = s
            iw[b, a] = s


@njit
def _add_body_mass(m, mi, ji, jwi, iw, aw):
    """Add ``mi Jv^T Jv + Jw^T iw Jw`` of one body to the upper triangle of ``m``."""
    for r in range(3):
        for k in range(_NQ):
            aw[r, k] = iw[r, 0] * jwi[0, k] + iw[r, 1] * jwi[1, k] + iw[r, 2] * jwi[2, k]
    for a in range(_NQ):
        va0, va1, va2 = mi * ji[0, a], mi * ji[1, a], mi * ji[2, a]
        wa0, wa1, wa2 = jwi[0, a], jwi[1, a], jwi[2, a]
        for b in range(a, _NQ):
            m[a, b] += (va0 * ji[0, b] + va1 * ji[1, b] + va2 * ji[2, b]
                        + wa0 * aw[0, b] + wa1 * aw[1, b] + wa2 * aw[2, b])


@njit
def _work():
    """Allocate the scratch arrays of :func:`_evaluate_ws` (zeroed: see :func:`_kin_core`)."""
    return (np.zeros((6, 3, _NQ)), np.zeros((6, 3, _NQ)), np.zeros((6, 3, 3)),
            np.zeros((6, 3)), np.zeros((2, 5, 3)), np.zeros(3), np.zeros((_NKV, 3)),
            np.zeros((3, 3)), np.zeros((_NQ, _NQ)), np.zeros(_NQ), np.zeros((3, _NQ)),
            np.zeros((6, 3)), np.zeros(_NQ))


@njit
def mass_matrix(x, p):
    """Return the 11x11 mass matrix (11) at state ``x``."""
    jv, jw, rot, pos, ctc, sus, kv, rte, m, q, aw, vw, acc = _work()
    _kin_core(x[3], x[4], x[5], x[6], x[7], x[8], p, jv, jw, rot, pos, ctc, sus, kv, rte)
    for i in range(6):
        _world_inertia(p, i, rot[i], rte)
        _add_body_mass(m, _mass(p, i), jv[i], jw[i], rte, aw)
    for a in range(_NQ):
        for b in range(a):
            m[a, b] = m[b, a]
    return m


@njit
def _cholesky_solve(m, f, out):
    """Solve ``m out = f`` in place of ``m``'s lower triangle (``m`` symmetric)."""
    n = f.shape[0]
    for j in range(n):
        s = m[j, j]
        for k in range(j):
            s -= m[j, k] * m[j, k]
        if s <= 0.0:
            s = 1e-300
        d = math.sqrt(s)
        m[j, j] = d
        for i in range(j + 1, n):
            s = m[i, j]
            for k in range(j):
                s -= m[i, k] * m[j, k]
            m[i, j] = s / d
    for i in range(n):
        s = f[i]
        for k in range(i):
            s -= m[i, k] * out[k]
        out[i] = s / m[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= m[k, i] * out[k]
        out[i] = s / m[i, i]


@njit
def _jt_add(q, jac, f0, f1, f2):
    for k in range(_NQ):
        q[k] += jac[0, k] * f0 + jac[1, k] * f1 + jac[2, k] * f2


@njit
def _jmul(jac, v):
    s0, s1, s2 = 0.0, 0.0, 0.0
    for k in range(_NQ):
        s0 += jac[0, k] * v[k]
        s1 += jac[1, k] * v[k]
        s2 += jac[2, k] * v[k]
    return s0, s1, s2


# ----------------------------------------------------------------------------- dynamics
@njit
def _evaluate_ws(x, u, p, cf, cr, dx, out, ws):
    """:func:`evaluate` on the preallocated scratch ``ws`` (:func:`_work`)."""
    jv, jw, rot, pos, ctc, sus, kv, rte, m, q, aw, vw, acc = ws
    vt = x[11:22]
    _kin_core(x[3], x[4], x[5], x[6], x[7], x[8], p, jv, jw, rot, pos, ctc, sus, kv, rte)
    # (dJ/dt) vartheta, analytically: the configuration moves the frames of R_v with the
    # angular velocities w_phi = phi_dot e_x (R_phi), w_pt = w_phi + theta_dot e_th (rear
    # body, steering head), w_d = w_pt + delta_dot e_d (fork); a vector fixed in a frame
    # changes as w x v, a body position as its configuration velocity J_v[:, 3:9] q_dot.
    psid, zd, phid, thd, ded = vt[2], vt[3], vt[4], vt[5], vt[6]
    e_zp = kv[_KV_EZP]
    e_th = kv[_KV_ETH]
    e_d = kv[_KV_ED]
    e_zf = kv[_KV_EZF]
    r_pb = kv[_KV_RPB]
    hz = x[3] + p[MB.h_p]
    ezp_d1, ezp_d2 = -phid * e_zp[2], phid * e_zp[1]
    eth_d1, eth_d2 = -phid * e_th[2], phid * e_th[1]
    wp0, wp1, wp2 = phid + thd * e_th[0], thd * e_th[1], thd * e_th[2]
    ed_d0, ed_d1, ed_d2 = _cr(wp0, wp1, wp2, e_d[0], e_d[1], e_d[2])
    wd0, wd1, wd2 = wp0 + ded * e_d[0], wp1 + ded * e_d[1], wp2 + ded * e_d[2]
    ezf_d0, ezf_d1, ezf_d2 = _cr(wd0, wd1, wd2, e_zf[0], e_zf[1], e_zf[2])
    rvp_d0 = zd * e_zp[0]
    rvp_d1 = zd * e_zp[1] + hz * ezp_d1
    rvp_d2 = zd * e_zp[2] + hz * ezp_d2
    rpb_d0, rpb_d1, rpb_d2 = _cr(wp0, wp1, wp2, r_pb[0], r_pb[1], r_pb[2])
    g = p[MB.g]
    for a in range(_NQ):
        q[a] = 0.0
        for b in range(a, _NQ):
            m[a, b] = 0.0
    for i in range(6):
        ji = jv[i]
        jwi = jw[i]
        mi = _mass(p, i)
        v0, v1, v2 = _jmul(ji, vt)
        w0, w1, w2 = _jmul(jwi, vt)
        vw[i, 0], vw[i, 1], vw[i, 2] = w0, w1, w2
        pd0, pd1, pd2 = 0.0, 0.0, 0.0
        for k in range(3, 9):
            pd0 += ji[0, k] * vt[k]
            pd1 += ji[1, k] * vt[k]
            pd2 += ji[2, k] * vt[k]
        # columns psi_dot (e_z x r), z_dot (e_zp), phi_dot (e_x x r)
        a0 = -psid * pd1
        a1 = psid * pd0 + zd * ezp_d1 - phid * pd2
        a2 = zd * ezp_d2 + phid * pd1
        b0, b1, b2 = 0.0, 0.0, 0.0
        rp = kv[_KV_RP + i]
        rpd0, rpd1, rpd2 = pd0 - rvp_d0, pd1 - rvp_d1, pd2 - rvp_d2
        if i != 3 and i != 4:
            # pitch column e_th x r_p (and e_th): theta_dot
            c0, c1, c2 = _cr(0.0, eth_d1, eth_d2, rp[0], rp[1], rp[2])
            d0, d1, d2 = _cr(e_th[0], e_th[1], e_th[2], rpd0, rpd1, rpd2)
            a0 += thd * (c0 + d0)
            a1 += thd * (c1 + d1)
            a2 += thd * (c2 + d2)
            b1 += thd * eth_d1
            b2 += thd * eth_d2
        else:
            # swing-arm column e_th x r_p: mu_dot
            c0, c1, c2 = _cr(0.0, eth_d1, eth_d2, rp[0], rp[1], rp[2])
            d0, d1, d2 = _cr(e_th[0], e_th[1], e_th[2], rpd0, rpd1, rpd2)
            a0 += vt[8] * (c0 + d0)
            a1 += vt[8] * (c1 + d1)
            a2 += vt[8] * (c2 + d2)
            # angular: mu_dot e_th (swing arm) or zeta_r_dot e_th (rear wheel)
            sw = vt[8] if i == 3 else vt[10]
            b1 += sw * eth_d1
            b2 += sw * eth_d2
        if i == 1 or i == 2 or i == 5:
            # steer column e_d x r_b (and e_d): delta_dot
            rb = kv[_KV_RB + i]
            c0, c1, c2 = _cr(ed_d0, ed_d1, ed_d2, rb[0], rb[1], rb[2])
            d0, d1, d2 = _cr(e_d[0], e_d[1], e_d[2], rpd0 - rpb_d0, rpd1 - rpb_d1,
                             rpd2 - rpb_d2)
            a0 += ded * (c0 + d0)
            a1 += ded * (c1 + d1)
            a2 += ded * (c2 + d2)
            b0 += ded * ed_d0
            b1 += ded * ed_d1
            b2 += ded * ed_d2
        if i == 2 or i == 5:
            # travel column e_d: lam_f_dot
            a0 += vt[7] * ed_d0
            a1 += vt[7] * ed_d1
            a2 += vt[7] * ed_d2
        if i == 5:
            # front spin column e_zf: zeta_f_dot
            b0 += vt[9] * ezf_d0
            b1 += vt[9] * ezf_d1
            b2 += vt[9] * ezf_d2
        # R_v turns with psi_dot: + psi_dot e_z x (v, w)
        a0 -= psid * v1
        a1 += psid * v0
        b0 -= psid * w1
        b1 += psid * w0
        _world_inertia(p, i, rot[i], rte)
        h0 = rte[0, 0] * w0 + rte[0, 1] * w1 + rte[0, 2] * w2
        h1 = rte[1, 0] * w0 + rte[1, 1] * w1 + rte[1, 2] * w2
        h2 = rte[2, 0] * w0 + rte[2, 1] * w1 + rte[2, 2] * w2
        g0, g1, g2 = _cr(w0, w1, w2, h0, h1, h2)
        t0 = rte[0, 0] * b0 + rte[0, 1] * b1 + rte[0, 2] * b2 + g0
        t1 = rte[1, 0] * b0 + rte[1, 1] * b1 + rte[1, 2] * b2 + g1
        t2 = rte[2, 0] * b0 + rte[2, 1] * b1 + rte[2, 2] * b2 + g2
        _jt_add(q, ji, -mi * a0, -mi * a1, -mi * a2 - mi * g)
        _jt_add(q, jwi, -t0, -t1, -t2)
        _add_body_mass(m, mi, ji, jwi, rte, aw)
    for a in range(_NQ):
        for b in range(a):
            m[a, b] = m[b, a]
    # rider torque and steering damper (43)
    q[6] += u[0] - p[MB.C_delta] * vt[6]
    # drive (reacted by the rear body) and brakes (44, corrected: docs/errata.md)
    wb = p[MB.omega_brake]
    tb_f = -abs(u[2]) * math.tanh(vt[9] / wb)
    tb_r = -abs(u[3]) * math.tanh((vt[10] - vt[8]) / wb)
    q[9] += tb_f
    q[10] += u[1] + tb_r
    q[8] -= tb_r
    q[5] -= u[1]
    # front suspension (45): lam_f > 0 compresses
    q[7] += -(p[MB.F0_f] + p[MB.k_f] * x[7]) - p[MB.c_f] * vt[7]
    # rear shock (46)-(48), along S_l -> S_u; positive force extends
    comp = p[len(p) - _NEXTRA + 3] - sus[0]
    lam_r_dot = sus[1] * vt[5] + sus[2] * vt[8]
    f_sh = (p[len(p) - _NEXTRA + 1] + p[len(p) - _NEXTRA] * comp
            - p[len(p) - _NEXTRA + 2] * lam_r_dot)
    q[5] += sus[1] * f_sh
    q[8] += sus[2] * f_sh
    out[OUT.lam_r] = comp
    out[OUT.F_shock] = f_sh
    # tyres (49)-(55)
    for wi in range(2):
        body = 5 if wi == 0 else 4
        j = ctc[wi, 0]
        it = ctc[wi, 1]
        jt = ctc[wi, 2]
        r_rc = ctc[wi, 3]
        rho = p[MB.rho_f] if wi == 0 else p[MB.rho_r]
        kz = p[MB.k_zf] if wi == 0 else p[MB.k_zr]
        cz = p[MB.c_zf] if wi == 0 else p[MB.c_zr]
        sx = p[MB.sigma_xf] if wi == 0 else p[MB.sigma_xr]
        sy = p[MB.sigma_yf] if wi == 0 else p[MB.sigma_yr]
        coeffs = cf if wi == 0 else cr
        # contact-point Jacobian J_v + J_w x r_Rc, kept in ``aw``
        jb = jv[body]
        jwb = jw[body]
        for k in range(_NQ):
            c0, c1, c2 = _cr(jwb[0, k], jwb[1, k], jwb[2, k], r_rc[0], r_rc[1], r_rc[2])
            aw[0, k] = jb[0, k] + c0
            aw[1, k] = jb[1, k] + c1
            aw[2, k] = jb[2, k] + c2
        vc0, vc1, vc2 = _jmul(aw, vt)
        omega = j[0] * vw[body, 0] + j[1] * vw[body, 1] + j[2] * vw[body, 2]
        v_sx = it[0] * vc0 + it[1] * vc1 + it[2] * vc2
        v_cx = v_sx + rho * omega
        v_cy = jt[0] * vc0 + jt[1] * vc1 + jt[2] * vc2
        pen = -ctc[wi, 4, 2]
        fz = 0.0
        if pen > 0.0:
            fz = max(kz * pen - cz * vc2, 0.0)
        sg = max(-1.0, min(1.0, j[2]))
        gam = math.asin(sg)
        kap = x[22 + wi]
        ta = x[24 + wi]
        alpha = math.atan(ta)
        fx, fy, mz = 0.0, 0.0, 0.0
        if p[MB.friction] > 0.0:
            fx, fy, mz = mf_forces(kap, alpha, gam, fz, coeffs)
            fx *= p[MB.friction]
            fy *= p[MB.friction]
            mz *= p[MB.friction]
        _jt_add(q, aw, fx * it[0] + fy * jt[0], fx * it[1] + fy * jt[1],
                fx * it[2] + fy * jt[2] + fz)
        _jt_add(q, jwb, 0.0, 0.0, mz)
        dk, dta = slip_rates(kap, ta, v_cx, v_sx, v_cy, rho * abs(omega), sx, sy, p[MB.v_low])
        dx[22 + wi] = dk
        dx[24 + wi] = dta
        out[OUT.Fz_f + wi] = fz
        out[OUT.Fx_f + wi] = fx
        out[OUT.Fy_f + wi] = fy
        out[OUT.Mz_f + wi] = mz
        out[OUT.alpha_f + wi] = alpha
        out[OUT.gamma_f + wi] = gam
        out[OUT.pen_f + wi] = pen
        out[OUT.x_cf + wi] = ctc[wi, 4, 0]
    _cholesky_solve(m, q, acc)
    cpsi, spsi = math.cos(x[2]), math.sin(x[2])
    dx[0] = cpsi * vt[0] - spsi * vt[1]
    dx[1] = spsi * vt[0] + cpsi * vt[1]
    for k in range(2, _NQ):
        dx[k] = vt[k]
    for k in range(_NQ):
        dx[11 + k] = acc[k]


@njit
def evaluate(x, u, p, cf, cr, dx, out):
    """
    Fill ``dx = f(x, u)`` and the outputs ``out`` (:data:`OUTPUT_NAMES`).

    :param x: state (:data:`STATE_NAMES`)
    :param u: ``[tau_r, tau_D, tau_Bf, tau_Br]`` [N m]
    :param p: packed parameters (:func:`pack`)
    :param cf: packed front-tyre MF-MC coefficients
    :param cr: packed rear-tyre MF-MC coefficients
    """
    _evaluate_ws(x, u, p, cf, cr, dx, out, _work())


@njit
def rhs(t, x, u, p, cf, cr):
    """Return ``dx/dt = f(t, x, u, p)`` (time-invariant; ``t`` kept for the protocol)."""
    dx = np.empty(NX)
    out = np.empty(_NO)
    evaluate(x, u, p, cf, cr, dx, out)
    return dx


@njit
def rk4_integrate(x, u, p, cf, cr, dt, n):
    """
    Advance ``x`` by ``n`` RK4 steps of ``dt`` with ``u`` held.

    Returns ``(x_new, steps_done, status)``: status 0 ok, 1 fallen (``|phi|`` over the roll
    limit), 2 non-finite (``x_new`` is then the last finite state).
    """
    k1 = np.empty(NX)
    k2 = np.empty(NX)
    k3 = np.empty(NX)
    k4 = np.empty(NX)
    out = np.empty(_NO)
    xt = np.empty(NX)
    xc = x.copy()
    ws = _work()
    lim = p[MB.roll_limit]
    for i in range(n):
        _evaluate_ws(xc, u, p, cf, cr, k1, out, ws)
        for j in range(NX):
            xt[j] = xc[j] + 0.5 * dt * k1[j]
        _evaluate_ws(xt, u, p, cf, cr, k2, out, ws)
        for j in range(NX):
            xt[j] = xc[j] + 0.5 * dt * k2[j]
        _evaluate_ws(xt, u, p, cf, cr, k3, out, ws)
        for j in range(NX):
            xt[j] = xc[j] + dt * k3[j]
        _evaluate_ws(xt, u, p, cf, cr, k4, out, ws)
        ok = True
        for j in range(NX):
            xt[j] = xc[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            if not math.isfinite(xt[j]):
                ok = False
        if not ok:
            return xc, i, 2
        for j in range(NX):
            xc[j] = xt[j]
        if abs(xc[4]) > lim:
            return xc, i + 1, 1
    return xc, n, 0


@njit
def energy(x, p):
    """
    Return ``(T, V)``: kinetic energy 1/2 vartheta^T M vartheta and potential energy [J].

    ``V`` is gravity, the front spring ``F0 lam + k lam^2 / 2``, the rear shock and the tyre
    radial springs (conservative parts only; dampers, brakes and tyre friction are not).
    """
    m = mass_matrix(x, p)
    vt = x[11:22]
    t = 0.5 * np.dot(vt, np.dot(m, vt))
    jv = np.zeros((6, 3, _NQ))
    jw = np.zeros((6, 3, _NQ))
    rot = np.zeros((6, 3, 3))
    pos = np.zeros((6, 3))
    ctc = np.zeros((2, 5, 3))
    sus = np.zeros(3)
    kinematics(x[3], x[4], x[5], x[6], x[7], x[8], p, jv, jw, rot, pos, ctc, sus)
    v = 0.0
    for i in range(6):
        v += _mass(p, i) * p[MB.g] * pos[i, 2]
    v += p[MB.F0_f] * x[7] + 0.5 * p[MB.k_f] * x[7] ** 2
    comp = p[len(p) - _NEXTRA + 3] - sus[0]
    v += p[len(p) - _NEXTRA + 1] * comp + 0.5 * p[len(p) - _NEXTRA] * comp ** 2
    for wi in range(2):
        pen = -ctc[wi, 4, 2]
        if pen > 0.0:
            kz = p[MB.k_zf] if wi == 0 else p[MB.k_zr]
            v += 0.5 * kz * pen * pen
    return t, v


# ----------------------------------------------------------------------------- Python side
def _shock_geometry(params: MultibodyParams):
    base = params.to_array()
    p = np.concatenate([base, np.zeros(_NEXTRA)])
    jv = np.zeros((6, 3, _NQ))
    jw = np.zeros((6, 3, _NQ))
    rot = np.zeros((6, 3, 3))
    pos = np.zeros((6, 3))
    ctc = np.zeros((2, 5, 3))
    sus = np.zeros(3)
    kinematics(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, p, jv, jw, rot, pos, ctc, sus)
    # wheel-centre vertical rate per mu_dot at zero travel: jv[Rr, z, mu]
    dz_dmu = jv[4, 2, 8]
    return sus[0], sus[2], dz_dmu


def rear_motion_ratio(params: MultibodyParams) -> float:
    """Return ``|d lambda_r / d z_wheel|`` at zero travel (shock per wheel travel) [1]."""
    _, dl_dmu, dz_dmu = _shock_geometry(params)
    return abs(dl_dmu / dz_dmu)


def pack(params: MultibodyParams, front: MFMCTyre, rear: MFMCTyre):
    """
    Return ``(p, cf, cr)`` float64 vectors for the jitted functions.

    ``p`` is :meth:`MultibodyParams.to_array` followed by the rear shock stiffness, preload
    and damping along the shock (wheel-referred values over the motion ratio) and the shock
    length at zero travel.
    """
    length0, _, _ = _shock_geometry(params)
    mr = rear_motion_ratio(params)
    extra = np.array([params.k_r / mr ** 2, params.F0_r / mr, params.c_r / mr ** 2, length0])
    return np.concatenate([params.to_array(), extra]), front.to_array(), rear.to_array()


def body_masses(params: MultibodyParams) -> np.ndarray:
    """Return the six masses in :data:`BODY` order [kg]."""
    return np.array([params.m_Gr, params.m_Gf, params.m_Gl, params.m_Gs, params.m_Rr,
                     params.m_Rf])


def initial_state(v0: float = 0.0, **kw) -> np.ndarray:
    """
    Return a state rolling straight at ``v0`` [m/s] with free-rolling wheels.

    Keyword arguments set any state by name (e.g. ``z=0.01``); wheel spins follow ``v0``
    unless given (the radii are those of the default set).
    """
    x = np.zeros(NX)
    x[S.v_x] = v0
    defaults = MultibodyParams()
    x[S.zeta_f_dot] = v0 / defaults.rho_f
    x[S.zeta_r_dot] = v0 / defaults.rho_r
    for k, val in kw.items():
        x[S[k]] = val
    return x


class MultibodyPlant:
    """Stateful wrapper: holds ``x``, steps with RK4, exposes outputs (no ROS)."""

    def __init__(self, params: MultibodyParams, front: MFMCTyre, rear: MFMCTyre,
                 x0: np.ndarray = None):
        """Pack the parameters and set the initial state (default: at rest)."""
        self.params = params
        self.p, self.cf, self.cr = pack(params, front, rear)
        self.reset(initial_state() if x0 is None else x0)

    def reset(self, x0: np.ndarray, t: float = 0.0) -> None:
        """Set the state and time."""
        x0 = np.asarray(x0, dtype=np.float64)
        if x0.shape != (NX,) or not np.all(np.isfinite(x0)):
            raise ValueError(f'initial state must be {NX} finite values')
        self.x = x0.copy()
        self._t = float(t)
        self.status = 0

    def step(self, u, duration: float) -> int:
        """Integrate ``duration`` [s] with input ``u`` held; return the status (0 ok)."""
        n = max(1, int(round(duration / self.params.dt)))
        u = np.asarray(u, dtype=np.float64)
        self.x, done, self.status = rk4_integrate(self.x, u, self.p, self.cf, self.cr,
                                                  self.params.dt, n)
        self._t += done * self.params.dt
        return self.status

    @property
    def t(self) -> float:
        """Simulated time [s]."""
        return self._t

    def outputs(self, u=(0.0, 0.0, 0.0, 0.0)) -> dict:
        """Return the named outputs and state derivative at the current state."""
        dx = np.empty(NX)
        out = np.empty(_NO)
        evaluate(self.x, np.asarray(u, dtype=np.float64), self.p, self.cf, self.cr, dx, out)
        res = {n: float(out[i]) for i, n in enumerate(OUTPUT_NAMES)}
        res['dx'] = dx
        return res
