"""
Lateral behaviour of the multibody plant: counter-steering and the eigenvalues of Fig. 12.

Sign conventions (ISO, Nehaoua et al. 2013): phi > 0 leans right, delta > 0 steers left,
tau_r > 0 turns the handlebar left, psi_dot > 0 turns left. Independent checks: the
steady-turn balance tan(phi) = -v psi_dot / g, the mirror symmetry of the response, and the
nonlinear plant's growth of a small disturbance against exp(A t) of the linearisation.
"""

from moto_dynamics.multibody import analysis as ma
from moto_dynamics.multibody import model as mb
from moto_dynamics.stability import linear as ls
import numpy as np
import pytest
from scipy.linalg import expm

S = mb.S


@pytest.fixture(scope='module')
def model():
    return ma.MultibodyModel.load()


@pytest.mark.parametrize('tau', [2.0, -2.0])
def test_countersteer(model, tau):
    r = ma.countersteer_run(model, 15.0, tau)
    assert r['status'] == 0
    sgn = np.sign(tau)
    assert sgn * r['delta_first'] > 0.0  # the bar first turns with the torque
    assert sgn * r['phi_end'] > 0.02  # the bike leans with the torque's sign
    assert sgn * r['delta_end'] < 0.0  # and is steered the other way
    assert sgn * r['psi_dot_end'] < 0.0  # turning into the lean
    # steady turn: tan(phi) ~ v^2 / (g R) (gyroscopic and offset terms: a few percent)
    np.testing.assert_allclose(r['tan_phi'], -r['v_psi_dot_g'], rtol=0.05)


@pytest.fixture(scope='module')
def sweep(model):
    return ma.fig12(model, np.linspace(0.0, 30.0, 61))


def test_fig12_modes_and_crossings(sweep):
    sw, changes, labels = sweep
    assert sorted(set(labels.values())) == ['capsize', 'weave', 'wobble']
    # one stability change in 0-30 m/s: weave becomes stable at 8.084 m/s (0.67 Hz)
    assert len(changes) == 1
    c = changes[0]
    assert labels[c.branch] == 'weave' and c.direction == -1 and c.oscillatory
    np.testing.assert_allclose(c.speed, 8.0844, atol=2e-3)
    np.testing.assert_allclose(c.frequency, 4.197, atol=0.01)
    lam = sw.eigenvalues
    fast = sw.speeds >= 9.0
    for name in ('capsize', 'wobble'):
        j = [b for b, n in labels.items() if n == name][0]
        assert np.all(lam[1:, j].real < 0.0), name  # stable at every speed above standstill
    j_wob = [b for b, n in labels.items() if n == 'wobble'][0]
    hz = np.abs(lam[fast, j_wob].imag) / (2 * np.pi)
    assert np.all((hz > 7.5) & (hz < 10.5))  # wobble: 8-10 Hz
    # at standstill the two inverted-pendulum roots (lean) are real and unstable
    assert np.sum(lam[0].real > 1.0) == 2


def test_linearisation_predicts_the_nonlinear_plant(model):
    # at 5 m/s weave is unstable (+1.64 +- 2.93j); a 1e-5 rad lean grows as exp(A t)
    prob = ma.lateral_problem(model)
    v = 5.0
    A = ls.state_matrix(prob, v)
    x_e, u_e = prob.equilibrium(v)
    dx0 = np.zeros(len(ma.LATERAL_STATES))
    dx0[ma.LATERAL_STATES.index('phi')] = 1e-5
    x0 = x_e.copy()
    x0[list(prob.states)] += dx0
    run = ma.simulate(model, x0, lambda t, x: u_e, 2.0, record_dt=2.0)
    got = run['x'][-1, list(prob.states)] - x_e[list(prob.states)]
    want = expm(A * 2.0) @ dx0
    assert np.linalg.norm(want) > 10 * 1e-5  # it did grow
    np.testing.assert_allclose(got, want, rtol=0, atol=0.01 * np.abs(want).max())
