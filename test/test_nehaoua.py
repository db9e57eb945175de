"""
Nehaoua et al. (2013) rider controllers (Sec. 5) on the multibody plant.

Symbolic checks of eqs. (57)-(59) and (62)-(64), the linearised model (61) against the plant,
the speed-profile run 5 -> 23 m/s (Figs. 6-7) and the cornering run (Figs. 13-14).
"""

import math

from moto_control import nehaoua as nh
from moto_dynamics.multibody import analysis as ma
from moto_dynamics.multibody import model as mb
from moto_dynamics.stability import linear as ls
import numpy as np
import pytest
import sympy as sp

S = mb.S


@pytest.fixture(scope='module')
def model():
    return ma.MultibodyModel.load()


@pytest.fixture(scope='module')
def lateral(model):
    return nh.LateralModel.from_plant(model)


@pytest.fixture(scope='module')
def speed_run(model, lateral):
    return nh.speed_profile_run(model, lateral=lateral)


@pytest.fixture(scope='module')
def corner_run(model, lateral):
    return nh.cornering_run(model, lateral=lateral)


# ----------------------------------------------------------------------------- algebra
def test_eq57_follows_from_eq56_without_slip():
    """(56) with v_x = rho_r zeta_r_dot = rho_f zeta_f_dot gives (57); F_yf sin(delta) cancels."""
    m, iyf, iyr, rf, rr = sp.symbols('m i_yf i_yr rho_f rho_r', positive=True)
    vxd, vy, psid, fyf, dl, tbf, tbr, td = sp.symbols(
        'v_x_dot v_y psi_dot F_yf delta tau_bf tau_br tau_D', real=True)
    # wheel equations of (56) solved for the longitudinal forces, zeta_ddot = v_x_dot / rho
    fxf = (tbf - iyf * vxd / rf) / rf + fyf * sp.sin(dl)
    fxr = (td + tbr - iyr * vxd / rr) / rr
    chassis = m * (vxd - vy * psid) - (fxf + fxr - fyf * sp.sin(dl))
    sol = sp.solve(chassis, vxd)[0]
    mod = nh.SpeedModel(*sp.symbols('m i_yf i_yr rho_f rho_r', positive=True))
    assert sp.simplify(sol - mod.v_x_dot(td, tbf, tbr, vy, psid)) == 0


def test_speed_lyapunov_derivative_is_negative_definite():
    """(57) with (59): V = m_eq e^2/2 has V_dot = -k_x e^2, e_dot = -(k_x/m_eq) e."""
    m, iyf, iyr, rf, rr, kx = sp.symbols('m i_yf i_yr rho_f rho_r k_x', positive=True)
    e, vy, psid, tbf, tbr, vrefd = sp.symbols('e v_y psi_dot tau_bf tau_br v_ref_dot', real=True)
    m_eq = m + iyf / rf ** 2 + iyr / rr ** 2
    tau_d = rr * (-kx * e - tbf / rf - m * vy * psid + m_eq * vrefd) - tbr        # (59)
    vxd = (tbf / rf + (tau_d + tbr) / rr + m * vy * psid) / m_eq                   # (57)
    e_dot = vxd - vrefd
    assert sp.simplify(m_eq * e * e_dot + kx * e ** 2) == 0                        # (58)
    assert sp.simplify(e_dot + kx / m_eq * e) == 0
    # the numeric controller is the same expression
    mod = nh.SpeedModel(216.97, 0.484, 0.638, 0.324, 0.297)
    ctl = nh.SpeedController(mod, nh.SpeedGains(k_x=300.0))
    val = ctl(10.3, 10.0, 0.7, v_y=0.2, psi_dot=0.1, tau_bf=-20.0, tau_br=-5.0)
    subs = {m: 216.97, iyf: 0.484, iyr: 0.638, rf: 0.324, rr: 0.297, kx: 300.0, e: 0.3,
            vy: 0.2, psid: 0.1, tbf: -20.0, tbr: -5.0, vrefd: 0.7}
    assert val == pytest.approx(float(tau_d.subs(subs)), rel=1e-12)
    assert mod.v_x_dot(val, -20.0, -5.0, 0.2, 0.1) - 0.7 == pytest.approx(-300.0 / mod.m_eq
                                                                          * 0.3, rel=1e-12)


def test_backstepping_lyapunov_derivative():
    """(62)-(64): V = (e^2 + z^2)/2; printed law V_dot = -k_phi e^2 + e z - k_z z^2."""
    kp, kz = sp.symbols('k_phi k_z', positive=True)
    e, z, a3x, b3, ref_d, ref_dd = sp.symbols('e z a3x B_3 ref_d ref_dd', real=True)
    # phi_dot = z + beta, beta = -k_phi e + phi_ref_dot  (64)
    phi_d = z - kp * e + ref_d
    e_dot = phi_d - ref_d
    beta_dot = -kp * e_dot + ref_dd
    for cross in (0, 1):
        tau = (-kz * z - a3x + beta_dot - cross * e) / b3                           # (63)
        z_dot = (a3x + b3 * tau) - beta_dot                                          # (62)
        v_dot = sp.expand(e * e_dot + z * z_dot)
        target = -kp * e ** 2 - kz * z ** 2 + (1 - cross) * e * z
        assert sp.simplify(v_dot - target) == 0
    # printed law: negative definite iff the quadratic form's determinant k_phi k_z - 1/4 > 0
    hess = sp.Matrix([[-kp, sp.Rational(1, 2)], [sp.Rational(1, 2), -kz]])
    assert sp.simplify(hess.det() - (kp * kz - sp.Rational(1, 4))) == 0
    g = nh.RollGains()
    assert 4 * g.k_phi * g.k_z > 1


def test_reference_roll_derivatives_match_sympy():
    """TurnReference: phi_ref = -atan(v^2 kappa/g) and its two time derivatives."""
    t = sp.symbols('t')
    v = 12 + 3 * sp.sin(t)
    k = sp.Rational(1, 80) * sp.cos(2 * t)
    phi = -sp.atan(v ** 2 * k / 9.81)
    ref = nh.TurnReference(
        lambda tt: tuple(float(sp.diff(k, t, n).subs(t, tt)) for n in range(3)),
        lambda tt: tuple(float(sp.diff(v, t, n).subs(t, tt)) for n in range(3)), 9.81)
    for tt in (0.3, 1.1, 2.0):
        got = ref(tt)
        want = [float(sp.diff(phi, t, n).subs(t, tt)) for n in range(3)]
        assert got == pytest.approx(want, rel=1e-10, abs=1e-14)
    assert nh.steady_turn_roll(15.0, 0.01) == pytest.approx(-math.atan(2.25 / 9.81))


def test_profiles_are_smooth_and_hit_their_ends():
    prof = nh.SpeedProfile()
    assert prof(0.0) == (5.0, 0.0, 0.0) and prof(30.0)[0] == 23.0
    ts = np.linspace(0.0, 20.0, 20001)
    v = np.array([prof(t)[0] for t in ts])
    vd = np.array([prof(t)[1] for t in ts])
    assert np.gradient(v, ts) == pytest.approx(vd, abs=1e-3)
    assert vd.min() >= 0.0  # monotone: the "deceleration phase" is the acceleration ending


# ----------------------------------------------------------------------------- model (61)
def test_lateral_model_from_plant(model, lateral):
    """B_3 > 0 (torque leans right at once), constant (mass matrix); weave below 8.08 m/s."""
    a5, b5 = lateral.at(5.0)
    a15, b15 = lateral.at(15.0)
    assert b5[2] > 0.0 and b5[2] == pytest.approx(b15[2], rel=1e-6)
    assert b5[4] == 0.0 and b5[5] == 0.0
    # kinematic rows: d phi/dt = phi_dot, d delta/dt = delta_dot
    assert a15[4] == pytest.approx([0, 0, 1, 0, 0, 0], abs=1e-6)
    assert a15[5] == pytest.approx([0, 0, 0, 1, 0, 0], abs=1e-6)
    # residualising the tyre lags keeps the slow modes: weave unstable at 5, stable at 15 m/s
    assert np.linalg.eigvals(a5).real.max() > 0.5
    assert np.linalg.eigvals(a15).real.max() < -0.5
    # interpolation is exact at grid points
    a_grid, _ = nh._lateral_matrices(model, 15.0)
    assert a15 == pytest.approx(a_grid, rel=1e-9, abs=1e-9)


def test_roll_loop_stable_on_the_full_linearisation(model, lateral):
    """Law (63) closed on the plant's 8-state linearisation (tyre lags kept): stable 2-32 m/s."""
    ctl = nh.RollController(lateral)
    names = list(nh.LATERAL_STATES) + ['tan_a_f', 'tan_a_r']
    idx = [S[n] for n in names]
    for v in (2.0, 4.0, 8.0, 15.0, 23.0, 32.0):
        x_e, u_e = ma.trim_straight(model, v)
        ja = ls.numeric_jacobian(lambda x: model.f(x, u_e)[0], x_e)[np.ix_(idx, idx)]
        jb = ls.numeric_jacobian(lambda u: model.f(x_e, u)[0], u_e)[idx, 0]
        gain = np.array([ctl(np.eye(6)[j], v, 0.0, 0.0, 0.0) for j in range(6)] + [0.0, 0.0])
        margin = -1.0 if v >= 4.0 else -0.3  # 2 m/s: tyre lags slow, 7 Hz mode -0.49 1/s
        assert np.linalg.eigvals(ja + np.outer(jb, gain)).real.max() < margin, v


# ----------------------------------------------------------------------------- plant runs
def test_speed_profile_run_tracks_5_to_23(model, speed_run):
    """Figs. 6-7: max speed error 2.2 mm/s; the torque is m_eq a rho_r (zero-slip model)."""
    r = speed_run
    assert r['status'] == 0
    v = r['x'][:, S.v_x]
    err = v - r['v_ref']
    assert v[0] == 5.0 and r['v_ref'][-1] == 23.0
    assert np.abs(err).max() < 5e-3
    assert abs(err[-1]) < 1e-4
    prof = nh.SpeedProfile()
    a_max = (prof.v1 - prof.v0) * 1.875 / (prof.t1 - prof.t0)  # quintic step peak slope
    m_eq = nh.SpeedModel.from_params(model.params).m_eq
    assert r['u'][:, 1].max() == pytest.approx(m_eq * a_max * model.params.rho_r, rel=0.02)
    # drive torque needs rear slip > 0 while accelerating; rear load grows (load transfer)
    k = np.argmin(np.abs(r['t'] - 8.0))
    assert r['x'][k, S.kappa_r] > 0.0
    assert r['out'][k, mb.OUT.Fz_r] > r['out'][0, mb.OUT.Fz_r] + 50.0
    # the roll loop holds the bike up through the weave-unstable start
    assert np.abs(r['x'][:, S.phi]).max() <= 0.0101
    assert abs(r['x'][-1, S.phi]) < 1e-4


def test_cornering_run_countersteers_and_reaches_the_reference_roll(model, corner_run):
    """Figs. 13-14, left turn kappa = 0.01 1/m at 15 m/s, phi_ref = -0.2255 rad."""
    r = corner_run
    assert r['status'] == 0
    t, x, tau = r['t'], r['x'], r['u'][:, 0]
    phi_ref = nh.steady_turn_roll(15.0, 0.01, model.params.g)
    early = (t > 1.0) & (t < 1.3)   # first 0.3 s of the turn-in (kappa ramps from 1 s)
    steady = (t > 5.0) & (t < 7.0)
    # counter-steer: torque and steer angle first go right (negative) into a left turn,
    # the bike first yaws right, then leans left
    assert tau[early].max() < 0.0
    assert x[early, S.delta].min() < -1e-3
    assert x[early, S.psi_dot].min() < -5e-3
    # steady turn: steer and yaw to the left, lean left at the reference
    assert x[steady, S.delta].min() > 0.0
    assert x[steady, S.psi_dot].min() > 0.1
    assert np.abs(x[steady, S.phi] - phi_ref).max() < 0.01
    # a real steady turn: tan(-phi) = v psi_dot / g to 3.1 % (point-mass balance; the
    # multibody turn needs slightly more lean), so the path curvature is 3 % below the road's
    v_psi = x[steady, S.v_x] * x[steady, S.psi_dot] / model.params.g
    assert np.tan(-x[steady, S.phi]) == pytest.approx(v_psi, rel=0.05)
    assert np.tan(-x[steady, S.phi]).mean() > v_psi.mean()
    path_kappa = x[steady, S.psi_dot] / x[steady, S.v_x]
    assert path_kappa == pytest.approx(0.01, rel=0.05)
    # speed held, upright again after the turn
    assert np.abs(x[:, S.v_x] - 15.0).max() < 0.05
    assert abs(x[-1, S.phi]) < 2e-3


def test_rear_brake_run_with_the_rider_holding_the_roll(model, lateral):
    """Sec. 5.1 rear -600 N m (rear wheel locks) with (63) holding phi_ref = 0 from 0.01 rad."""
    roll = nh.RollController(lateral)

    def rider(x):
        return roll(nh.lateral_state(x), x[S.v_x], 0.0, 0.0, 0.0)

    r = ma.braking_run(model, *ma.BRAKE_SCENARIOS['rear'], roll0=0.01, stabiliser=rider)
    run = r['run']
    assert r['status'] == 0
    k = np.argmin(np.abs(run['t'] - 2.0))
    assert np.abs(run['x'][k:, S.phi]).max() < 1e-4      # upright before the brakes go on
    assert r['Fz_r_min'] > 0.0                           # no rear lift
    assert 0.3 < r['decel_g'] < 0.4
    assert r['Fz_f'] == pytest.approx(r['rigid'][0], abs=15.0)  # eq. (60), corrected
