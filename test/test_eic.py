"""
EIC controller (moto_control.eic): equations against sympy and the plant, and closed loops.

- (47) U, (55) F_phi, (60) E, (70)-(71) L u_rx / L u_ry and (72) L^2 phi_e are re-derived
  with sympy (implicit and directional differentiation along N_ext with u_psi = 0) and
  compared with the implementation at random points; the printed (60)/(72) are shown wrong.
- (55) and (57)-(58) are checked against the plant's roll row (``eom_matrices``).
- The dynamic inverter (61) converges to the root of (55).
- On a constant-speed turn the EIC's equilibrium roll equals the plant's steady-turn roll,
  found by root finding on ``evaluate``.
- Closed loops at 100 Hz (SAE, scenario numbers used as SAE numbers): a 40 m circle at 8 m/s
  and the first 20 s of eq. (68) path following from (0, 40) at 0.1 m/s, with and without
  the paper's sensor noise (seeded).
"""

import dataclasses
import math

from moto_control.eic import (
    BikeState, dF_phi_dphi, E_inverter, eic_init, eic_step, EICConfig, EICGains, F_phi,
    input_transformation, internal_control, L2_phi_e, lie_u_body, lie_u_ext,
    omega_sigma_from_steer_rate,
    sigma_from_steer, solve_phi_e, steer_rate_from_omega_sigma, U_term, v_star)
from moto_control.errors import ControllerError, GainError
from moto_control.offline import run_closed_loop
from moto_control.references import Circle, eq68
from moto_control.velocity_field import VelocityFieldGains
from moto_dynamics.lagrangian.model import eom_matrices, evaluate, initial_state, OUT, S
from moto_dynamics.params import load_params, P
from moto_dynamics.sensors import NoiseConfig
import numpy as np
import pytest
from scipy.optimize import fsolve
import sympy as sp

PAR = load_params('table1_racing')
PV = PAR.to_array()
RNG = np.random.default_rng(7)


def _kt(p):
    return p[P.g] * p[P.b] * p[P.l_t] * math.cos(p[P.xi]) / (p[P.h] * p[P.l])


def test_U_of_eq47_is_the_jerk_of_the_rotated_velocity():
    """(46)-(47): d^2/dt^2 R(psi) v_b = U + R(psi) v_b'' + R'(psi) v_b psi''."""
    t = sp.symbols('t')
    psi, vx, vy = (sp.Function(n)(t) for n in ('psi', 'vx', 'vy'))
    R = sp.Matrix([[sp.cos(psi), -sp.sin(psi)], [sp.sin(psi), sp.cos(psi)]])
    V = R * sp.Matrix([vx, vy])
    jerk = V.diff(t, 2)
    for _ in range(5):
        vals = RNG.normal(size=9)
        subs = {psi.diff(t, 2): vals[0], psi.diff(t): vals[1], psi: vals[2],
                vx.diff(t, 2): vals[3], vy.diff(t, 2): vals[4], vx.diff(t): vals[5],
                vy.diff(t): vals[6], vx: vals[7], vy: vals[8]}
        ref = np.array([float(jerk[i].subs(subs)) for i in range(2)])
        Ux, Uy = U_term(vals[2], vals[1], vals[7], vals[8], vals[5], vals[6])
        c, s = math.cos(vals[2]), math.sin(vals[2])
        uJ = (np.array([c * vals[3] - s * vals[4], s * vals[3] + c * vals[4]])
              + np.array([-vals[7] * s - vals[8] * c, vals[7] * c - vals[8] * s]) * vals[0])
        np.testing.assert_allclose([Ux + uJ[0], Uy + uJ[1]], ref, atol=1e-12)


def test_F_phi_is_the_plants_roll_row_at_zero_yaw_acceleration():
    """(55): h c_phi F_phi = roll-row residual at u_psi = 0 (plus the J_s omega^2 term)."""
    for _ in range(20):
        phi, sigma = RNG.uniform(-0.5, 0.5), RNG.uniform(-0.3, 0.3)
        v, a_rx, a_ry = RNG.uniform(1, 15), RNG.normal(), RNG.normal()
        om = -sigma * a_rx / v                    # l psi'' = v om + sigma a_rx = 0
        M, K, B = eom_matrices(phi, sigma, 0.3, v, 0.1, om, PV)
        # M00 phi'' = K0 + B00 om - M01 a_rx - M02 a_ry
        rhs = K[0] + B[0, 0] * om - M[0, 1] * a_rx - M[0, 2] * a_ry
        psi_dot = sigma * v / PAR.l
        J = PAR.J_s * math.cos(phi) * math.sin(phi) * om ** 2 / (PAR.m * math.cos(PAR.xi) ** 2)
        F = F_phi(phi, sigma, v, psi_dot, a_ry, PV)
        assert rhs == pytest.approx(PAR.h * math.cos(phi) * F - J, abs=1e-10)


def test_internal_control_gives_the_demanded_roll_acceleration():
    """(57)-(58) with h_eff: the plant's roll row then yields phi'' = v_psiy exactly."""
    p = dataclasses.replace(PAR, J_s=1e-9).to_array()   # J_s term uses the previous omega
    g = EICGains()
    for _ in range(20):
        phi, phi_dot = RNG.uniform(-0.4, 0.4), RNG.normal()
        sigma, v = RNG.uniform(-0.2, 0.2), RNG.uniform(2, 15)
        a_rx, a_ry = RNG.normal(), RNG.normal()
        phi_e, L1, L2 = RNG.uniform(-0.3, 0.3), RNG.normal(), RNG.normal()
        psi_dot = sigma * v / PAR.l
        u_psi, _, v_psiy = internal_control(phi, phi_dot, sigma, v, psi_dot, a_ry, phi_e, L1,
                                            L2, 0.0, g, p)
        om = (PAR.l * u_psi - sigma * a_rx) / v
        M, K, B = eom_matrices(phi, sigma, phi_dot, v, 0.0, om, p)
        phi_dd = (K[0] + B[0, 0] * om - M[0, 1] * a_rx - M[0, 2] * a_ry) / M[0, 0]
        assert phi_dd == pytest.approx(v_psiy, rel=1e-9, abs=1e-9)


def _phi_e_derivatives():
    """Return sympy (phi_e', phi_e'') along N_ext by implicit differentiation of (55)."""
    t = sp.symbols('t')
    g, h, kt, l, w = sp.symbols('g h k_t l w', positive=True)   # w = psi' (constant)
    names = ('v', 'a', 'ary', 'urx', 'ury', 'phi')
    v, a, ary, urx, ury, phi = (sp.Function(n)(t) for n in names)
    F = g * sp.tan(phi) + kt * l * w / v - w * v + h * w ** 2 * sp.sin(phi) - ary
    rules = {v.diff(t): a, a.diff(t): urx, ary.diff(t): ury}
    d1 = (-F.diff(t).subs(phi.diff(t), 0) / F.diff(phi)).subs(rules)
    dd = d1.diff(t).subs(phi.diff(t), d1).subs(rules)
    syms = {'g': g, 'h': h, 'kt': kt, 'l': l, 'w': w, 'v': v, 'a': a, 'ary': ary, 'urx': urx,
            'ury': ury, 'phi': phi, 't': t}
    return d1, dd, syms


def test_inverter_E_and_L2_phi_e_are_the_directional_derivatives_of_55():
    """(60) and (72), corrected, equal the sympy derivatives; the printed forms do not."""
    d1, dd, s = _phi_e_derivatives()
    Lury = sp.symbols('Lury')
    dd = dd.subs(s['ury'].diff(s['t']), Lury)
    for _ in range(6):
        phi_e, v = RNG.uniform(-0.5, 0.5), RNG.uniform(1.0, 12.0)
        sigma = RNG.uniform(-0.3, 0.3)
        psi_dot = sigma * v / PAR.l
        a_rx, u_rx, u_ry, Lv = RNG.normal(size=4)
        vals = {s['g']: PAR.g, s['h']: PAR.h, s['kt']: _kt(PV), s['l']: PAR.l, s['w']: psi_dot}
        fn = {s['v']: v, s['a']: a_rx, s['urx']: u_rx, s['ury']: u_ry, s['phi']: phi_e,
              s['ary']: 0.0, Lury: Lv}
        e_ref = float(d1.subs(vals).subs(fn))
        E = E_inverter(phi_e, sigma, v, psi_dot, a_rx, u_ry, PV)
        assert E == pytest.approx(e_ref, rel=1e-10, abs=1e-12)
        l2_ref = float(dd.subs(vals).subs(fn))
        L2 = L2_phi_e(phi_e, sigma, v, psi_dot, a_rx, u_rx, Lv, E, PV)
        assert L2 == pytest.approx(l2_ref, rel=1e-9, abs=1e-11)
    # the printed (60) denominator g sec^2 + h psi' c is wrong (h psi'^2 c): a tight turn
    phi_e, sigma, v, a_rx, u_ry = 0.5, 0.4, 7.0, 0.5, 0.3
    psi_dot = sigma * v / PAR.l
    num = _kt(PV) * sigma * a_rx / v + psi_dot * a_rx + u_ry
    printed = num / (PAR.g / math.cos(phi_e) ** 2 + PAR.h * psi_dot * math.cos(phi_e))
    E = E_inverter(phi_e, sigma, v, psi_dot, a_rx, u_ry, PV)
    assert abs(printed / E - 1.0) > 0.05
    assert dF_phi_dphi(phi_e, psi_dot, PV) == pytest.approx(
        PAR.g / math.cos(phi_e) ** 2 + PAR.h * psi_dot ** 2 * math.cos(phi_e))


def test_lie_derivatives_of_the_body_jerks_70_71():
    """(70)-(71) as printed (final forms) equal d/dt of (54) along N_ext with u_psi = 0."""
    t = sp.symbols('t')
    w = sp.symbols('w')
    names = ('psi', 'vx', 'vy', 'ax', 'ay', 'uX', 'uY')
    psi, vx, vy, ax, ay, uX, uY = (sp.Function(n)(t) for n in names)
    c, s = sp.cos(psi), sp.sin(psi)
    Ux = (-2 * ax * s - 2 * ay * c - vx * w * c + vy * w * s) * w
    Uy = (2 * ax * c - 2 * ay * s - vx * w * s - vy * w * c) * w
    jx, jy = uX - Ux, uY - Uy
    urx, ury = c * jx + s * jy, -s * jx + c * jy
    LuX, LuY = sp.symbols('LuX LuY')
    rules = {psi.diff(t): w, vx.diff(t): ax, vy.diff(t): ay, ax.diff(t): urx,
             ay.diff(t): ury, uX.diff(t): LuX, uY.diff(t): LuY}
    Lurx = urx.diff(t).subs(rules)
    Lury = ury.diff(t).subs(rules)
    # the intermediate line of (70) (with psi'' = 0) misses -psi'^3 R'(psi) v_b in L U
    LU_printed = sp.Matrix([-2 * urx * s - 2 * ury * c - 3 * ax * w * c + 3 * ay * w * s,
                            2 * urx * c - 2 * ury * s - 3 * ax * w * s - 3 * ay * w * c]) * w
    mid = (w * (-s * jx + c * jy) + c * (LuX - LU_printed[0]) + s * (LuY - LU_printed[1]))
    assert sp.simplify(Lurx - mid) == sp.simplify(-w ** 3 * vy)
    for _ in range(5):
        v = RNG.normal(size=10)
        sub = {psi: v[0], w: v[1], vx: v[2], vy: v[3], ax: v[4], ay: v[5], uX: v[6],
               uY: v[7], LuX: v[8], LuY: v[9]}
        r_x, r_y = float(Lurx.subs(sub)), float(Lury.subs(sub))
        u_rx, u_ry = float(urx.subs(sub)), float(ury.subs(sub))
        got = lie_u_body(v[0], v[1], v[4], v[5], u_rx, u_ry, v[6], v[7], v[8], v[9])
        np.testing.assert_allclose(got, (r_x, r_y), rtol=1e-10, atol=1e-10)


def test_lie_u_ext_is_the_derivative_of_51():
    """Appendix C: L u_X = Xd'''' - b3 (u_X - Xd''') - b1 (X' - Xd') - b2 (X'' - Xd'')."""
    g = EICGains()
    ref = RNG.normal(size=(5, 2))
    Xd, Yd, Xdd, Ydd, uX, uY = RNG.normal(size=6)
    LuX, LuY = lie_u_ext(ref, uX, uY, Xd, Yd, Xdd, Ydd, g)
    # along N_ext: X' -> X'', X'' -> u_X, reference derivatives shift by one
    exp_x = ref[4, 0] - g.b1 * (Xd - ref[1, 0]) - g.b2 * (Xdd - ref[2, 0]) - g.b3 * (
        uX - ref[3, 0])
    assert LuX == pytest.approx(exp_x)
    assert LuY == pytest.approx(ref[4, 1] - g.b1 * (Yd - ref[1, 1]) - g.b2 * (Ydd - ref[2, 1])
                                - g.b3 * (uY - ref[3, 1]))


def test_dynamic_inverter_converges_to_the_root_of_55():
    """(61) at 100 Hz from a 20 deg error: to the root of F_phi = 0 within 1e-9 rad in 2 s."""
    sigma, v, a_ry = 0.05, 8.0, 0.7
    psi_dot = sigma * v / PAR.l
    root = solve_phi_e(sigma, v, psi_dot, a_ry, PV)
    assert abs(F_phi(root, sigma, v, psi_dot, a_ry, PV)) < 1e-12
    beta, dt = EICGains().beta, 0.01
    phi = root + math.radians(20.0)
    for _ in range(200):
        phi += dt * (-beta * F_phi(phi, sigma, v, psi_dot, a_ry, PV)
                     + E_inverter(phi, sigma, v, psi_dot, 0.0, 0.0, PV))
    assert phi == pytest.approx(root, abs=1e-9)
    # a moving root (a_ry ramps with u_ry): E feeds its motion forward; the lag stays tiny
    phi = root
    for k in range(300):
        a = a_ry + 0.5 * k * dt
        phi += dt * (-beta * F_phi(phi, sigma, v, psi_dot, a, PV)
                     + E_inverter(phi, sigma, v, psi_dot, 0.0, 0.5, PV))
    assert phi == pytest.approx(solve_phi_e(sigma, v, psi_dot, a_ry + 1.5, PV), abs=2e-4)


def _plant_steady_turn(v_rx, steer):
    """Return the plant state of a steady turn at ``v_rx`` and ``steer`` (root finding)."""
    x = initial_state(PAR, v0=v_rx, steer=steer)
    dx = np.empty(len(x))
    out = np.empty(len(OUT))
    u = np.array([0.0, 1e3, x[S.omega_r]])

    def residual(z):
        x[S.phi], x[S.v_ry], x[S.omega_r] = z[0], z[1], z[2]
        x[S.lam_g_f], x[S.lam_g_r], x[S.a_Gx] = z[3], z[4], z[5]
        u[2] = z[2]
        evaluate(x, u, PV, dx, out)
        x[S.omega_f] = out[OUT.v_fxw] / PAR.r                   # front rolls freely
        evaluate(x, u, PV, dx, out)
        return [dx[S.phi_dot], dx[S.v_rx], dx[S.v_ry], dx[S.lam_g_f], dx[S.lam_g_r],
                dx[S.a_Gx]]

    z0 = [0.1, 0.0, v_rx / PAR.r, 0.0, 0.0, 0.0]
    z, info, ok, msg = fsolve(residual, z0, full_output=True, xtol=1e-13)
    assert ok == 1, msg
    residual(z)
    evaluate(x, u, PV, dx, out)
    assert np.max(np.abs(dx[[S.phi_dot, S.v_rx, S.v_ry, S.lam_g_f, S.lam_g_r]])) < 1e-9
    return x.copy(), out.copy()


@pytest.mark.parametrize('v_rx, steer_deg', [(8.0, 2.0), (5.0, 6.0), (12.0, -1.5)])
def test_equilibrium_roll_equals_the_plants_steady_turn_roll(v_rx, steer_deg):
    """EIC phi_e (55) at a_ry = 0 = the roll of the plant's steady turn (same sigma, v)."""
    x, out = _plant_steady_turn(v_rx, math.radians(steer_deg))
    sigma = sigma_from_steer(x[S.steer], x[S.phi], PAR.xi)
    assert sigma == pytest.approx(out[OUT.sigma], rel=1e-12)
    psi_dot = sigma * v_rx / PAR.l
    phi_e = solve_phi_e(sigma, v_rx, psi_dot, 0.0, PV)
    assert phi_e == pytest.approx(x[S.phi], abs=1e-9)
    # and close to the point-mass estimate tan phi = v^2 / (g R), R = l / sigma (trail shift)
    assert math.tan(phi_e) == pytest.approx(v_rx * psi_dot / PAR.g, rel=0.1)


def test_gains_must_be_hurwitz():
    """Non-Hurwitz external or internal polynomials and beta <= 0 are refused."""
    with pytest.raises(GainError, match='Hurwitz'):
        EICGains(b1=10.0, b2=1.0, b3=1.0)
    with pytest.raises(GainError, match='Hurwitz'):
        EICGains(a1=-1.0)
    with pytest.raises(GainError):
        EICGains(beta=0.0)
    g = EICGains.from_poles(1.2, 8.0)
    assert np.allclose(np.roots([1, g.b3, g.b2, g.b1]), -1.2, atol=1e-4)


def test_steer_map_of_eq4_and_its_exact_inverse():
    """(4) is the small-angle form of d/dt (3); the exact map inverts itself."""
    xi = PAR.xi
    assert steer_rate_from_omega_sigma(1.0, 0.0, xi) == pytest.approx(1.0 / math.cos(xi))
    for steer, phi, phid, om in RNG.normal(scale=0.3, size=(5, 4)):
        sr = steer_rate_from_omega_sigma(om, phi, xi, steer, phid, exact=True)
        assert omega_sigma_from_steer_rate(sr, phi, xi, steer, phid, True) == pytest.approx(om)
        # numerical derivative of (3) along (steer_rate, phi_dot)
        h = 1e-6
        d = (sigma_from_steer(steer + h * sr, phi + h * phid, xi)
             - sigma_from_steer(steer - h * sr, phi - h * phid, xi)) / (2 * h)
        assert d == pytest.approx(om, rel=1e-6)


def test_v_star_and_low_speed_behaviour():
    """Below v* = sqrt(k_t l) (1.31 m/s) the steering only re-centres; flags say so."""
    assert v_star(PV) == pytest.approx(math.sqrt(_kt(PV) * PAR.l))
    assert 1.2 < v_star(PV) < 1.4
    cfg = EICConfig(params=PAR)
    x = BikeState(0.0, 0.0, 0.0, 0.01, 0.0, 0.5, 0.0, 0.05)
    st = eic_init(cfg, x)
    ref = np.array([[0.0, 0.0], [8.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    _, out = eic_step(cfg, st, x, ref, 0.01)
    sigma = sigma_from_steer(0.05, 0.01, PAR.xi)
    assert out.flags.low_speed
    assert out.omega_sigma == pytest.approx(-cfg.k_centre * sigma)
    assert out.omega_r > 0.5 / PAR.r                 # traction: the rear spins faster
    v_fy = sigma * 0.5 - PAR.r * out.steer_rate * math.sin(PAR.xi) * math.cos(0.01)   # (25)
    free = (0.5 + sigma * v_fy) / math.sqrt(1.0 + sigma ** 2) / PAR.r     # (28): v_fxw / r
    assert out.lam_fs >= 0.0 and out.omega_f <= free + 1e-3     # the front never drives


def test_low_speed_boost_of_the_internal_poles():
    """int_boost: roll poles x 2.5 below 1.7 v*; off above 2.5 v*, by default and in 'bike'."""
    vs = v_star(PV)
    cfg = EICConfig.preset('bike', params=PAR)
    assert cfg.v_int_lo == pytest.approx(1.7 * vs) and cfg.v_int_hi == pytest.approx(2.5 * vs)
    assert cfg.int_boost == 1.0 and EICConfig().v_int_hi == 0.0
    cfg = EICConfig.preset('bike', params=PAR, int_boost=2.5, steer_filter_tau=0.0)
    with pytest.raises(ControllerError, match='int_boost'):
        EICConfig(int_boost=0.0)
    with pytest.raises(ControllerError, match='v_int_lo < v_int_hi'):
        EICConfig(v_int_lo=3.0, v_int_hi=2.0)
    # internal_control with k_int: the poles times k_int (a1 k^2, a2 k)
    args = (0.02, 0.1, 0.05, 2.0, 0.05 * 2.0 / PAR.l, 0.0, 0.01, 0.0, 0.0, 0.0)
    g = cfg.gains
    g2 = EICGains(g.b1, g.b2, g.b3, 4.0 * g.a1, 2.0 * g.a2, g.beta)
    assert internal_control(*args, g, PV, 2.0) == pytest.approx(internal_control(*args, g2, PV))
    assert internal_control(*args, g, PV, 1.0) == internal_control(*args, g, PV)
    # the step: below v_int_lo the boosted gains, above v_int_hi the gains as given
    ref = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    g25 = EICGains(g.b1, g.b2, g.b3, 6.25 * g.a1, 2.5 * g.a2, g.beta)
    boosted = dataclasses.replace(cfg, gains=g25, v_int_hi=0.0)
    for v, same_as in ((1.5 * vs, boosted), (2.6 * vs, dataclasses.replace(cfg, v_int_hi=0.0))):
        x = BikeState(0.0, 0.0, 0.0, 0.02, 0.1, v, 0.0, 0.05)
        ref[1, 0] = v
        out = eic_step(cfg, eic_init(cfg, x), x, ref, 0.01)[1]
        out_ref = eic_step(same_as, eic_init(same_as, x), x, ref, 0.01)[1]
        assert out.u_psi == pytest.approx(out_ref.u_psi, rel=1e-12)


def test_steer_rate_roll_off():
    """The bike preset rolls the steer-rate command off below 3 v*, none above 4 v* or off."""
    vs = v_star(PV)
    cfg = EICConfig.preset('bike', params=PAR)
    assert cfg.steer_filter_tau == 0.03 and EICConfig().steer_filter_tau == 0.0
    assert cfg.v_filter_lo == pytest.approx(3.0 * vs) and cfg.v_filter_hi == pytest.approx(4 * vs)
    with pytest.raises(ControllerError, match='steer_filter_tau'):
        EICConfig(steer_filter_tau=-0.01)
    with pytest.raises(ControllerError, match='v_filter_lo < v_filter_hi'):
        EICConfig(steer_filter_tau=0.03, v_filter_lo=3.0, v_filter_hi=2.0)
    assert cfg.steer_filter_tau_fast == 0.02 and cfg.v_tau_lo == pytest.approx(2.0 * vs)
    with pytest.raises(ControllerError, match='v_tau_lo < v_filter_lo'):
        EICConfig(steer_filter_tau=0.03, steer_filter_tau_fast=0.02, v_tau_lo=3.0,
                  v_filter_lo=2.0, v_filter_hi=4.0)
    with pytest.raises(ControllerError, match='steer_filter_tau_fast'):
        EICConfig(steer_filter_tau_fast=-1.0)
    # from v_filter_lo on, the shorter time constant: one stage of dt / 20 ms = 1/2
    x = BikeState(0.0, 0.0, 0.0, 0.01, 0.0, 3.2 * vs, 0.0, 0.0)
    ref = np.array([[0.0, 0.0], [3.2 * vs, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    st = eic_step(cfg, eic_init(cfg, x), x, ref, 0.01)[0]
    out_off = eic_step(dataclasses.replace(cfg, steer_filter_tau=0.0),
                       eic_init(cfg, x), x, ref, 0.01)[1]
    raw = min(max(out_off.steer_rate, -PAR.steer_rate_max), PAR.steer_rate_max)
    assert st.sr_f1 == pytest.approx(raw / 2.0)
    off = dataclasses.replace(cfg, steer_filter_tau=0.0)
    ref = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    for v in (1.5 * vs, 4.5 * vs):
        x = BikeState(0.0, 0.0, 0.0, 0.01, 0.0, v, 0.0, 0.0)
        ref[1, 0] = v
        st, out = eic_step(cfg, eic_init(cfg, x), x, ref, 0.01)
        out_off = eic_step(off, eic_init(off, x), x, ref, 0.01)[1]
        raw = min(max(out_off.steer_rate, -PAR.steer_rate_max), PAR.steer_rate_max)
        if v < cfg.v_filter_lo:
            # two stages of dt / tau from rest: (1/3)^2 of the clipped command
            assert st.sr_f1 == pytest.approx(raw / 3.0)
            assert out.steer_rate == pytest.approx(raw / 9.0)
        else:
            assert out.steer_rate == out_off.steer_rate and out.omega_sigma == out_off.omega_sigma


def _cte_after(log, traj, t0):
    m = log.col('t') >= t0
    return np.array([traj.closest_point(X, Y).distance
                     for X, Y in zip(log.col('X')[m], log.col('Y')[m])])


@pytest.mark.parametrize('noise', [None, NoiseConfig()], ids=['exact', 'paper_noise'])
def test_closed_loop_40m_circle_at_8ms(noise):
    """From straight running at 8 m/s onto a 40 m circle: converges, roll to the steady one."""
    ref = Circle.tangent_at(0.0, 0.0, 0.0, radius=40.0, speed=8.0)
    x0 = initial_state(PAR, v0=8.0)
    log = run_closed_loop(PAR, EICConfig(params=PAR), x0, 12.0, reference=ref, noise=noise,
                          seed=3)
    assert not log.fallen and log.t_end == pytest.approx(12.0)
    err = np.hypot(log.col('X') - log.col('ref_X'), log.col('Y') - log.col('ref_Y'))
    t = log.col('t')
    assert err.max() < 0.6
    assert err[t > 8.0].max() < (0.05 if noise is None else 0.12)
    # steady roll of the plant on this circle (point mass: atan(v^2/(g R)) = 9.3 deg)
    roll = np.degrees(log.col('phi')[t > 8.0])
    assert np.mean(roll) == pytest.approx(9.0, abs=0.3)
    assert np.std(roll) < (0.05 if noise is None else 0.5)


@pytest.mark.parametrize('noise', [None, NoiseConfig()], ids=['exact', 'paper_noise'])
def test_closed_loop_eq68_path_following_first_20s(noise):
    """Eq. (68) from (0, 40) at 0.1 m/s, beta2 = 100, beta1 = 0.0025: up, <= 0.3 m after 5 s."""
    path = eq68()
    vf = VelocityFieldGains(beta1=0.0025, beta2=100.0)
    x0 = initial_state(PAR, v0=0.1, X=0.0, Y=40.0)
    log = run_closed_loop(PAR, EICConfig(params=PAR), x0, 20.0, path=path, vf_gains=vf,
                          noise=noise, seed=11, record_every=5)
    assert not log.fallen and log.t_end == pytest.approx(20.0)
    cte = _cte_after(log, path, 5.0)
    assert cte.max() < 0.3
    assert np.sqrt(np.mean(cte ** 2)) < 0.15
    assert log.col('v_rx')[-1] > 4.0                 # it got up to speed
    assert np.degrees(np.abs(log.col('phi'))).max() < 25.0


def test_paper_allocation_cannot_realise_a_ry_on_this_plant():
    """'paper' (43): the y row asks the front brake for m a_ry / sigma: unrealisable, falls."""
    ref = Circle.tangent_at(0.0, 0.0, 0.0, radius=40.0, speed=8.0)
    cfg = EICConfig(params=PAR, allocation='paper')
    x0 = initial_state(PAR, v0=8.0)
    st = eic_init(cfg, BikeState(0, 0, 0, 0, 0, 8.0, 0, 0))
    flags = []
    x = BikeState(0.0, 0.0, 0.0, math.radians(5.0), 0.0, 8.0, 0.0, math.radians(3.0))
    for k in range(50):
        st, out = eic_step(cfg, st, x, ref.evaluate(0.01 * k), 0.01)
        flags.append(out.flags)
    assert any(f.a_ry_unrealised for f in flags)
    log = run_closed_loop(PAR, cfg, x0, 8.0, reference=ref)
    assert log.fallen


def test_lock_roll_and_the_roll_margin_bound():
    """lock_roll is the root of (55) with the steer at its stop; the bound keeps its margin."""
    from moto_control.eic import lateral_bound, lock_lateral_accel, lock_roll
    from moto_control.errors import MotoControlError
    p = EICConfig(params=PAR).pt
    S = math.tan(PAR.steer_max) * math.cos(PAR.xi)
    assert lock_roll(0.9 * v_star(p), p) == 0.0           # below v* the lock holds no lean
    for v in (1.5, 2.5, 3.5, 4.5, 6.0, 10.0, 20.0):
        phi = lock_roll(v, p)
        sigma = S / math.cos(phi)                           # (3) at the stop
        assert F_phi(phi, sigma, v, sigma * v / PAR.l, 0.0, p) == pytest.approx(0.0, abs=1e-9)
        A = lock_lateral_accel(v, math.radians(8.0), p)
        if A > 0.0:                                         # the steady turn at A rolls 8 deg less
            phi_m = solve_phi_e(A * PAR.l / v ** 2, v, A / v, 0.0, p, 0.3)
            assert phi_m == pytest.approx(phi - math.radians(8.0), abs=1e-9)
    # Table 1: nothing below 2.21 m/s; eq. (69)'s R = 3.42 m turns need 3.45 m/s or more
    assert lock_lateral_accel(2.2, math.radians(8.0), p) == 0.0
    assert lock_lateral_accel(3.4, math.radians(8.0), p) < 3.4 ** 2 / 3.42
    assert lock_lateral_accel(3.5, math.radians(8.0), p) > 3.5 ** 2 / 3.42
    agile = EICConfig.preset('agile', params=PAR)
    assert agile.lat_limit == 'roll_margin' and agile.speed_axis == 'reference'
    assert lateral_bound(4.0, agile) == pytest.approx(lock_lateral_accel(4.0, agile.roll_margin,
                                                                         p))
    assert lateral_bound(30.0, agile) == agile.a_ry_max             # fast: the a_ry clamp
    default = EICConfig(params=PAR)                                 # R >= l / (0.35 sigma_max)
    assert lateral_bound(4.0, default) == pytest.approx(0.35 * S * 16.0 / PAR.l)
    with pytest.raises(MotoControlError):
        EICConfig.preset('nimble')


@pytest.mark.parametrize('lat_limit', ['roll_margin', 'lock_fraction'])
def test_steady_tight_turn_needs_the_roll_margin_bound(lat_limit):
    """A 4 m circle at 4.5 m/s (5 m/s^2, 28 deg) from its steady turn: held, or lost."""
    R, v = 4.0, 4.5
    sigma = PAR.l / R
    phi = solve_phi_e(sigma, v, sigma * v / PAR.l, 0.0, PV)
    steer = math.atan(sigma * math.cos(phi) / math.cos(PAR.xi))
    ref = Circle.tangent_at(0.0, 0.0, 0.0, radius=R, speed=v)
    log = run_closed_loop(PAR, EICConfig(params=PAR, lat_limit=lat_limit),
                          initial_state(PAR, v0=v, phi=phi, steer=steer), 8.0, reference=ref,
                          noise=NoiseConfig(), seed=3)
    if lat_limit == 'lock_fraction':
        # 0.35 of the lock turns no tighter than 6.2 m: the bound cuts the lean, the bike
        # runs wide, slows and falls
        assert log.fallen or log.flag('accel_limited').mean() > 0.5
        return
    err = np.hypot(log.col('X') - log.col('ref_X'), log.col('Y') - log.col('ref_Y'))
    assert not log.fallen and err[log.col('t') > 5.0].max() < 0.2
    assert not log.flag('steer_angle_limited').any()


# --------------------------------------------------------------------------------------------
# passive front wheel (the pocket bike: rear-wheel drive, steering and rear speed the inputs)
# --------------------------------------------------------------------------------------------
POCKET = load_params('pocket_bike')


@pytest.mark.parametrize('a_rx', [-3.0, -0.5, 0.0, 1.0])
def test_passive_front_allocates_everything_to_the_rear(a_rx):
    """Braking and traction from the rear only: F_fx = 0, no lag drag, F_rx = m Q_x."""
    x = BikeState(0.0, 0.0, 0.0, 0.05, 0.0, 5.0, 0.0, 0.02)
    sigma = sigma_from_steer(x.steer, x.phi, POCKET.xi)
    results = {}
    for passive in (True, False):
        cfg = EICConfig(params=dataclasses.replace(POCKET, front_passive=passive))
        results[passive] = input_transformation(x, sigma, 0.0, 0.0, a_rx, 0.0, 0.0, cfg)
    al, active = results[True], results[False]
    assert al.F_fx == 0.0 and al.lam_fs == 0.0 and al.remark3
    # the same total longitudinal force, all of it at the rear
    rt = math.sqrt(1.0 + sigma * sigma)
    assert al.F_rx == pytest.approx(active.F_rx + rt * active.F_fx, rel=1e-9, abs=1e-9)
    if a_rx < 0.0:
        assert active.F_fx < 0.0 and al.F_rx < active.F_rx      # the rear brakes harder


def test_passive_front_gives_no_front_command():
    """eic_step: omega_f is nan (unused) with a passive front, a number otherwise."""
    ref = Circle.tangent_at(0.0, 0.0, 0.0, radius=10.0, speed=4.0)
    x = BikeState(0.0, 0.0, 0.0, 0.0, 0.0, 4.0, 0.0, 0.0)
    for passive in (True, False):
        cfg = EICConfig(params=dataclasses.replace(POCKET, front_passive=passive))
        _, out = eic_step(cfg, eic_init(cfg, x), x, ref.evaluate(0.0), 0.01)
        assert math.isnan(out.omega_f) == passive
        assert math.isfinite(out.omega_r) and math.isfinite(out.steer_rate)


def test_closed_loop_pocket_bike_circle_with_passive_front():
    """The rear-driven pocket bike holds a 10 m circle at 4 m/s; its front never slips."""
    ref = Circle.tangent_at(0.0, 0.0, 0.0, radius=10.0, speed=4.0)
    log = run_closed_loop(POCKET, EICConfig(params=POCKET), initial_state(POCKET, v0=4.0),
                          8.0, reference=ref)
    assert not log.fallen
    err = np.hypot(log.col('X') - log.col('ref_X'), log.col('Y') - log.col('ref_Y'))
    assert err[log.col('t') > 6.0].max() < 0.05
    assert np.abs(log.col('lam_s_f')).max() < 1e-3


def test_command_delay_holds_the_first_commands_and_changes_the_loop():
    """command_delay = 5: five periods of zero steer rate first; 0 is the undelayed loop."""
    ref = Circle.tangent_at(0.0, 0.0, 0.0, radius=10.0, speed=4.0)
    x0 = initial_state(POCKET, v0=4.0)
    plain = run_closed_loop(POCKET, EICConfig(params=POCKET), x0, 1.0, reference=ref)
    zero = run_closed_loop(POCKET, EICConfig(params=POCKET), x0, 1.0, reference=ref,
                           command_delay=0)
    late = run_closed_loop(POCKET, EICConfig(params=POCKET), x0, 1.0, reference=ref,
                           command_delay=5)
    np.testing.assert_array_equal(plain.col('steer'), zero.col('steer'))
    assert np.all(late.col('steer')[:6] == late.col('steer')[0])    # held until the 6th
    assert plain.col('steer')[2] != plain.col('steer')[0]
    assert not late.fallen


def test_phi_e_slew_limit():
    """roll_rate_max (off in every preset): phi_e and its feedforward move no faster."""
    from moto_control.eic import capsize_rate
    for name in ('pocket_bike', 'table1_racing'):
        assert EICConfig.preset('bike', params=load_params(name)).roll_rate_max == 0.0
    assert EICConfig().roll_rate_max == 0.0 and EICConfig.preset('paper').roll_rate_max == 0.0
    with pytest.raises(ControllerError, match='roll_rate_max'):
        EICConfig(roll_rate_max=-0.5)
    # upright at 8 m/s on a 15 m left curve: the inverter asks a lean step
    cfg = EICConfig.preset('bike', params=PAR, roll_rate_max=0.25 * capsize_rate(PAR))
    v, R = 8.0, 15.0
    x = BikeState(0.0, 0.0, 0.0, 0.0, 0.0, v, 0.0, 0.0)
    for rr, fast in ((cfg.roll_rate_max, False), (0.0, True)):
        c = dataclasses.replace(cfg, roll_rate_max=rr)
        st = eic_init(c, x)
        rates = []
        for k in range(30):
            t = 0.01 * k
            th = v * t / R
            ref = np.array([[R * math.sin(th), R * (1 - math.cos(th))],
                            [v * math.cos(th), v * math.sin(th)],
                            [-v * v / R * math.sin(th), v * v / R * math.cos(th)],
                            [0.0, 0.0], [0.0, 0.0]])
            st_n, out = eic_step(c, st, x, ref, 0.01)
            rates.append(abs(st_n.phi_e - st.phi_e) / 0.01)
            assert abs(out.L_phi_e) <= (rr if rr > 0 else math.inf) + 1e-12
            st = st_n
        if fast:
            assert max(rates) > 1.5 * cfg.roll_rate_max      # unlimited, it steps faster
        else:
            assert max(rates) <= cfg.roll_rate_max * (1 + 1e-9)
            assert max(rates) > 0.99 * cfg.roll_rate_max     # and the limit binds here


def test_upright_start_on_a_curve_in_path_following_with_the_slew():
    """A spline at 6.5 m/s (27 deg of lean) entered upright: falls at 0.72 s, slewed up."""
    from moto_control.eic import capsize_rate
    from moto_control.offline.sweep import run_case
    case = {'bike': 'pocket_bike', 'kind': 'spline', 'mode': 'path_following',
            'entry': 'straight', 'seed': 1971161591, 'duration': 6.0, 'transient': 3.0,
            'spec': {'type': 'waypoints', 'closed': True, 'speed': 6.542588731375194,
                     'points': [[11.65144987572913, 14.401542792104028],
                                [0.3085761360831054, 14.886444836962186],
                                [-14.30219514967825, 6.715634287980998],
                                [-15.338538942475047, -5.220602714322203],
                                [-8.227523749309025, -12.709463714333245],
                                [4.222002510886251, -11.060700161894303],
                                [15.774932668873388, -2.6570729627884213]]}}
    rr = 0.25 * capsize_rate(load_params('pocket_bike'))     # 1.22 rad/s
    row = run_case(dict(case, controller={'roll_rate_max': rr}))
    assert not row['fallen'] and row['t_end'] >= 5.9, row
    assert row['cross_track_max'] < 0.25, row
    without = run_case(case)            # the bike preset: no slew (docs/errata.md)
    assert without['fallen'] and without['t_end'] < 1.5, without
