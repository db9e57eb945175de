"""
Nehaoua et al. (2013), Sec. 5.1, on the multibody plant: straight-running trim, three brake runs.

References: the moment balance of eq. (60) (corrected, docs/errata.md) at the static geometry
(rigid suspensions, as printed) and at the deflected geometry plus the wheels' spin inertia,
and the figures quoted in the text (0.4 g, no rear lift).
"""

from moto_dynamics.multibody import analysis as ma
from moto_dynamics.multibody import model as mb
import numpy as np
import pytest

S = mb.S


@pytest.fixture(scope='module')
def model():
    return ma.MultibodyModel.load()


@pytest.fixture(scope='module')
def runs(model):
    stab = ma.RollStabiliser()
    return {name: ma.braking_run(model, tf, tr, roll0=0.01, stabiliser=stab)
            for name, (tf, tr) in ma.BRAKE_SCENARIOS.items()}


def test_trim_holds_straight_running(model):
    x0, u0 = ma.trim_straight(model, 0.0)
    x, u = ma.trim_straight(model, 20.0)
    # no drag or rolling resistance in the plant: zero drive torque, static sag at any speed
    assert abs(u[1]) < 1e-6
    np.testing.assert_allclose(x[S.z:S.mu + 1], x0[S.z:S.mu + 1], atol=1e-9)
    np.testing.assert_allclose(x[S.zeta_r_dot] * model.params.rho_r, 20.0, rtol=1e-9)
    run = ma.simulate(model, x, lambda t, xx: u, 1.0, record_dt=0.5)
    assert run['status'] == 0
    np.testing.assert_allclose(run['x'][-1, S.v_x], 20.0, atol=1e-9)
    np.testing.assert_allclose(run['x'][-1, S.z:S.mu + 1], x[S.z:S.mu + 1], atol=1e-9)
    fz = run['out'][-1, [mb.OUT.Fz_f, mb.OUT.Fz_r]]
    np.testing.assert_allclose(fz, ma.eq60_loads(model, x, 0.0), rtol=1e-6)


@pytest.mark.parametrize('name', list(ma.BRAKE_SCENARIOS))
def test_load_transfer_matches_eq60(runs, name):
    r = runs[name]
    assert r['status'] == 0
    assert r['phi_max'] < 0.0105  # the roll stabiliser holds the 0.01 rad start lean
    # the braking force is the deceleration of the whole mass (Newton, whole bike)
    np.testing.assert_allclose(r['F_B'], 216.97 * r['decel'], rtol=2e-3)
    # eq. (60) at the deflected geometry plus the wheels' spin inertia: within 8 N (the tyre
    # forces act at the penetrated contact point, ~1 cm below the road; not in eq. 60)
    assert abs(r['Fz_f'] - (r['deflected'][0] + r['spin'])) < 8.0
    assert abs(r['Fz_f'] + r['Fz_r'] - sum(r['static'])) < 0.5
    # rigid (60) as printed: the simulated transfer exceeds it by the suspension and spin
    # effects, 3.8 % (rear), 10.1 % (front), 7.3 % (70/30)
    rigid = r['rigid'][0] - r['static'][0]
    excess = (r['Fz_f'] - r['static'][0]) / rigid - 1.0
    assert 0.0 < excess < 0.12


def test_rear_brake(runs):
    r = runs['rear']
    # -600 N m locks the rear wheel; the skidding tyre gives 0.34 g (paper: about 0.4 g)
    assert r['rear_slip'] < -0.9
    assert 0.30 < r['decel_g'] < 0.40
    assert r['Fz_r_min'] > 400.0  # no rear lift (paper: about 600 N)
    assert 740.0 < r['Fz_r'] < 840.0
    assert r['dz'] < 0.0  # P goes down (squat: the brake reaction on the swing arm)


def test_front_brake(runs):
    r = runs['front']
    assert 0.36 < r['decel_g'] < 0.41  # paper: 0.4 g
    assert abs(r['front_slip']) < 0.05
    # the rear keeps ~740 N: eq. (60) forbids the paper's "about 100 N" at this deceleration
    assert r['Fz_r_min'] > 650.0
    assert r['dlam_f'] > 0.02  # the fork dives


def test_split_brakes_harder_than_either(runs):
    r = runs['split_70_30']
    assert r['decel_g'] > max(runs['rear']['decel_g'], runs['front']['decel_g']) + 0.1
    assert r['Fz_r'] < runs['front']['Fz_r']
