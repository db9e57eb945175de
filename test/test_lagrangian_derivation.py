"""
Derive the Yi and Zhang equations of motion with sympy and check the plant against them.

The derivation here is independent of :mod:`moto_dynamics.lagrangian.model`: it starts from the
position of the mass centre G in world coordinates as a function of (X, Y, psi, phi, sigma),
forms T and V, and applies the Lagrange-d'Alembert principle with virtual displacements that
respect the yaw constraint psi_dot = sigma v_rx / l (eq. 5):

- delta_x: C2 moves along i and the frame yaws by delta_psi = sigma delta_x / l,
- delta_y: C2 moves along j, delta_psi = 0,
- delta_phi: roll only.

Generalised forces come from the virtual work of the contact forces at C2 and C1 = C2 + l i.
Then X_dot, Y_dot, psi_dot and their derivatives are replaced by the quasi-velocities
(v_rx, v_ry) to give ``M q_ddot = K_m + B_m [omega_sigma, F_fx, F_fy, F_rx, F_ry]``.

The errata tests compare the printed (11), (13), (16)-(20), (22), K_m, B_m and Appendix B with
the derivation. Each asserts the exact symbolic difference; docs/errata.md lists them.
"""

import functools
import itertools
import math
from types import SimpleNamespace

from moto_dynamics.lagrangian.model import eom_matrices, evaluate, OUT, point_acceleration, S
from moto_dynamics.params import LagrangianParams
import numpy as np
import pytest
import sympy as sp

# --------------------------------------------------------------------------------------------
# symbols
# --------------------------------------------------------------------------------------------
m, b, l, h, g, l_t, xi, I_x, J_s, C_d, r_w = sp.symbols(
    'm b l h g l_t xi I_x J_s C_d r', positive=True)
X, Y, psi, phi, sig = sp.symbols('X Y psi phi sigma', real=True)
Xd, Yd, psid, phid, sigd = sp.symbols('Xd Yd psid phid sigd', real=True)
Xdd, Ydd, psidd, phidd, sigdd = sp.symbols('Xdd Ydd psidd phidd sigdd', real=True)
v_rx, v_ry, om = sp.symbols('v_rx v_ry omega_sigma', real=True)
a_x, a_y = sp.symbols('a_x a_y', real=True)  # v_rx_dot, v_ry_dot
F_fx, F_fy, F_rx, F_ry = sp.symbols('F_fx F_fy F_rx F_ry', real=True)
Q = [X, Y, psi, phi, sig]
QD = [Xd, Yd, psid, phid, sigd]
QDD = [Xdd, Ydd, psidd, phidd, sigdd]
ACC = [phidd, a_x, a_y]
FORCES = [F_fx, F_fy, F_rx, F_ry]
PAR = [m, b, l, h, g, l_t, xi, I_x, J_s, C_d]
STATE = [phi, sig, phid, v_rx, v_ry, om]

c_ph, s_ph = sp.cos(phi), sp.sin(phi)
c_xi = sp.cos(xi)
rt = sp.sqrt(1 + sig**2)
e_fac = 1 - h * sig * s_ph / l  # (1 - h sigma s_phi / l)


def _ddt(f):
    """Return the total time derivative of ``f(q, q_dot)`` (chain rule, q_ddot symbols)."""
    return (sum(sp.diff(f, a) * ad for a, ad in zip(Q, QD))
            + sum(sp.diff(f, a) * ad for a, ad in zip(QD, QDD)))


def _frames():
    """Return the yaw rotation Rz(psi) and the rear-frame rotation Rz(psi) Rx(phi) (3-1)."""
    rz = sp.Matrix([[sp.cos(psi), -sp.sin(psi), 0], [sp.sin(psi), sp.cos(psi), 0], [0, 0, 1]])
    rx = sp.Matrix([[1, 0, 0], [0, c_ph, -s_ph], [0, s_ph, c_ph]])
    return rz, rz * rx


def _quasi(psi_dot, psi_ddot):
    """Return substitutions of X, Y rates by the wheel-base quasi-velocities (v_rx, v_ry)."""
    cp, sn = sp.cos(psi), sp.sin(psi)
    vel = {Xd: v_rx * cp - v_ry * sn, Yd: v_rx * sn + v_ry * cp}
    acc = {Xdd: a_x * cp - a_y * sn - psi_dot * (v_rx * sn + v_ry * cp),
           Ydd: a_x * sn + a_y * cp + psi_dot * (v_rx * cp - v_ry * sn),
           psidd: psi_ddot}
    return vel, acc


def _pythagoras(expr, *angles):
    """
    Return ``expr`` expanded, with ``sin(a)**2`` replaced by ``1 - cos(a)**2`` for each angle.

    An exact rewriting, far cheaper than ``simplify``: an angle that cancels (psi from the
    projected rows) then no longer appears at all.
    """
    expr = sp.expand(expr)
    for angle in angles:
        expr = sp.expand(expr.subs(sp.sin(angle)**2, 1 - sp.cos(angle)**2))
    return expr


@functools.lru_cache(maxsize=None)
def derivation():
    """Derive M, K_m, B_m (and helpers) once per test run; return a namespace."""
    rz, rot = _frames()
    i_w, j_w = rz[:, 0], rz[:, 1]                    # wheel-base frame (SAE, z down)
    i_b, k_b = rot[:, 0], rot[:, 2]                   # rear body frame
    r_c2 = sp.Matrix([X, Y, 0])
    r_g = r_c2 + b * i_b - h * k_b                    # G: b ahead of C2, h above ground
    v_g = r_g.jacobian(Q) * sp.Matrix(QD)
    rot_dot = sp.zeros(3, 3)
    for a, ad in zip(Q, QD):
        rot_dot += rot.diff(a) * ad
    w_body = rot.T * rot_dot                          # skew matrix of the body angular rate
    w_bx = _pythagoras(w_body[2, 1], psi, phi)        # roll rate about the body x axis
    T = (m * (v_g.T * v_g)[0] / 2 + I_x * w_bx**2 / 2
         + J_s * c_ph**2 * sigd**2 / (2 * c_xi**2))   # steering term of (12)
    height = -r_g[2] - b * l_t * c_xi * sig * s_ph / l  # h c_phi - Delta h_G, eqs. (7), (10)
    V = m * g * height
    E = [_ddt(sp.diff(T, qd)) - sp.diff(T, q) + sp.diff(V, q) for q, qd in zip(Q, QD)]

    # contact forces on the bike along +axes; front in the front-wheel frame (phi_g = atan s)
    phi_g = sp.atan(sig)
    i_f = sp.cos(phi_g) * i_w + sp.sin(phi_g) * j_w
    j_f = -sp.sin(phi_g) * i_w + sp.cos(phi_g) * j_w
    r_c1 = r_c2 + l * i_w
    drag = -C_d * v_rx * sp.Abs(v_rx)
    applied = [(r_c2, F_rx * i_w + F_ry * j_w + drag * i_w), (r_c1, F_fx * i_f + F_fy * j_f)]
    directions = [[0, 0, 0, 1, 0],                                  # delta_phi
                  [sp.cos(psi), sp.sin(psi), sig / l, 0, 0],        # delta_x
                  [-sp.sin(psi), sp.cos(psi), 0, 0, 0]]             # delta_y
    vel, acc = _quasi(sig * v_rx / l, (om * v_rx + sig * a_x) / l)
    vel.update({psid: sig * v_rx / l, sigd: om})
    rows = []
    for d in directions:
        dv = sp.Matrix(d)
        res = sum(di * Ei for di, Ei in zip(d, E))
        for point, force in applied:
            res -= (force.T * (point.jacobian(Q) * dv))[0]
        res = res.subs(acc).subs(vel) / m
        rows.append(_pythagoras(res, psi))

    M = sp.Matrix([[sp.simplify(sp.diff(rw, a)) for a in ACC] for rw in rows])
    K, B = [], []
    for rw in rows:
        r0 = sp.expand(rw - sum(sp.diff(rw, a) * a for a in ACC))
        b_f = [sp.simplify(-sp.diff(r0, f)) for f in FORCES]
        # the force-free part: r0 is affine in the forces (no b_f holds a force, test below)
        r00 = r0.subs(dict.fromkeys(FORCES, 0))
        c1 = r00.coeff(om, 1)
        c2 = r00.coeff(om, 2)
        c0 = r00.subs(om, 0)
        K.append(sp.expand(-(c0 + c2 * om**2)))     # a sum of monomials: nothing to simplify
        B.append([sp.simplify(-c1)] + b_f)
    K = sp.Matrix(K)
    B = sp.Matrix(B)
    args = STATE + PAR
    return SimpleNamespace(
        T=T, V=V, E=E, rows=rows, M=M, K=K, B=B, r_g=r_g, v_g=v_g, w_bx=w_bx,
        f_M=sp.lambdify(args, M, 'numpy'), f_K=sp.lambdify(args, K, 'numpy'),
        f_B=sp.lambdify(args, B, 'numpy'))


def residual(ns, i_x=None):
    """Return the derived residual rows ``M q_ddot - K_m - B_m u`` (optionally set I_x)."""
    u = sp.Matrix([om] + FORCES)
    res = ns.M * sp.Matrix(ACC) - ns.K - ns.B * u
    if i_x is not None:
        res = res.subs(I_x, i_x)
    return res


def forward(expr):
    """Restrict to forward motion (v_rx > 0) so that C_d v|v| reads as the printed C_d v^2."""
    return expr.subs(sp.Abs(v_rx), v_rx)


def is_zero(expr):
    """Return True when ``expr`` simplifies to zero (expands to it, or else simplifies to it)."""
    expanded = sp.expand(expr)
    return expanded == 0 or sp.simplify(expanded) == 0


# --------------------------------------------------------------------------------------------
# printed equations (Yi and Zhang), transcribed term by term
# --------------------------------------------------------------------------------------------
# The printed force signs are mixed: (19) has +F_rx and -F_fx (front only brakes, Sec. 3.3,
# F_fx >= 0), (20) has -F_ry and +F_fy. In the plant's convention (on the bike, along +axes)
# that reads F_fx_printed = -F_fx, F_fy_printed = F_fy, F_rx_printed = F_rx,
# F_ry_printed = -F_ry. test_no_force_convention_fixes_printed_19 shows this is the only
# reading under which (20) matches the derivation, and that no reading fixes (19).
PRINTED_TO_PLANT = {'F_fx': -F_fx, 'F_fy': F_fy, 'F_rx': F_rx, 'F_ry': -F_ry}


def printed_18():
    """Return printed (18) as LHS - RHS (per unit mass; no roll inertia, no J_s term)."""
    lhs = (b * h * sig / l * c_ph * a_x + h * c_ph * a_y + h**2 * phidd
           + e_fac * h * sig * c_ph / l * v_rx**2
           - g * (h * s_ph + l_t * b * c_xi / l * sig * c_ph))
    rhs = -b * h / l * c_ph * v_rx * om
    return lhs - rhs


def printed_19():
    """Return printed (19) as LHS - RHS in the plant's force convention."""
    f = PRINTED_TO_PLANT
    lhs = ((e_fac**2 + b**2 * sig**2 / l**2) * a_x + b * sig / l * a_y
           + b * h * sig / l * c_ph * phidd
           - 2 * e_fac * h * sig / l * c_ph * phid * v_rx
           - b * h * sig / l * s_ph * phid**2)
    bracket = (-2 * e_fac * h / l * s_ph * v_rx + 2 * b**2 * sig / l**2 * v_rx
               + b / l * v_ry + b * h / l * c_ph * phid)
    rhs = (-bracket * om + f['F_rx'] / m - (f['F_fx'] + sig * f['F_fy']) / (m * rt)
           - C_d * v_rx**2 / m)
    return lhs - rhs


def printed_20():
    """Return printed (20) as LHS - RHS in the plant's force convention."""
    f = PRINTED_TO_PLANT
    lhs = b * sig / l * a_x + a_y + h * c_ph * phidd - h * s_ph * phid**2
    rhs = (-b * v_rx / l * om - f['F_ry'] / m
           + (f['F_fy'] - sig * f['F_fx']) / (m * rt))
    return lhs - rhs


def printed_22():
    """Return the printed mass matrix (22)."""
    return sp.Matrix([
        [h**2, b * h * sig / l * c_ph, h * c_ph],
        [b * h * sig / l * c_ph, e_fac**2 + b**2 * sig**2 / l**2, b * sig / l],
        [h * c_ph, b * sig / l, 1]])


def printed_km():
    """Return the printed K_m (after eq. 22), first row with its printed 'l b c_xi'."""
    return sp.Matrix([
        -e_fac * h * sig * c_ph * v_rx**2 / l + g * (h * s_ph + l * b * c_xi * sig * c_ph / l),
        e_fac * 2 * h * sig * c_ph * phid * v_rx / l + b * h * sig * s_ph * phid**2 / l
        - C_d * v_rx**2 / m,
        h * s_ph * phid**2])


def printed_b_omega():
    """Return the printed B_omega (text after eq. 22)."""
    return (2 * (e_fac * h / l * s_ph - b**2 * sig**2 / l**2) * v_rx - b / l * v_ry
            - b * h / l * c_ph * phid)


def printed_bm():
    """Return the printed B_m, columns mapped to the plant's force convention."""
    bm = sp.Matrix([
        [-b * h * c_ph * v_rx / l, 0, 0, 0, 0],
        [printed_b_omega(), -1 / (m * rt), -sig / (m * rt), 1 / m, 0],
        [-b * v_rx / l, -sig / (m * rt), 1 / (m * rt), 0, -1 / m]])
    bm[:, 1] = -bm[:, 1]   # F_fx_printed = -F_fx
    bm[:, 4] = -bm[:, 4]   # F_ry_printed = -F_ry
    return bm


# --------------------------------------------------------------------------------------------
# parameter sets and random states
# --------------------------------------------------------------------------------------------
MODIFIED = {'m': 55.0, 'b': 0.42, 'l': 0.95, 'h': 0.38, 'l_t': 0.07, 'xi': 0.35, 'I_x': 2.5,
            'J_s': 0.08, 'C_d': 0.12, 'g': 9.81}
PARAM_SETS = {'default': LagrangianParams(), 'modified': LagrangianParams(**MODIFIED)}


def _par_values(params):
    """Return the sympy parameter values of a :class:`LagrangianParams` in PAR order."""
    return [params.m, params.b, params.l, params.h, params.g, params.l_t, params.xi,
            params.I_x, params.J_s, params.C_d]


def _random_states(seed, n=25):
    """Return ``n`` random (phi, sigma, phi_dot, v_rx, v_ry, omega_sigma) tuples."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-1.0, 1.0, n), rng.uniform(-0.6, 0.6, n),
                            rng.uniform(-2.0, 2.0, n), rng.uniform(-3.0, 30.0, n),
                            rng.uniform(-2.0, 2.0, n), rng.uniform(-2.0, 2.0, n)])


def _close(actual, expected, what):
    """Assert elementwise agreement to 1e-9 relative (1e-12 of the matrix magnitude floor)."""
    expected = np.asarray(expected, dtype=float).reshape(np.shape(actual))
    scale = max(1.0, float(np.abs(expected).max()))
    np.testing.assert_allclose(actual, expected, rtol=1e-9, atol=1e-12 * scale, err_msg=what)


# --------------------------------------------------------------------------------------------
# the derivation itself
# --------------------------------------------------------------------------------------------
def test_derivation_is_yaw_invariant_and_affine_in_forces():
    """Check the projected equations lose psi, sigma_ddot, and are affine in the inputs."""
    ns = derivation()
    for rw in ns.rows:
        assert psi not in rw.free_symbols
        assert sigdd not in rw.free_symbols
        assert X not in rw.free_symbols and Y not in rw.free_symbols
    assert ns.w_bx == phid
    assert not (ns.M.free_symbols & set(FORCES + [om, phid, v_rx, v_ry]))
    assert not (ns.B.free_symbols & set(FORCES))
    # only the steering kinetic energy brings omega_sigma^2, and only into the roll row
    assert ns.K[0].coeff(om, 2) != 0
    assert ns.K[1].coeff(om, 2) == 0 and ns.K[2].coeff(om, 2) == 0
    # the roll row sees no tyre force: contacts sit on the roll axis (ground line)
    assert list(ns.B[0, 1:]) == [0, 0, 0, 0]


def test_constrained_lagrangian_matches_printed_12():
    """Confirm v_G (before eq. 11) and the constrained Lagrangian (12) from the geometry."""
    ns = derivation()
    vel, _ = _quasi(sig * v_rx / l, 0)
    vel.update({psid: sig * v_rx / l, sigd: om})
    rz, _ = _frames()
    v_g_wheel = (rz.T * ns.v_g).subs(vel)
    psi_dot = sig * v_rx / l
    printed_vg = sp.Matrix([v_rx - h * psi_dot * s_ph, v_ry + b * psi_dot + h * phid * c_ph,
                            h * phid * s_ph])
    assert all(is_zero(a - p) for a, p in zip(v_g_wheel, printed_vg))
    lc = (ns.T - ns.V).subs(vel).subs(I_x, 0)
    printed_lc = (J_s / (2 * c_xi**2) * c_ph**2 * om**2 + m / 2 * (
        (e_fac**2 + b**2 / l**2 * sig**2) * v_rx**2 + v_ry**2 + 2 * b / l * sig * v_rx * v_ry
        + 2 * b * h / l * c_ph * sig * phid * v_rx + 2 * h * c_ph * phid * v_ry
        + h**2 * phid**2) - m * g * (h * c_ph - b * l_t * c_xi / l * sig * s_ph))
    assert is_zero(lc - printed_lc)


@pytest.mark.parametrize('name', sorted(PARAM_SETS))
def test_eom_matrices_match_derivation(name):
    """Compare eom_matrices (jitted and plain Python) with the derivation at 25 states."""
    ns = derivation()
    params = PARAM_SETS[name]
    p = params.to_array()
    pv = _par_values(params)
    for k, state in enumerate(_random_states(11 if name == 'default' else 12)):
        args = list(state) + pv
        M, K, B = eom_matrices(*state, p)
        M_py, K_py, B_py = eom_matrices.py_func(*state, p)
        for mat_jit, mat_py in ((M, M_py), (K, K_py), (B, B_py)):
            np.testing.assert_allclose(mat_jit, mat_py, rtol=1e-13, atol=1e-13)
        _close(M, ns.f_M(*args), f'{name} state {k}: M')
        _close(K, ns.f_K(*args), f'{name} state {k}: K_m')
        _close(B, ns.f_B(*args), f'{name} state {k}: B_m')


def test_eom_matrices_would_catch_a_sign_error():
    """Show the comparison is sensitive: flipping one derived term breaks agreement."""
    ns = derivation()
    params = PARAM_SETS['default']
    state = _random_states(3, 1)[0]
    args = list(state) + _par_values(params)
    _, K, _ = eom_matrices(*state, params.to_array())
    k_ref = np.asarray(ns.f_K(*args), dtype=float).ravel()
    centripetal = float(sp.lambdify(STATE + PAR, e_fac * sig * v_rx**2 / l)(*args))
    k_bad = k_ref.copy()
    k_bad[2] += centripetal  # the printed (20) without its centripetal term
    with pytest.raises(AssertionError):
        _close(K, k_bad, 'sensitivity')


def _full_state(rng):
    """Return a random full plant state (SAE) and input."""
    x = np.zeros(len(S))
    x[S.psi] = rng.uniform(-3, 3)
    x[S.phi] = rng.uniform(-0.9, 0.9)
    x[S.phi_dot] = rng.uniform(-1.5, 1.5)
    x[S.v_rx] = rng.uniform(0.5, 25.0)
    x[S.v_ry] = rng.uniform(-0.5, 0.5)
    x[S.steer] = rng.uniform(-0.4, 0.4)
    x[S.steer_rate] = rng.uniform(-1.5, 1.5)
    x[S.omega_f] = x[S.v_rx] / 0.3 * rng.uniform(0.9, 1.1)
    x[S.omega_r] = x[S.v_rx] / 0.3 * rng.uniform(0.9, 1.1)
    x[S.lam_g_f:S.lam_g_r + 1] = rng.uniform(-0.08, 0.08, 2)
    x[S.a_Gx] = rng.uniform(-3, 3)
    u = np.array([rng.uniform(-1, 1), x[S.omega_f], x[S.omega_r]])
    return x, u


@pytest.mark.parametrize('name', sorted(PARAM_SETS))
def test_evaluate_assembles_the_derived_equations(name):
    """Check evaluate(): steering kinematics, q_ddot, psi_ddot and a_Gx against sympy."""
    ns = derivation()
    params = PARAM_SETS[name]
    p = params.to_array()
    pv = _par_values(params)
    steer, steer_rate = sp.symbols('steer steer_rate', real=True)
    sigma_expr = sp.tan(steer) * c_xi / c_ph                         # eqs. (2)-(3)
    omega_expr = sp.diff(sigma_expr, steer) * steer_rate + sp.diff(sigma_expr, phi) * phid
    f_sig = sp.lambdify([steer, phi, xi], sigma_expr)
    f_om = sp.lambdify([steer, steer_rate, phi, phid, xi], omega_expr)
    f_agx = sp.lambdify([a_x, a_y, phidd, psid, psidd, phid, phi, v_rx, v_ry, b, h],
                        _appendix_b_derived()[0])
    rng = np.random.default_rng(5)
    dx = np.empty(len(S))
    out = np.empty(len(OUT))
    for k in range(20):
        x, u = _full_state(rng)
        evaluate(x, u, p, dx, out)
        sg = f_sig(x[S.steer], x[S.phi], params.xi)
        om_s = f_om(x[S.steer], x[S.steer_rate], x[S.phi], x[S.phi_dot], params.xi)
        _close(out[OUT.sigma], sg, f'{name} {k}: sigma')
        _close(out[OUT.omega_sigma], om_s, f'{name} {k}: omega_sigma')
        args = [x[S.phi], sg, x[S.phi_dot], x[S.v_rx], x[S.v_ry], om_s] + pv
        Mv = np.asarray(ns.f_M(*args), dtype=float)
        rhs = (np.asarray(ns.f_K(*args), dtype=float).ravel()
               + np.asarray(ns.f_B(*args), dtype=float)
               @ np.array([om_s, out[OUT.F_fx], out[OUT.F_fy], out[OUT.F_rx], out[OUT.F_ry]]))
        qdd = np.linalg.solve(Mv, rhs)
        _close(out[[OUT.phi_ddot, OUT.v_rx_dot, OUT.v_ry_dot]], qdd, f'{name} {k}: q_ddot')
        _close(dx[[S.phi_dot, S.v_rx, S.v_ry]], qdd, f'{name} {k}: dx')
        psi_dot = sg * x[S.v_rx] / params.l
        psi_ddot = (om_s * x[S.v_rx] + sg * qdd[1]) / params.l
        _close(out[OUT.psi_dot], psi_dot, f'{name} {k}: psi_dot')
        _close(out[OUT.psi_ddot], psi_ddot, f'{name} {k}: psi_ddot')
        a_gx_val = f_agx(qdd[1], qdd[2], qdd[0], psi_dot, psi_ddot, x[S.phi_dot], x[S.phi],
                         x[S.v_rx], x[S.v_ry], params.b, params.h)
        _close(out[OUT.a_Gx_true], a_gx_val, f'{name} {k}: a_Gx')


# --------------------------------------------------------------------------------------------
# Appendix A/B: point accelerations and the trail moment
# --------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=None)
def _point_acceleration_derived():
    """Return the acceleration of a rear-frame point (px ahead, pz up) in the wheel frame."""
    px, pz = sp.symbols('p_x p_z', real=True)
    rz, rot = _frames()
    r_p = sp.Matrix([X, Y, 0]) + px * rot[:, 0] - pz * rot[:, 2]
    v_p = r_p.jacobian(Q) * sp.Matrix(QD)
    a_p = v_p.jacobian(Q) * sp.Matrix(QD) + v_p.jacobian(QD) * sp.Matrix(QDD)
    vel, acc = _quasi(psid, psidd)
    a_w = (rz.T * a_p).subs(acc).subs(vel)
    return px, pz, sp.Matrix([sp.simplify(c) for c in a_w])


def _appendix_b_derived():
    """Return the derived acceleration of G (Appendix B) in the wheel-base frame."""
    px, pz, a_w = _point_acceleration_derived()
    return a_w.subs({px: b, pz: h})


def test_point_acceleration_matches_derivation():
    """Compare lagrangian.point_acceleration (used for the IMU) with sympy at random points."""
    px, pz, a_w = _point_acceleration_derived()
    f = sp.lambdify([phi, phid, phidd, v_rx, v_ry, a_x, a_y, psid, psidd, px, pz], a_w)
    rng = np.random.default_rng(9)
    for k in range(20):
        x = np.zeros(len(S))
        x[S.phi], x[S.phi_dot] = rng.uniform(-1, 1), rng.uniform(-2, 2)
        x[S.v_rx], x[S.v_ry] = rng.uniform(-2, 20), rng.uniform(-1, 1)
        out = np.zeros(len(OUT))
        out[[OUT.phi_ddot, OUT.v_rx_dot, OUT.v_ry_dot, OUT.psi_dot, OUT.psi_ddot]] = \
            rng.uniform(-3, 3, 5)
        ppx, ppz = rng.uniform(-0.5, 1.5), rng.uniform(0.0, 1.0)
        got = point_acceleration(x, out, ppx, ppz)
        ref = f(x[S.phi], x[S.phi_dot], out[OUT.phi_ddot], x[S.v_rx], x[S.v_ry],
                out[OUT.v_rx_dot], out[OUT.v_ry_dot], out[OUT.psi_dot], out[OUT.psi_ddot],
                ppx, ppz)
        _close(got, ref, f'point {k}')


def test_appendix_b_erratum_y_and_z_components():
    """
    Show Appendix B: x is right, y and z carry a spurious roll of the xyz frame (erratum).

    The xyz frame yaws only (omega = psi_dot k); the printed omega = phi_dot i + psi_dot k adds
    phi_dot i x v_G, and the y component also prints phi_dot for phi_ddot.
    """
    a_g = _appendix_b_derived()
    printed = sp.Matrix([
        a_x - v_ry * psid - h * psidd * s_ph - b * psid**2 - 2 * h * psid * phid * c_ph,
        a_y + v_rx * psid + b * psidd + h * phid * c_ph - h * psid**2 * s_ph
        - 2 * h * phid**2 * s_ph,
        v_ry * phid + h * phidd * s_ph + b * psid * phid + 2 * h * phid**2 * c_ph])
    assert is_zero(printed[0] - a_g[0])   # the component used in (32) is right
    assert is_zero(printed[1] - a_g[1] - (h * c_ph * (phid - phidd) - h * s_ph * phid**2))
    assert is_zero(printed[2] - a_g[2] - (v_ry * phid + b * psid * phid + h * c_ph * phid**2))
    v_g = sp.Matrix([v_rx - h * psid * s_ph, v_ry + b * psid + h * phid * c_ph, h * phid * s_ph])
    spurious = sp.Matrix([phid, 0, 0]).cross(v_g)
    assert is_zero(printed[2] - a_g[2] - spurious[2])
    assert is_zero(printed[1] - a_g[1] - spurious[1] - h * c_ph * (phid - phidd))


def _trail_moment_from_appendix_a():
    """Return M_s from Appendix A's own vectors (paper's force signs) and its symbols."""
    f_x, f_y, f_z, cam = sp.symbols('Fx Fy Fz varphi_f', real=True)
    o1 = sp.Matrix([0, r_w * sp.sin(cam), -r_w * sp.cos(cam)])
    c3 = sp.Matrix([l_t, 0, 0])
    force = sp.Matrix([-f_x, -f_y, -f_z])            # F_f = -F_fx i_f - F_fy j_f - F_fz k_f
    r_c3c1 = -c3                                       # C1 is the local origin
    n = (c3 - o1) / sp.sqrt(l_t**2 + r_w**2)
    return sp.simplify(r_c3c1.cross(force).dot(n)), (f_x, f_y, f_z, cam)


def test_appendix_a_erratum_trail_moment_sign():
    """Show the printed (13) flips the sign of the normal-load term of its own Appendix A."""
    ms, (f_x, f_y, f_z, cam) = _trail_moment_from_appendix_a()
    pre = l_t / sp.sqrt(1 + (l_t / r_w)**2)
    printed = pre * (f_y * sp.cos(cam) - f_z * sp.sin(cam))
    assert is_zero(ms - pre * (f_y * sp.cos(cam) + f_z * sp.sin(cam)))
    assert is_zero(ms - printed - 2 * pre * f_z * sp.sin(cam))


def test_plant_trail_moment_matches_appendix_a():
    """
    Check evaluate()'s M_s equals the lateral-force part of Appendix A (plant signs).

    The normal-load part of (13) is the trail moment of V (7) again; the plant counts it once,
    through the gravity term of the steering equation, so M_s carries F_fy only.
    """
    ms, (f_x, f_y, f_z, cam) = _trail_moment_from_appendix_a()
    f = sp.lambdify([f_y, f_z, cam, l_t, r_w], ms)
    params = LagrangianParams()
    p = params.to_array()
    rng = np.random.default_rng(21)
    dx = np.empty(len(S))
    out = np.empty(len(OUT))
    for _ in range(10):
        x, u = _full_state(rng)
        evaluate(x, u, p, dx, out)
        # plant F_fy is on the bike along +y_f; Appendix A writes -F_fy j_f
        ref = f(-out[OUT.F_fy], 0.0, out[OUT.camber_f], params.l_t, params.r)
        _close(out[OUT.M_s], ref, 'M_s')


# --------------------------------------------------------------------------------------------
# errata: printed (11), (16)-(22), K_m, B_m
# --------------------------------------------------------------------------------------------
def test_printed_22_is_the_point_mass_matrix():
    """With I_x = 0 the derived M equals the printed (22) exactly; I_x only adds to M11."""
    ns = derivation()
    assert all(is_zero(d) for d in ns.M.subs(I_x, 0) - printed_22())
    diff = ns.M - printed_22()
    assert [sp.simplify(d) for d in diff] == [I_x / m] + [0] * 8


def test_printed_22_is_singular_upright():
    """Show det M(22) = h^2 s_phi^2 (1 - h sigma s_phi / l)^2: singular at phi = 0 (erratum)."""
    det = sp.simplify(printed_22().det())
    assert is_zero(det - h**2 * s_ph**2 * e_fac**2)
    assert det.subs(phi, 0) == 0
    ns = derivation()
    det_ix = sp.simplify(ns.M.det().subs(phi, 0))
    assert is_zero(det_ix - I_x / m)   # the roll inertia makes it regular


def test_printed_18_omits_the_steering_inertia_term():
    """Show (18) lacks J_s c_phi s_phi omega^2 / (m c_xi^2) from d L_c / d phi of (12)."""
    ns = derivation()
    diff = residual(ns, i_x=0)[0] - printed_18()
    assert is_zero(diff - J_s * c_ph * s_ph * om**2 / (m * c_xi**2))


def test_printed_19_errata():
    """
    Show (19) misses a yaw-coupling term and has wrong omega and front-force columns.

    Missing: -(1 - h sigma s_phi / l) sigma v_rx v_ry / l. The omega_sigma coefficient is
    twice the derived one plus spurious v_ry and phi_dot terms. The front force column drops
    the work of F_f over the virtual yaw rotation (C1 moves by sigma delta_x along j).
    """
    ns = derivation()
    diff = forward(residual(ns, i_x=0)[1] - printed_19())
    expected = (-e_fac * sig * v_rx * v_ry / l
                + om * (e_fac * h * s_ph * v_rx / l - b**2 * sig * v_rx / l**2
                        - b * v_ry / l - b * h * c_ph * phid / l)
                - sig * (sig * F_fx + F_fy) / (m * rt))
    assert is_zero(diff - expected)
    # the omega_sigma coefficient: printed = 2 B_omega(derived) - b v_ry/l - b h c phid/l
    printed_coeff = sp.expand(-printed_19()).coeff(om, 1)
    assert is_zero(printed_coeff - (2 * ns.B[1, 0] - b * v_ry / l - b * h * c_ph * phid / l))


def test_printed_20_omits_the_centripetal_term():
    """Show (20) lacks exactly the centripetal term (1 - h sigma s_phi / l) sigma v_rx^2 / l."""
    ns = derivation()
    diff = residual(ns, i_x=0)[2] - printed_20()
    assert is_zero(diff - e_fac * sig * v_rx**2 / l)


def test_no_force_convention_fixes_printed_19():
    """Try every front-force sign and phi_g direction: (20) can match, (19) never does."""
    p_fx, p_fy = sp.symbols('P_fx P_fy', real=True)    # printed symbols
    printed_x = -(p_fx + sig * p_fy) / rt
    printed_y = (p_fy - sig * p_fx) / rt
    matches_x, matches_y = [], []
    for a, c, eps in itertools.product((1, -1), (1, -1), (1, -1)):
        ang = eps * sp.atan(sig)
        i_f = sp.Matrix([sp.cos(ang), sp.sin(ang)])
        j_f = sp.Matrix([-sp.sin(ang), sp.cos(ang)])
        force = a * p_fx * i_f + c * p_fy * j_f
        work_x = force.dot(sp.Matrix([1, sig]))          # C1 moves by i + sigma j under delta_x
        work_y = force.dot(sp.Matrix([0, 1]))
        if is_zero(work_x - printed_x):
            matches_x.append((a, c, eps))
        if is_zero(work_y - printed_y):
            matches_y.append((a, c, eps))
    assert matches_x == []
    assert sorted(matches_y) == [(-1, 1, 1), (1, 1, -1)]


def test_printed_km_errata():
    """Show K_m: row 1 prints l for l_t, rows 2-3 lack the yaw-coupling/centripetal terms."""
    ns = derivation()
    k_der = forward(ns.K.subs(J_s, 0))
    diff = printed_km() - k_der
    assert is_zero(diff[0] - g * b * c_xi * sig * c_ph * (l - l_t) / l)
    assert is_zero(diff[1] + e_fac * sig * v_rx * v_ry / l)
    assert is_zero(diff[2] - e_fac * sig * v_rx**2 / l)


def test_printed_bm_errata():
    """Show B_m: rows 1 and 3 are right; row 2 has a wrong B_omega and front-force columns."""
    ns = derivation()
    diff = sp.simplify(printed_bm() - ns.B)
    assert list(diff[0, :]) == [0] * 5
    assert list(diff[2, :]) == [0] * 5
    assert is_zero(diff[1, 0] - (printed_b_omega() - ns.B[1, 0]))
    assert is_zero(ns.B[1, 0] - (e_fac * h * s_ph / l - b**2 * sig / l**2) * v_rx)
    assert is_zero(diff[1, 1] - (1 / rt - rt) / m)
    assert is_zero(diff[1, 2] + sig / (m * rt))
    assert diff[1, 3] == 0 and diff[1, 4] == 0
    # the text's B_omega also disagrees with (19)'s own bracket (sigma^2 versus sigma)
    bracket_19 = sp.expand(-printed_19()).coeff(om, 1)
    assert is_zero(printed_b_omega() - bracket_19
                   - 2 * b**2 * sig * (1 - sig) * v_rx / l**2)


def test_printed_11_drops_cos_phi_squared():
    """Show (11)'s J_s sigma_dot^2 / (2 c_xi^2) lacks the c_phi^2 that (4) gives, as in (12)."""
    steer_rate = om * c_ph / c_xi                       # eq. (4)
    t_s = J_s * steer_rate**2 / 2                       # eq. (10)
    assert is_zero(t_s - J_s * c_ph**2 * om**2 / (2 * c_xi**2))
    assert not is_zero(t_s - J_s * om**2 / (2 * c_xi**2))


def test_printed_16_and_its_dynamic_extension():
    """
    Confirm (16) by Lagrange-d'Alembert along delta_sigma; show the extension's errata.

    The printed omega_sigma_dot has -2 tan(phi) phi_dot sigma_dot (sign wrong) and a gravity
    term without the 1/c_phi^2 factor.
    """
    ns = derivation()
    tau = sp.Symbol('tau')                              # tau_s + M_s as a sigma force
    e_sig = ns.E[4]
    assert sp.diff(ns.T, sig) == 0                      # full coordinates: T has no sigma
    printed_16 = (sp.diff(J_s / c_xi**2 * c_ph**2 * sigd, phi) * phid
                  + J_s / c_xi**2 * c_ph**2 * sigdd
                  - m * g * l_t * b * c_xi / l * s_ph)
    assert is_zero(e_sig - printed_16)
    sigma_ddot = sp.solve(sp.Eq(e_sig, tau), sigdd)[0]
    printed_ext = (c_xi**2 / (J_s * c_ph**2) * tau - 2 * sp.tan(phi) * phid * sigd
                   + m * g * l_t * b * c_xi**3 / (l * J_s) * s_ph)
    diff = sigma_ddot - printed_ext
    expected = (4 * sp.tan(phi) * phid * sigd
                + m * g * l_t * b * c_xi**3 * s_ph / (l * J_s) * (1 / c_ph**2 - 1))
    assert is_zero(diff - expected)


def test_load_transfer_acceleration_of_32_is_appendix_b_x():
    """Confirm the v_Gx_dot relation under (32) equals the derived x acceleration of G."""
    a_g = _appendix_b_derived()
    printed = a_x - v_ry * psid - h * psidd * s_ph - b * psid**2 - 2 * h * psid * phid * c_ph
    assert is_zero(a_g[0] - printed)


def test_derivation_runtime_is_cached():
    """Check the derivation is computed once (module-level cache) and is reused."""
    first = derivation()
    assert derivation() is first
    assert math.isfinite(float(first.f_M(*([0.1] * 6 + _par_values(LagrangianParams())))[0, 0]))
