"""
The compiled multibody plant against its straightforward numpy reference.

:mod:`moto_dynamics.multibody.model` computes ``(dJ/dt) vartheta`` analytically on preallocated
scratch; :mod:`moto_dynamics.multibody.reference` is the original formulation (central difference
of
the Jacobians, plain numpy). At random states, far from trim, both agree to the reference's
finite-difference error, and the kinematics agree to rounding.
"""

from moto_dynamics.multibody import model as mb
from moto_dynamics.multibody import reference as ref
from moto_dynamics.multibody.params import load_multibody_params
import numpy as np
import pytest


@pytest.fixture(scope='module')
def packed():
    params, front, rear = load_multibody_params('nehaoua_2013')
    return mb.pack(params, front, rear)


def _random_states(n, seed=7):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        x = mb.initial_state(rng.uniform(0.0, 30.0))
        x[2:11] += rng.normal(0.0, 0.1, 9)
        x[3] = rng.uniform(-0.05, 0.05)
        x[7] = rng.uniform(-0.05, 0.1)
        x[11:22] += rng.normal(0.0, 1.0, 11)
        x[22:26] = rng.normal(0.0, 0.05, 4)
        yield x, rng.normal(0.0, 50.0, 4)


def _kin(fn, x, p):
    arrays = (np.full((6, 3, 11), np.nan), np.full((6, 3, 11), np.nan), np.zeros((6, 3, 3)),
              np.zeros((6, 3)), np.zeros((2, 5, 3)), np.zeros(3))
    fn(x[3], x[4], x[5], x[6], x[7], x[8], p, *arrays)
    return arrays


def test_kinematics_matches_reference(packed):
    p, _, _ = packed
    for x, _ in _random_states(20):
        for a, b in zip(_kin(mb.kinematics, x, p), _kin(ref.kinematics, x, p)):
            np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-14)


def test_mass_matrix_matches_reference(packed):
    p, _, _ = packed
    for x, _ in _random_states(20):
        np.testing.assert_allclose(mb.mass_matrix(x, p), ref.mass_matrix(x, p), rtol=1e-13,
                                   atol=1e-12)


def test_evaluate_matches_reference(packed):
    p, cf, cr = packed
    worst = 0.0
    for x, u in _random_states(40):
        dx, out = np.empty(mb.NX), np.empty(len(mb.OUTPUT_NAMES))
        dx_r, out_r = np.empty(mb.NX), np.empty(len(mb.OUTPUT_NAMES))
        mb.evaluate(x, u, p, cf, cr, dx, out)
        ref.evaluate(x, u, p, cf, cr, dx_r, out_r)
        np.testing.assert_allclose(out, out_r, rtol=1e-12, atol=1e-9)
        worst = max(worst, float(np.max(np.abs(dx - dx_r) / (1.0 + np.abs(dx_r)))))
    # the reference's central difference carries ~1e-9 of rounding at these rates
    assert worst < 2e-8


def test_rk4_reuses_scratch_consistently(packed):
    p, cf, cr = packed
    x0 = mb.initial_state(12.0, phi=0.02, delta_dot=0.3)
    u = np.array([1.0, 20.0, 0.0, 0.0])
    x1, n1, s1 = mb.rk4_integrate(x0, u, p, cf, cr, 1e-3, 200)
    xa, _, _ = mb.rk4_integrate(x0, u, p, cf, cr, 1e-3, 100)
    xb, _, _ = mb.rk4_integrate(xa, u, p, cf, cr, 1e-3, 100)
    assert (n1, s1) == (200, 0)
    np.testing.assert_array_equal(x1, xb)
    dx = np.empty(mb.NX)
    mb.evaluate(x1, u, p, cf, cr, dx, np.empty(len(mb.OUTPUT_NAMES)))
    np.testing.assert_array_equal(dx, mb.rhs(0.0, x1, u, p, cf, cr))
