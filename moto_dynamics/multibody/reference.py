"""
Reference implementation of the multibody right-hand side: straightforward, interpreted numpy.

This is the original, readable formulation of :mod:`moto_dynamics.multibody.model` kept as the
baseline of ``bench/bench_multibody.py`` and as an independent check of the compiled code
(``test/test_multibody_fast.py``): one small array per vector operation, the body Jacobians
rebuilt three times per call, and ``(dJ/dt) vartheta`` as a central difference of the
Jacobians along the configuration velocity (step ``1e-6 / max(1, |q_dot|)``). Nothing here is
compiled; the tyre functions run as their plain-Python originals. Same signatures as the
compiled :func:`moto_dynamics.multibody.model.kinematics`,
:func:`~moto_dynamics.multibody.model.mass_matrix`
and :func:`~moto_dynamics.multibody.model.evaluate`.
"""

import math

import numpy as np

from .magic_formula import mf_native, slip_rates
from .model import _NEXTRA, _NQ, NX, OUT, OUTPUT_NAMES
from .params import MB

__all__ = ['kinematics', 'mass_matrix', 'evaluate', 'rhs']

_mf_native = getattr(mf_native, 'py_func', mf_native)
_slip_rates = getattr(slip_rates, 'py_func', slip_rates)


def _mf_forces(kappa, alpha, gamma, fz, c):
    f_x, f_y, m_z = _mf_native(kappa, alpha, -gamma, fz, c)
    return f_x, f_y, -m_z


# ----------------------------------------------------------------------------- small algebra
def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _mm(a, b):
    out = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]
    return out


def _mv(a, x0, x1, x2):
    return np.array([a[0, 0] * x0 + a[0, 1] * x1 + a[0, 2] * x2,
                     a[1, 0] * x0 + a[1, 1] * x1 + a[1, 2] * x2,
                     a[2, 0] * x0 + a[2, 1] * x1 + a[2, 2] * x2])


def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _mvec(a, v):
    return _mv(a, v[0], v[1], v[2])


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _set(jac, k, v):
    jac[0, k] = v[0]
    jac[1, k] = v[1]
    jac[2, k] = v[2]


# ----------------------------------------------------------------------------- kinematics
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
    e_x = np.array([1.0, 0.0, 0.0])
    e_y = np.array([0.0, 1.0, 0.0])
    e_z = np.array([0.0, 0.0, 1.0])
    r_phi = _rx(phi)
    r_pt = _mm(r_phi, _ry(th))
    r_pte = _mm(r_phi, _ry(th + p[MB.eps]))
    r_d = _mm(r_pte, _rz(de))
    r_pm = _mm(r_phi, _ry(mu))
    e_zp = _mv(r_phi, 0.0, 0.0, 1.0)
    e_th = _mv(r_phi, 0.0, 1.0, 0.0)
    e_d = _mv(r_pte, 0.0, 0.0, 1.0)
    e_zf = _mv(r_d, 0.0, 1.0, 0.0)
    r_vp = _mv(r_phi, 0.0, 0.0, z + p[MB.h_p])
    r_pb = _mv(r_pte, p[MB.l_PB], 0.0, 0.0)
    # relative positions: from P (rear-attached), from B (front-attached)
    r_p = np.zeros((6, 3))
    r_b = np.zeros((6, 3))
    r_p[0] = _mv(r_pt, p[MB.x_Gr], 0.0, p[MB.z_Gr])
    r_b[1] = _mv(r_d, p[MB.x_Gf], 0.0, p[MB.z_Gf])
    r_b[2] = _mv(r_d, p[MB.x_Gl], 0.0, lam + p[MB.z_Gl])
    r_p[3] = _mv(r_pm, p[MB.x_Gs], 0.0, p[MB.z_Gs])
    r_p[4] = _mv(r_pm, p[MB.x_Rr], 0.0, p[MB.z_Rr])
    r_b[5] = _mv(r_d, p[MB.x_Rf], 0.0, lam + p[MB.z_Rf])
    for i in (1, 2, 5):
        r_p[i] = r_pb + r_b[i]
    for i in range(6):
        pos[i] = r_vp + r_p[i]
        for a in range(3):
            for k in range(_NQ):
                jv[i, a, k] = 0.0
                jw[i, a, k] = 0.0
        _set(jv[i], 0, e_x)
        _set(jv[i], 1, e_y)
        _set(jv[i], 2, _cross(e_z, pos[i]))
        _set(jv[i], 3, e_zp)
        _set(jv[i], 4, _cross(e_x, pos[i]))
        _set(jw[i], 2, e_z)
        _set(jw[i], 4, e_x)
    # pitch theta: rear body and everything on the steering head
    for i in (0, 1, 2, 5):
        _set(jv[i], 5, _cross(e_th, r_p[i]))
        _set(jw[i], 5, e_th)
    # steer delta and front travel lambda_f
    for i in (1, 2, 5):
        _set(jv[i], 6, _cross(e_d, r_b[i]))
        _set(jw[i], 6, e_d)
    for i in (2, 5):
        _set(jv[i], 7, e_d)
    # swing arm mu (the rear wheel's angular velocity excludes mu_dot: zeta_r is absolute)
    for i in (3, 4):
        _set(jv[i], 8, _cross(e_th, r_p[i]))
    _set(jw[3], 8, e_th)
    _set(jw[5], 9, e_zf)
    _set(jw[4], 10, e_th)
    rot[0] = r_pt
    rot[1] = r_d
    rot[2] = r_d
    rot[3] = r_pm
    rot[4] = r_phi
    rot[5] = r_d
    # tyre contact geometry (eqs. 49-52; thin disc on the flat road, k_T = e_z)
    for w in range(2):
        j = e_zf if w == 0 else e_th
        rho = p[MB.rho_f] if w == 0 else p[MB.rho_r]
        c = 5 if w == 0 else 4
        it = _cross(j, e_z)
        n = math.sqrt(_dot(it, it))
        it = it / n
        jt = _cross(e_z, it)
        r_rc = -rho * _cross(it, j)
        ctc[w, 0] = j
        ctc[w, 1] = it
        ctc[w, 2] = jt
        ctc[w, 3] = r_rc
        ctc[w, 4] = pos[c] + r_rc
    # rear shock between S_l (swing arm) and S_u (rear body), eqs. (46)-(48)
    r_su = _mv(r_pt, p[MB.x_Su], 0.0, p[MB.z_Su])
    r_sl = _mv(r_pm, p[MB.x_Sl], 0.0, p[MB.z_Sl])
    d = r_su - r_sl
    length = math.sqrt(_dot(d, d))
    e = d / length
    sus[0] = length
    sus[1] = _dot(e, _cross(e_th, r_su))
    sus[2] = -_dot(e, _cross(e_th, r_sl))


def _inertia(p, i):
    b = np.zeros((3, 3))
    if i == 0:
        b[0, 0], b[1, 1], b[2, 2] = p[MB.I_Gr_xx], p[MB.I_Gr_yy], p[MB.I_Gr_zz]
        b[0, 2] = p[MB.I_Gr_xz]
        b[2, 0] = p[MB.I_Gr_xz]
    elif i == 1:
        b[0, 0], b[1, 1], b[2, 2] = p[MB.I_Gf_xx], p[MB.I_Gf_yy], p[MB.I_Gf_zz]
    elif i == 3:
        b[0, 0], b[1, 1], b[2, 2] = p[MB.I_Gs_xx], p[MB.I_Gs_yy], p[MB.I_Gs_zz]
    elif i == 4:
        b[0, 0], b[1, 1], b[2, 2] = p[MB.I_Rr_xx], p[MB.I_Rr_yy], p[MB.I_Rr_xx]
    elif i == 5:
        b[0, 0], b[1, 1], b[2, 2] = p[MB.I_Rf_xx], p[MB.I_Rf_yy], p[MB.I_Rf_xx]
    return b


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


def _world_inertia(p, i, rot):
    return _mm(_mm(rot, _inertia(p, i)), rot.T.copy())


def mass_matrix(x, p):
    """Return the 11x11 mass matrix (11) at state ``x``."""
    jv = np.zeros((6, 3, _NQ))
    jw = np.zeros((6, 3, _NQ))
    rot = np.zeros((6, 3, 3))
    pos = np.zeros((6, 3))
    ctc = np.zeros((2, 5, 3))
    sus = np.zeros(3)
    kinematics(x[3], x[4], x[5], x[6], x[7], x[8], p, jv, jw, rot, pos, ctc, sus)
    m = np.zeros((_NQ, _NQ))
    for i in range(6):
        mi = _mass(p, i)
        iw = _world_inertia(p, i, rot[i])
        for a in range(_NQ):
            for b in range(a, _NQ):
                s = 0.0
                for r in range(3):
                    s += mi * jv[i, r, a] * jv[i, r, b]
                    for t in range(3):
                        s += jw[i, r, a] * iw[r, t] * jw[i, t, b]
                m[a, b] += s
    for a in range(_NQ):
        for b in range(a):
            m[a, b] = m[b, a]
    return m


def _cholesky_solve(m, f):
    n = f.shape[0]
    low = np.zeros((n, n))
    for j in range(n):
        s = m[j, j]
        for k in range(j):
            s -= low[j, k] * low[j, k]
        if s <= 0.0:
            s = 1e-300
        low[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            s = m[i, j]
            for k in range(j):
                s -= low[i, k] * low[j, k]
            low[i, j] = s / low[j, j]
    y = np.zeros(n)
    for i in range(n):
        s = f[i]
        for k in range(i):
            s -= low[i, k] * y[k]
        y[i] = s / low[i, i]
    xs = np.zeros(n)
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= low[k, i] * xs[k]
        xs[i] = s / low[i, i]
    return xs


def _jt_add(q, jac, f):
    for k in range(_NQ):
        q[k] += jac[0, k] * f[0] + jac[1, k] * f[1] + jac[2, k] * f[2]


def _jmul(jac, v):
    out = np.zeros(3)
    for r in range(3):
        s = 0.0
        for k in range(_NQ):
            s += jac[r, k] * v[k]
        out[r] = s
    return out


# ----------------------------------------------------------------------------- dynamics
def evaluate(x, u, p, cf, cr, dx, out):
    """
    Fill ``dx = f(x, u)`` and the outputs ``out`` (:data:`OUTPUT_NAMES`).

    :param x: state (:data:`STATE_NAMES`)
    :param u: ``[tau_r, tau_D, tau_Bf, tau_Br]`` [N m]
    :param p: packed parameters (:func:`pack`)
    :param cf: packed front-tyre MF-MC coefficients
    :param cr: packed rear-tyre MF-MC coefficients
    """
    jv = np.zeros((6, 3, _NQ))
    jw = np.zeros((6, 3, _NQ))
    rot = np.zeros((6, 3, 3))
    pos = np.zeros((6, 3))
    ctc = np.zeros((2, 5, 3))
    sus = np.zeros(3)
    vt = x[11:22]
    kinematics(x[3], x[4], x[5], x[6], x[7], x[8], p, jv, jw, rot, pos, ctc, sus)
    # configuration rates of (z, phi, theta, delta, lam_f, mu) are vartheta[3:9]
    qd = vt[3:9]
    scale = 1.0
    for k in range(6):
        scale = max(scale, abs(qd[k]))
    h = 1e-6 / scale
    jvp = np.zeros((6, 3, _NQ))
    jwp = np.zeros((6, 3, _NQ))
    jvm = np.zeros((6, 3, _NQ))
    jwm = np.zeros((6, 3, _NQ))
    rot2 = np.zeros((6, 3, 3))
    pos2 = np.zeros((6, 3))
    ctc2 = np.zeros((2, 5, 3))
    sus2 = np.zeros(3)
    kinematics(x[3] + h * qd[0], x[4] + h * qd[1], x[5] + h * qd[2], x[6] + h * qd[3],
               x[7] + h * qd[4], x[8] + h * qd[5], p, jvp, jwp, rot2, pos2, ctc2, sus2)
    kinematics(x[3] - h * qd[0], x[4] - h * qd[1], x[5] - h * qd[2], x[6] - h * qd[3],
               x[7] - h * qd[4], x[8] - h * qd[5], p, jvm, jwm, rot2, pos2, ctc2, sus2)
    psid = vt[2]
    e_z = np.array([0.0, 0.0, 1.0])
    m = np.zeros((_NQ, _NQ))
    q = np.zeros(_NQ)
    g = p[MB.g]
    for i in range(6):
        mi = _mass(p, i)
        iw = _world_inertia(p, i, rot[i])
        v = _jmul(jv[i], vt)
        w = _jmul(jw[i], vt)
        a_r = (_jmul(jvp[i], vt) - _jmul(jvm[i], vt)) / (2.0 * h) + psid * _cross(e_z, v)
        e_r = (_jmul(jwp[i], vt) - _jmul(jwm[i], vt)) / (2.0 * h) + psid * _cross(e_z, w)
        iwv = _mvec(iw, w)
        _jt_add(q, jv[i], -mi * a_r)
        _jt_add(q, jw[i], -(_mvec(iw, e_r) + _cross(w, iwv)))
        _jt_add(q, jv[i], np.array([0.0, 0.0, -mi * g]))
        for a in range(_NQ):
            for b in range(a, _NQ):
                s = 0.0
                for r in range(3):
                    s += mi * jv[i, r, a] * jv[i, r, b]
                    for t in range(3):
                        s += jw[i, r, a] * iw[r, t] * jw[i, t, b]
                m[a, b] += s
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
        jvc = jv[body].copy()
        for k in range(_NQ):
            col = _cross(jw[body, :, k].copy(), r_rc)
            jvc[0, k] += col[0]
            jvc[1, k] += col[1]
            jvc[2, k] += col[2]
        vc = _jmul(jvc, vt)
        omega = _dot(j, _jmul(jw[body], vt))
        v_sx = _dot(it, vc)
        v_cx = v_sx + rho * omega
        v_cy = _dot(jt, vc)
        pen = -ctc[wi, 4, 2]
        fz = 0.0
        if pen > 0.0:
            fz = max(kz * pen - cz * vc[2], 0.0)
        sg = max(-1.0, min(1.0, j[2]))
        gam = math.asin(sg)
        kap = x[22 + wi]
        ta = x[24 + wi]
        alpha = math.atan(ta)
        fx, fy, mz = 0.0, 0.0, 0.0
        if p[MB.friction] > 0.0:
            fx, fy, mz = _mf_forces(kap, alpha, gam, fz, coeffs)
            fx *= p[MB.friction]
            fy *= p[MB.friction]
            mz *= p[MB.friction]
        force = fx * it + fy * jt + fz * e_z
        _jt_add(q, jvc, force)
        _jt_add(q, jw[body], mz * e_z)
        dk, dta = _slip_rates(kap, ta, v_cx, v_sx, v_cy, rho * abs(omega), sx, sy, p[MB.v_low])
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
    acc = _cholesky_solve(m, q)
    cpsi, spsi = math.cos(x[2]), math.sin(x[2])
    dx[0] = cpsi * vt[0] - spsi * vt[1]
    dx[1] = spsi * vt[0] + cpsi * vt[1]
    for k in range(2, _NQ):
        dx[k] = vt[k]
    for k in range(_NQ):
        dx[11 + k] = acc[k]


def rhs(t, x, u, p, cf, cr):
    """Return ``dx/dt = f(t, x, u, p)`` (time-invariant; ``t`` kept for the protocol)."""
    dx = np.empty(NX)
    out = np.empty(len(OUTPUT_NAMES))
    evaluate(x, u, p, cf, cr, dx, out)
    return dx
