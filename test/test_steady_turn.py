"""
Steady turns the plant holds, and consistent starts on a curve.

Module under test: moto_dynamics.lagrangian.steady_turn.

- :func:`steady_state` solves the plant's own equations: every derivative but the pose's is
  ~0, the yaw rate is ``v kappa``, C2's speed is ``v``, and the roll is the root of (55) at the
  turn's sigma and yaw rate (test_plant_physics.py checks (55) against the plant at a given
  sigma). Integrated with the constant commands of :func:`steady_command` the turn holds
  (it is unstable in roll, so over a short time only).
- Signs: SAE ``kappa > 0`` is a right turn (roll, steer, yaw rate > 0); in ``odom`` (ENU) a left
  turn has roll < 0, steer > 0 and yaw rate > 0 (docs/interface.md).
- ``start: from_reference`` on the circle scenario starts in that steady turn, and the
  controller's initial state (``eic_init``) is consistent with it.
"""

import dataclasses
import math

from moto_control.eic import eic_init, EICConfig, sigma_from_steer, solve_phi_e
from moto_control.offline import run_closed_loop, true_bike_state
from moto_control.references.spec import build_reference
from moto_dynamics import frames
from moto_dynamics.errors import SteadyTurnError
from moto_dynamics.lagrangian.model import evaluate, LagrangianPlant, OUT, S
from moto_dynamics.lagrangian.steady_turn import (path_curvature, start_state, steady_command,
                                                  steady_state)
from moto_dynamics.params import load_params
from moto_dynamics.sensors import NoiseConfig
from moto_dynamics.simulator import InitialState, Simulator
from moto_sim_node.logic.scenario import load_scenario
import numpy as np
import pytest

SETS = {name: load_params(name) for name in ('table1_racing', 'pocket_bike')}
SETS['table1_servo'] = dataclasses.replace(SETS['table1_racing'], steer_dynamic=1.0)
SETS['pocket_servo'] = dataclasses.replace(SETS['pocket_bike'], steer_dynamic=1.0)
TURNS = [(8.0, 1.0 / 40.0), (8.0, -1.0 / 40.0), (3.0, 0.1), (15.0, 0.01), (0.5, 0.05)]


def _derivatives(params, x):
    """Return ``(dx, out)`` of the plant at ``x`` under its steady command."""
    dx = np.empty(len(S))
    out = np.empty(len(OUT))
    evaluate(x, steady_command(params, x), params.to_array(), dx, out)
    return dx, out


@pytest.mark.parametrize('name', sorted(SETS))
@pytest.mark.parametrize('v, kappa', TURNS)
def test_steady_state_is_an_equilibrium_of_the_plant(name, v, kappa):
    """All derivatives but the pose's vanish; yaw rate v kappa; speed v; roll = root of (55)."""
    params = SETS[name]
    x = steady_state(params, v, kappa, X=3.0, Y=-2.0, psi=0.4)
    dx, out = _derivatives(params, x)
    assert (x[S.X], x[S.Y], x[S.psi]) == (3.0, -2.0, 0.4)
    assert x[S.phi_dot] == 0.0 and x[S.steer_rate] == 0.0
    assert np.max(np.abs(dx[S.phi:])) < 1e-9, dict(zip(S.__members__, dx))
    assert out[OUT.psi_dot] == pytest.approx(v * kappa, rel=1e-9)
    assert math.hypot(x[S.v_rx], x[S.v_ry]) == pytest.approx(v, rel=1e-12)
    # C2 runs on the circle: |velocity| / yaw rate = 1 / |kappa|
    assert math.hypot(dx[S.X], dx[S.Y]) / abs(dx[S.psi]) == pytest.approx(1 / abs(kappa))
    # SAE signs: kappa > 0 turns right: roll, steer and sigma > 0 at speed; C2 slides out
    assert np.sign(out[OUT.sigma]) == np.sign(kappa) == np.sign(x[S.steer])
    if v >= 3.0:
        assert np.sign(x[S.phi]) == np.sign(kappa) and np.sign(x[S.v_ry]) == -np.sign(kappa)
    # the roll balance is (55) at the turn's sigma and yaw rate (a_ry = 0)
    sigma = sigma_from_steer(x[S.steer], x[S.phi], params.xi)
    phi_55 = solve_phi_e(sigma, x[S.v_rx], out[OUT.psi_dot], 0.0, params.to_array())
    assert x[S.phi] == pytest.approx(phi_55, abs=1e-8)
    # the front wheel rolls freely, the rear holds the drag slip
    assert abs(out[OUT.lam_s_f]) < 1e-9 and out[OUT.lam_s_r] <= 0.0


@pytest.mark.parametrize('name', sorted(SETS))
def test_the_plant_holds_the_steady_turn_with_constant_commands(name):
    """From the steady state with its commands: |dx(0)| tiny, roll within 1e-3 rad for 0.2 s."""
    params = SETS[name]
    v, kappa = 8.0, 1.0 / 40.0
    x0 = steady_state(params, v, kappa)
    u = steady_command(params, x0)
    plant = LagrangianPlant(params, x0)
    rolls, yaw_rates = [], []
    for _ in range(50):                          # 0.5 s in 10 ms periods
        plant.step(u, 0.01)
        o = plant.outputs()
        rolls.append(plant.x[S.phi])
        yaw_rates.append(o['psi_dot'])
    assert plant.status == 0
    assert np.max(np.abs(np.array(rolls[:20]) - x0[S.phi])) < 1e-3
    np.testing.assert_allclose(yaw_rates[:20], v * kappa, rtol=1e-3)
    assert plant.x[S.v_rx] == pytest.approx(x0[S.v_rx], rel=1e-3)


def test_left_turn_mirrors_right_turn():
    """Check kappa -> -kappa mirrors roll, steer, v_ry and the yaw rate; speeds are unchanged."""
    params = SETS['pocket_bike']
    r, l_ = steady_state(params, 6.0, 0.05), steady_state(params, 6.0, -0.05)
    for i in (S.phi, S.steer, S.v_ry, S.lam_g_f, S.lam_g_r):
        assert l_[i] == pytest.approx(-r[i], rel=1e-8, abs=1e-14)
    for i in (S.v_rx, S.omega_f, S.omega_r, S.a_Gx):
        assert l_[i] == pytest.approx(r[i], rel=1e-8, abs=1e-14)


@pytest.mark.parametrize('v, kappa, words', [
    (1.0, 2.0, 'lock'),                          # R = 0.5 m: beyond the steering lock
    (40.0, 0.1, ''),                             # 16 g: beyond the tyres (or the roll limit)
    (0.0, 0.1, 'v > 0'),
])
def test_impossible_turns_are_refused(v, kappa, words):
    """No steady turn: SteadyTurnError (a ValueError) saying why."""
    with pytest.raises(SteadyTurnError) as info:
        steady_state(SETS['table1_racing'], v, kappa)
    assert words in str(info.value)


def test_start_state_on_a_curve_and_on_a_straight():
    """On the path, velocity along its tangent, in the steady turn; upright when straight."""
    params = SETS['table1_racing']
    circle = build_reference({'type': 'circle', 'radius': 40.0, 'speed': 8.0})
    d = frames.planar_derivatives_from_ros(circle.evaluate(0.0))    # the ENU circle in SAE
    v, course, kappa = path_curvature(d)
    assert v == pytest.approx(8.0) and kappa == pytest.approx(-1.0 / 40.0)   # left: SAE < 0
    x = start_state(params, d)
    dx, out = _derivatives(params, x)
    assert (x[S.X], x[S.Y]) == (d[0, 0], d[0, 1])
    assert math.atan2(dx[S.Y], dx[S.X]) == pytest.approx(course, abs=1e-12)
    assert math.hypot(dx[S.X], dx[S.Y]) == pytest.approx(8.0, rel=1e-12)
    assert out[OUT.psi_dot] == pytest.approx(v * kappa, rel=1e-9)
    assert x[S.phi] < -0.1                                          # SAE left turn
    np.testing.assert_array_equal(x[S.phi:], steady_state(params, v, kappa)[S.phi:])
    upright = start_state(params, d, steady=False)
    assert upright[S.phi] == 0.0 and upright[S.steer] == 0.0 and upright[S.psi] == course
    line = np.array([[1.0, 2.0], [0.0, 5.0], [0.0, 0.0]])
    x = start_state(params, line)
    assert x[S.phi] == 0.0 and x[S.v_rx] == 5.0 and x[S.psi] == pytest.approx(math.pi / 2)


def test_circle_scenario_starts_in_its_steady_left_turn():
    """circle.yaml from_reference: roll < 0, steer > 0, yaw rate > 0 in odom; still at t = 0."""
    sc = load_scenario('circle')
    s = sc.sim_parameters
    initial = InitialState(x=s['x0'], y=s['y0'], yaw=s['yaw0'], v0=s['v0'], roll=s['roll0'],
                           curvature=s['curvature0'])
    sim = Simulator(load_params(sc.plant_params), initial, noise=NoiseConfig.noiseless())
    truth = dict(zip(sim.truth_names, sim.sample().truth))
    assert truth['roll [rad]'] < -0.1                # about -9 deg: v^2 / (g R) = 0.163
    assert truth['steer [rad]'] > 0.0
    assert truth['yaw_rate [rad/s]'] == pytest.approx(8.0 / 40.0, rel=1e-9)
    assert abs(truth['roll_rate [rad/s]']) == 0.0 and abs(truth['roll_accel [rad/s^2]']) < 1e-9
    assert truth['v_ry [m/s]'] < 0.0                 # sliding outwards (right) in a left turn
    # the sim holds the steady command until the first command: still in the turn 0.1 s on
    for _ in range(10):
        sim.advance()
    truth1 = dict(zip(sim.truth_names, sim.sample().truth))
    assert truth1['roll [rad]'] == pytest.approx(truth['roll [rad]'], abs=1e-6)
    assert math.hypot(truth1['x [m]'], truth1['y [m]']) == pytest.approx(40.0, abs=1e-3)
    # the controller starts consistently: its equilibrium roll is the bike's roll
    x = initial.to_sae(sim.params)
    st = eic_init(EICConfig(params=sim.params), true_bike_state(x))
    assert st.phi_e == pytest.approx(x[S.phi], abs=1e-9)


def test_tracking_from_the_steady_turn_starts_without_a_transient():
    """Offline: the circle from its steady turn (x0=None) has no start transient."""
    params = SETS['table1_racing']
    ref = build_reference({'type': 'circle', 'radius': 40.0, 'speed': 8.0})
    ref_sae = type('SAE', (), {'evaluate': staticmethod(
        lambda t: frames.planar_derivatives_from_ros(ref.evaluate(t)))})()
    log = run_closed_loop(params, EICConfig(params=params), None, 3.0, reference=ref_sae)
    assert not log.fallen
    err = np.hypot(log.col('X') - log.col('ref_X'), log.col('Y') - log.col('ref_Y'))
    assert err.max() < 0.05
    phi = log.col('phi')
    assert np.max(np.abs(phi - phi[0])) < math.radians(0.5) and phi[0] < -0.1


@pytest.mark.parametrize('name', sorted(SETS))
def test_newton_finds_the_turn_minpack_finds(name, monkeypatch):
    """
    The damped Newton solve (no scipy import at a node's start) and MINPACK's hybrid method.

    On random speeds and curvatures of each bike (a perturbed plant too): both accept the
    same turns and agree on every state to 1e-9; where Newton gives up, the fallback is
    MINPACK's answer, so steady_state's result is the same turn either way.
    """
    import moto_dynamics.lagrangian.steady_turn as st
    rng = np.random.default_rng(20)
    base = SETS[name]
    newton = st._newton
    agree = 0
    for _ in range(40):
        p = dataclasses.replace(base, h=base.h * rng.uniform(0.8, 1.2),
                                m=base.m * rng.uniform(0.8, 1.2))
        v = rng.uniform(0.5, 20.0)
        kappa = rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-3.0, -0.5)
        results = []
        for solver in (newton, lambda f, z0, max_iter=30: None):
            monkeypatch.setattr(st, '_newton', solver)
            try:
                results.append(st.steady_state(p, v, kappa))
            except SteadyTurnError:
                results.append(None)
        monkeypatch.setattr(st, '_newton', newton)
        a, b = results
        assert (a is None) == (b is None), (v, kappa)
        if a is not None:
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)
            agree += 1
    assert agree >= 10
