"""
Physics checks of the Lagrangian plant (Yi and Zhang) with the Table 1 racing motorcycle.

Signs are SAE (x forward, y right, z down): a right turn has sigma > 0, yaw rate > 0 and
roll > 0 (right side down). The plant's roll row does not contain the tyre forces (the contact
points lie on the roll axis), so in a steady turn with phi_dot = 0 and omega_sigma = 0 its roll
balance is exactly the equilibrium equation (55) at the given sigma and yaw rate; tyre side slip
only changes the path radius a little. See test_steady_turns for the numbers.
"""

import dataclasses
import math

from moto_dynamics.lagrangian.model import evaluate, initial_state, LagrangianPlant, OUT, S
from moto_dynamics.params import load_params
import numpy as np
import pytest
from scipy.optimize import brentq, fsolve

PARAMS = load_params('table1_racing')
P_ARR = PARAMS.to_array()
M, G, B_CG, L, H = PARAMS.m, PARAMS.g, PARAMS.b, PARAMS.l, PARAMS.h
F_FZ0 = M * G * B_CG / L            # static front load, eq. (32)
F_RZ0 = M * G * (L - B_CG) / L      # static rear load


def _eval(x, u):
    """Return (dx, out) of the plant at state ``x`` and input ``u``."""
    dx = np.empty(len(S))
    out = np.empty(len(OUT))
    evaluate(np.asarray(x, dtype=float), np.asarray(u, dtype=float), P_ARR, dx, out)
    return dx, out


def _rolling(v):
    """Return the wheel speed [rad/s] that rolls freely at ``v`` [m/s]."""
    return v / PARAMS.r


# --------------------------------------------------------------------------------------------
# load transfer, eq. (32)
# --------------------------------------------------------------------------------------------
def test_normal_loads_always_sum_to_the_weight():
    """Check F_fz + F_rz = m g at random states (no wheel lift within the range used)."""
    rng = np.random.default_rng(1)
    for _ in range(200):
        x = initial_state(PARAMS, v0=rng.uniform(0.0, 30.0), phi=rng.uniform(-0.8, 0.8),
                          steer=rng.uniform(-0.4, 0.4))
        x[S.phi_dot] = rng.uniform(-1, 1)
        x[S.v_ry] = rng.uniform(-0.5, 0.5)
        x[S.lam_g_f:S.lam_g_r + 1] = rng.uniform(-0.2, 0.2, 2)
        x[S.omega_f] *= rng.uniform(0.8, 1.0)
        x[S.omega_r] *= rng.uniform(0.8, 1.2)
        x[S.a_Gx] = rng.uniform(-8.0, 8.0)
        _, out = _eval(x, [rng.uniform(-1, 1), 50.0, 50.0])
        assert out[OUT.F_fz] + out[OUT.F_rz] == pytest.approx(M * G, rel=1e-12)


@pytest.mark.parametrize('a_gx', [-6.0, -2.0, 0.0, 2.0, 5.0])
def test_acceleration_moves_load_to_the_rear(a_gx):
    """Check (32): with the lagged a_Gx set, rear load changes by +m h a / l, front by -."""
    x = initial_state(PARAMS, v0=10.0)
    x[S.a_Gx] = a_gx
    _, out = _eval(x, [0.0, _rolling(10.0), _rolling(10.0)])
    assert out[OUT.F_rz] - F_RZ0 == pytest.approx(M * H * a_gx / L, abs=1e-9)
    assert out[OUT.F_fz] - F_FZ0 == pytest.approx(-M * H * a_gx / L, abs=1e-9)


def _braking_run(front):
    """Brake from 15 m/s for 1.5 s at about 5 % slip on one wheel; return samples after 0.3 s."""
    pl = LagrangianPlant(PARAMS, initial_state(PARAMS, v0=15.0))
    rows = []
    for k in range(150):
        v = pl.x[S.v_rx]
        if front:
            u = [0.0, 0.95 * _rolling(v), _rolling(v)]
        else:
            u = [0.0, PARAMS.omega_max, 0.95 * _rolling(v)]
        pl.step(u, 0.01)
        o = pl.outputs()
        if pl.t >= 0.3:
            rows.append((pl.x[S.v_rx], pl.x[S.a_Gx], o['a_Gx_true'], o['F_fz'], o['F_rz'],
                         o['F_fx'], o['F_rx'], o['v_rx_dot']))
    assert pl.status == 0 and pl.x[S.phi] == 0.0
    return np.array(rows)


@pytest.mark.parametrize('front', [False, True], ids=['rear_brake', 'front_brake'])
def test_braking_moves_load_to_the_front(front):
    """Check braking gives a_Gx < 0, the front load rises, and (32) holds with the true a_Gx."""
    v, a_lag, a_true, f_fz, f_rz, f_fx, f_rx, v_dot = _braking_run(front).T
    assert np.all(a_lag < -1.0) and np.all(a_true < -1.0)
    assert np.all(f_fz > F_FZ0 + M * H * 1.0 / L)
    assert np.allclose(f_fz + f_rz, M * G, rtol=1e-12)
    # (32) exactly with the lagged state, and with the true acceleration of G up to the lag:
    # a first-order lag of time constant tau trails a ramp by tau * da/dt
    assert np.allclose(f_fz, M * G * B_CG / L - M * H * a_lag / L, rtol=1e-12)
    f_fz_32 = M * G * B_CG / L - M * H * a_true / L
    a_rate = np.max(np.abs(np.gradient(a_true, 0.01)))
    lag_bound = M * H / L * PARAMS.tau_lt * a_rate
    assert np.max(np.abs(f_fz - f_fz_32)) <= 1.2 * lag_bound + 0.5
    assert np.max(np.abs(f_fz - f_fz_32)) < 0.005 * M * G
    # straight and upright, G accelerates like C2 and Newton's law holds along x
    assert np.allclose(a_true, v_dot, rtol=1e-12, atol=1e-12)
    assert np.allclose(M * a_true, f_fx + f_rx - PARAMS.C_d * v * np.abs(v), rtol=1e-9,
                       atol=1e-6)


def test_free_rolling_front_wheel_does_not_drive():
    """
    Check an unbraked front wheel gives no more than a wheel-inertia force while braking.

    The front wheel cannot drive (Sec. 3.3 and the plant's docstring: it only brakes). Free
    rolling, its longitudinal force is only what spins it down, I_w a / r^2, a few per cent of
    m a for any real wheel (I_w / r^2 = 6.7 kg for I_w = 0.6 kg m^2). The plant's first-order
    wheel-speed loop lags the falling free-rolling speed, so the front wheel turns faster
    than it rolls and pushes the bike forward.
    """
    v, _, a_true, _, _, f_fx, f_rx, _ = _braking_run(front=False).T
    inertial = M * np.abs(a_true)
    assert np.max(f_fx / inertial) < 0.05, (
        f'free-rolling front wheel drives with up to {np.max(f_fx):.0f} N while the bike '
        f'decelerates with m a = {np.max(inertial):.0f} N (rear brakes {np.min(f_rx):.0f} N)')


# --------------------------------------------------------------------------------------------
# straight running
# --------------------------------------------------------------------------------------------
def test_straight_running_converges_to_the_wheel_speed():
    """Check a constant wheel speed gives v_rx = omega r / (1 - lam), lam the drag slip."""
    omega = 8.0 / PARAMS.r
    pl = LagrangianPlant(PARAMS, initial_state(PARAMS, v0=5.0))
    pl.step([0.0, omega, omega], 4.0)
    assert pl.status == 0
    v = pl.x[S.v_rx]
    # steady: rear traction = drag, k_x(-lam) = C_d v^2 with the load-scaled stiffness and
    # slip lam = (v - omega r) / v; the front wheel rolls freely (it can only brake)
    k_x = PARAMS.k_lambda * F_RZ0 / PARAMS.F_z0
    v_pred = brentq(lambda vv: vv * (1.0 + PARAMS.C_d * vv * vv / k_x) - omega * PARAMS.r,
                    1.0, 20.0)
    slip = -PARAMS.C_d * v_pred**2 / k_x
    assert v == pytest.approx(v_pred, rel=1e-7)
    assert pl.outputs()['lam_s_r'] == pytest.approx(slip, rel=1e-4)
    assert abs(v - omega * PARAMS.r) / (omega * PARAMS.r) < 1e-3
    assert abs(v - omega * PARAMS.r) == pytest.approx(abs(slip) * v, rel=1e-4)
    o = pl.outputs()
    assert o['F_rx'] == pytest.approx(PARAMS.C_d * v * v, rel=1e-5)
    assert abs(o['F_fx']) < 1e-3
    assert abs(o['v_rx_dot']) < 1e-6
    assert pl.x[S.v_ry] == 0.0 and pl.x[S.phi] == 0.0 and pl.x[S.psi] == 0.0


# --------------------------------------------------------------------------------------------
# steady turns
# --------------------------------------------------------------------------------------------
TURNS = [(v, r) for v in (5.0, 10.0, 15.0) for r in (20.0, 50.0, 100.0)]


def _turn_state(z, sigma):
    """Return the plant state for the steady-turn unknowns ``z`` (speed v last)."""
    phi, v_ry, om_f, om_r, lgf, lgr, a_g, v = z
    x = np.zeros(len(S))
    x[S.phi], x[S.v_rx], x[S.v_ry] = phi, v, v_ry
    x[S.steer] = math.atan(sigma * math.cos(phi) / math.cos(PARAMS.xi))   # sigma, eq. (3)
    x[S.omega_f], x[S.omega_r] = om_f, om_r
    x[S.lam_g_f], x[S.lam_g_r] = lgf, lgr
    x[S.a_Gx] = a_g
    return x


def plant_steady_turn(v, radius):
    """
    Find the plant's steady turn at speed v and sigma = l / R by root finding.

    Unknowns: phi, v_ry, both wheel speeds, the two side-slip states and a_Gx; v_rx = v,
    phi_dot = 0, steer rate 0. Equations: phi_ddot, v_rx_dot, v_ry_dot, the front wheel-speed
    loop (commanded at its limit, so it settles at free rolling), the side-slip relaxations
    and the load-transfer lag all vanish; the rear wheel command equals its speed.
    """
    sigma = L / radius

    def residual(z):
        x = _turn_state(list(z) + [v], sigma)
        dx, _ = _eval(x, [0.0, PARAMS.omega_max, z[3]])
        return dx[[S.phi_dot, S.v_rx, S.v_ry, S.omega_f, S.lam_g_f, S.lam_g_r, S.a_Gx]]

    z0 = [math.atan(v * v / (G * radius)), 0.0, _rolling(v), _rolling(v), 0, 0, 0]
    z, info, ier, msg = fsolve(residual, z0, full_output=True, xtol=1e-13)
    assert ier == 1, msg
    x = _turn_state(list(z) + [v], sigma)
    dx, out = _eval(x, [0.0, PARAMS.omega_max, z[3]])
    assert np.max(np.abs(residual(z))) < 1e-8
    return x, dx, out


def roll_equilibrium_55(v, radius):
    """Solve F_phi = 0 of eq. (55) with a_ry = 0 and psi_dot = v / R for phi_e."""
    psi_dot = v / radius

    def f_phi(phi):
        return (G * (math.tan(phi) + B_CG * PARAMS.l_t * psi_dot * math.cos(PARAMS.xi)
                     / (H * v))
                - (1.0 - H * psi_dot * math.sin(phi) / v) * psi_dot * v)

    return brentq(f_phi, -1.5, 1.5, xtol=1e-15)


@pytest.mark.parametrize('v, radius', TURNS)
def test_steady_turns(v, radius):
    """Check the plant's steady roll against (55), tan phi ~ v^2/(g R), and the SAE signs."""
    x, dx, out = plant_steady_turn(v, radius)
    phi = x[S.phi]
    # SAE: right turn, sigma > 0 -> yaw rate > 0 and roll > 0 (right side down)
    assert out[OUT.sigma] == pytest.approx(L / radius, rel=1e-12)
    assert out[OUT.psi_dot] == pytest.approx(v / radius, rel=1e-12) and out[OUT.psi_dot] > 0
    assert phi > 0.0
    assert x[S.v_ry] < 0.0                          # C2 slides outwards (left) in a right turn
    assert out[OUT.sat_f] == 0.0 and out[OUT.sat_r] == 0.0
    # (55) at the same sigma and yaw rate: identical physics, so agreement to round-off
    phi_e = roll_equilibrium_55(v, radius)
    assert phi == pytest.approx(phi_e, abs=1e-9)
    # (55) written with the radius the contact C2 really runs on (its side slip v_ry lengthens
    # it by sqrt(1 + (v_ry/v)^2)): the tyre-slip effect (55) neglects is below 0.01 rad
    r_path = math.hypot(v, x[S.v_ry]) / out[OUT.psi_dot]
    phi_path = roll_equilibrium_55(v, r_path)
    assert abs(phi - phi_path) < 0.01
    assert abs(phi - phi_path) < 2e-4          # the actual difference, reported in errata.md
    # point-mass lean tan phi = v^2/(g R), reduced by the trail term b l_t c_xi / (h R) and
    # by G running on the inner radius R - h s_phi: both make the lean smaller
    trail = B_CG * PARAMS.l_t * math.cos(PARAMS.xi) / (H * radius)
    inner = H * math.sin(phi) * v * v / (G * radius**2)
    gap = v * v / (G * radius) - math.tan(phi)
    assert gap > 0.0
    assert abs(gap - trail) <= inner + 1e-9
    assert gap == pytest.approx(trail + inner, abs=1e-9)
    # the tyres carry the centripetal force: (sigma F_fx + F_fy)/rt + F_ry = m e sigma v^2/l
    sigma = out[OUT.sigma]
    rt = math.sqrt(1.0 + sigma * sigma)
    lateral = (sigma * out[OUT.F_fx] + out[OUT.F_fy]) / rt + out[OUT.F_ry]
    centripetal = M * (1.0 - H * sigma * math.sin(phi) / L) * sigma * v * v / L
    assert lateral == pytest.approx(centripetal, rel=1e-8)


def test_left_turn_mirrors_right_turn():
    """Check sigma < 0 gives the mirrored turn: negative yaw rate and roll."""
    x_r, _, out_r = plant_steady_turn(10.0, 50.0)
    x_l, _, out_l = plant_steady_turn(10.0, -50.0)
    assert out_l[OUT.psi_dot] == pytest.approx(-out_r[OUT.psi_dot], rel=1e-12)
    assert x_l[S.phi] == pytest.approx(-x_r[S.phi], rel=1e-9)
    assert x_l[S.v_ry] == pytest.approx(-x_r[S.v_ry], rel=1e-6)


# --------------------------------------------------------------------------------------------
# capsize, low speed, determinism
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize('phi0', [0.01, -0.01])
def test_upright_bike_capsizes_towards_its_lean(phi0):
    """Check at 3 m/s with fixed zero steer |phi| grows monotonically and the bike falls."""
    v = 3.0
    pl = LagrangianPlant(PARAMS, initial_state(PARAMS, v0=v, phi=phi0))
    t, phi = [0.0], [phi0]
    while not pl.fallen and pl.t < 5.0:
        pl.step([0.0, _rolling(v), _rolling(v)], 0.005)
        t.append(pl.t)
        phi.append(pl.x[S.phi])
        assert np.all(np.isfinite(pl.x))
    t, phi = np.array(t), np.array(phi)
    assert np.all(np.sign(phi) == np.sign(phi0))      # falls to the side it leans to
    assert np.all(np.diff(np.abs(phi)) > 0.0)
    assert pl.status == 1 and pl.fallen
    assert abs(phi[-1]) > PARAMS.roll_limit
    assert abs(phi[-2]) <= PARAMS.roll_limit
    assert pl.step([0.0, 0.0, 0.0], 0.1) == 0           # integration has stopped
    # linear phase: the tyres hold the contact line, so the bike is an inverted pendulum
    # about the ground with inertia m h^2 + I_x
    lin = (np.abs(phi) > 0.02) & (np.abs(phi) < 0.1)
    rate = np.polyfit(t[lin], np.log(np.abs(phi[lin])), 1)[0]
    pinned = math.sqrt(M * G * H / (M * H * H + PARAMS.I_x))
    assert rate == pytest.approx(pinned, rel=0.1)


def test_low_speed_start_stays_finite():
    """Check the paper's 0.1 m/s start with random small steering-rate commands for 5 s."""
    rng = np.random.default_rng(7)
    pl = LagrangianPlant(PARAMS, initial_state(PARAMS, v0=0.1))
    while pl.t < 5.0 - 1e-9 and not pl.fallen:
        pl.step([rng.uniform(-0.3, 0.3), _rolling(0.1), _rolling(0.1)], 0.05)
        assert np.all(np.isfinite(pl.x))
        dx, out = _eval(pl.x, pl.u)
        assert np.all(np.isfinite(dx)) and np.all(np.isfinite(out))
        assert abs(pl.x[S.v_rx]) < 2.0
    assert pl.status in (0, 1)         # it may fall over (unstable at 0.1 m/s), never NaN


def test_standstill_is_an_exact_equilibrium():
    """Check v = 0 exactly: derivatives are finite; upright and unsteered nothing moves."""
    x0 = initial_state(PARAMS, v0=0.0)
    dx, out = _eval(x0, [0.0, 0.0, 0.0])
    assert np.all(dx == 0.0) and np.all(np.isfinite(out))
    pl = LagrangianPlant(PARAMS, x0)
    pl.step([0.0, 0.0, 0.0], 1.0)
    assert pl.status == 0 and np.array_equal(pl.x, x0)
    # leaned and steering at standstill: it falls, but stays finite
    pl = LagrangianPlant(PARAMS, initial_state(PARAMS, v0=0.0, phi=0.01, steer=0.1))
    pl.step([0.3, 0.0, 0.0], 3.0)
    assert pl.status == 1 and np.all(np.isfinite(pl.x))


def _scripted_run():
    """Run the plant through a fixed random input sequence; return states and outputs."""
    rng = np.random.default_rng(3)
    pl = LagrangianPlant(PARAMS, initial_state(PARAMS, v0=6.0, phi=0.002))
    states, outs = [], []
    for _ in range(60):
        u = [rng.uniform(-0.5, 0.5), rng.uniform(15, 25), rng.uniform(15, 25)]
        pl.step(u, 0.02)
        states.append(pl.x.copy())
        outs.append(pl.outputs()['_out'].copy())
    return np.array(states), np.array(outs)


def test_runs_are_bit_identical():
    """Check two runs with the same inputs give bit-identical states and outputs."""
    s1, o1 = _scripted_run()
    s2, o2 = _scripted_run()
    assert np.array_equal(s1, s2) and np.array_equal(o1, o2)
    assert not np.array_equal(s1[0], s1[-1])


# --------------------------------------------------------------------------------------------
# passive front wheel (front_passive: the pocket bike, rear-wheel drive only)
# --------------------------------------------------------------------------------------------
POCKET = load_params('pocket_bike')


def _pocket_run(params, u_front, rear_factor, v0=5.0, T=1.0):
    """Run straight for T s with the rear at rear_factor x rolling; return (plant, outputs)."""
    pl = LagrangianPlant(params, initial_state(params, v0=v0))
    rows = []
    for _ in range(int(round(T / 0.01))):
        v = pl.x[S.v_rx]
        pl.step([0.0, u_front, rear_factor * v / params.r], 0.01)
        rows.append(pl.outputs())
    return pl, rows


def test_pocket_bike_declares_a_passive_front():
    """The pocket-bike set is rear-wheel driven (Yi and Zhang, Fig. 1); table1_racing is not."""
    assert POCKET.front_passive is True and PARAMS.front_passive is False
    assert POCKET.to_array()[-1] == 1.0 and P_ARR[-1] == 0.0


@pytest.mark.parametrize('rear_factor', [1.0, 0.97, 1.03], ids=['coast', 'brake', 'drive'])
def test_passive_front_rolls_freely(rear_factor):
    """Coasting, rear braking or driving: front slip ~ 0, front force ~ 0, spin = rolling."""
    pl, rows = _pocket_run(POCKET, 0.0, rear_factor)       # front command: full brake
    assert pl.status == 0
    for o in rows[10:]:
        assert abs(o['lam_s_f']) < 1e-4
        assert abs(o['F_fx']) < 1e-3 * POCKET.m * POCKET.g
        assert o['omega_f_target'] * POCKET.r == pytest.approx(o['v_fxw'], rel=1e-12)
    assert pl.x[S.omega_f] * POCKET.r == pytest.approx(pl.x[S.v_rx], rel=1e-4)


def test_front_commands_have_no_effect_on_a_passive_front():
    """Any front command (full brake, half, none) gives a bit-identical run."""
    runs = [_pocket_run(POCKET, u_f, 0.98)[0].x for u_f in (0.0, 10.0, POCKET.omega_max)]
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(runs[0], runs[2])
    # the same bike with a front brake stops much faster on the full-brake command
    braked = _pocket_run(dataclasses.replace(POCKET, front_passive=False), 0.0, 0.98)
    assert braked[0].x[S.v_rx] < runs[0][S.v_rx] - 1.0
