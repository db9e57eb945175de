"""
Linear-stability tool and the Meijaard et al. (2007) benchmark bicycle.

Golden values: Table 2 of Meijaard, Papadopoulos, Ruina and Schwab (2007) (matrices to 14
digits, weave speed 4.29238253634111 m/s, capsize speed 6.02426201538837 m/s). The speeds are
found by the generic tool (numeric Jacobian of the first-order model, tracked eigenvalues,
brentq), not by a closed-form formula.
"""

from moto_dynamics.stability import linear as ls
from moto_dynamics.stability import whipple_benchmark as wb
import numpy as np
import pytest


def test_benchmark_matrices_match_table_2():
    mats = wb.benchmark_matrices()
    for key, published in wb.PUBLISHED_MATRICES.items():
        np.testing.assert_allclose(getattr(mats, key), published, rtol=0, atol=1e-10,
                                   err_msg=key)


def test_benchmark_matrices_are_frozen_and_parameters_validated():
    mats = wb.benchmark_matrices()
    with pytest.raises(ValueError):
        mats.M[0, 0] = 1.0
    with pytest.raises(ValueError):
        wb.BenchmarkParameters(m_B=0.0)
    with pytest.raises(ValueError):
        wb.BenchmarkParameters(I_B=((1.0, 0.0, 0.5), (0.0, 1.0, 0.0), (0.4, 0.0, 1.0)))


@pytest.mark.parametrize('method, atol', [('complex', 1e-12), ('central', 1e-7)])
def test_numeric_state_matrix_matches_closed_form(method, atol):
    prob = ls.benchmark_problem()
    prob = ls.StraightRunning(f=prob.f, equilibrium=prob.equilibrium,
                              state_names=prob.state_names, method=method)
    for v in (0.0, 3.0, 4.29, 8.0):
        np.testing.assert_allclose(ls.state_matrix(prob, v), wb.state_matrix(v),
                                   rtol=0, atol=atol * max(1.0, v * v))


@pytest.fixture(scope='module')
def benchmark_sweep():
    prob = ls.benchmark_problem()
    sweep = ls.eigen_sweep(prob, np.linspace(0.0, 10.0, 201))
    return prob, sweep, ls.stability_changes(prob, sweep)


def test_weave_and_capsize_speeds_through_the_generic_tool(benchmark_sweep):
    _, _, changes = benchmark_sweep
    assert len(changes) == 2
    weave, capsize = changes
    assert weave.oscillatory and weave.direction == -1     # weave becomes stable
    assert not capsize.oscillatory and capsize.direction == 1  # capsize becomes unstable
    assert abs(weave.speed - wb.WEAVE_SPEED) < 1e-6
    assert abs(capsize.speed - wb.CAPSIZE_SPEED) < 1e-6
    # the tool is in fact good to rounding on this linear model
    assert abs(weave.speed - wb.WEAVE_SPEED) < 1e-11
    assert abs(capsize.speed - wb.CAPSIZE_SPEED) < 1e-11


def test_benchmark_self_stable_range_and_modes(benchmark_sweep):
    _, sweep, changes = benchmark_sweep
    (lo, hi), = ls.stable_intervals(sweep, changes)
    assert abs(lo - wb.WEAVE_SPEED) < 1e-9 and abs(hi - wb.CAPSIZE_SPEED) < 1e-9
    k = int(np.argmin(np.abs(sweep.speeds - 5.0)))
    groups = ls.mode_groups(sweep, k)
    assert sorted(len(g) for g in groups) == [1, 1, 2]   # capsize, castering; weave pair
    rates = {'phi_dot': 'phi', 'delta_dot': 'delta'}
    capsize, castering = [g[0] for g in groups if len(g) == 1]   # sorted by real part
    assert ls.dominant_states(sweep, k, capsize, 1, rates) == ('phi',)      # mostly lean
    assert ls.dominant_states(sweep, k, castering, 1, rates) == ('delta',)  # mostly steer
    # at v = 0 all four eigenvalues are real: +-3.13 and +-5.53 (inverted pendulum, Fig. 3)
    lam0 = np.sort(sweep.eigenvalues[0].real)
    assert not ls.is_oscillatory(sweep.eigenvalues[0]).any()
    np.testing.assert_allclose(lam0, [-5.53094, -3.13164, 3.13164, 5.53094], atol=1e-4)


def test_tracked_benchmark_branches_are_continuous(benchmark_sweep):
    _, sweep, _ = benchmark_sweep
    lam = sweep.eigenvalues
    step = np.abs(np.diff(lam, axis=0))
    dv = np.diff(sweep.speeds)[0]
    # away from the real->complex merge near 0.68 m/s (sqrt-type), every branch moves
    # less than 4 1/s per m/s
    away = np.abs(sweep.speeds[1:] - 0.684) > 0.1
    assert step[away].max() < 4.0 * dv
    # a coarse sweep tracks to the same branches as the fine one
    coarse = ls.eigen_sweep(ls.benchmark_problem(), sweep.speeds[::5])
    np.testing.assert_allclose(coarse.eigenvalues[1:], lam[::5][1:], atol=1e-9)


def _rotated(v, R):
    return R @ np.diag([v, 1.0 - v, -3.0]) @ R.T


def test_tracking_follows_crossing_eigenvalues():
    R, _ = np.linalg.qr(np.random.default_rng(1).normal(size=(3, 3)))
    speeds = np.linspace(0.0, 1.0, 41)   # the first two eigenvalues cross at 0.5
    pairs = [np.linalg.eig(_rotated(v, R)) for v in speeds]
    # scramble the order the solver returns, as sorting would
    raw = [np.sort_complex(p[0]) for p in pairs]
    vecs = [p[1][:, np.argsort(p[0])] for p in pairs]
    lam, _ = ls.track_modes(speeds, raw, vecs)
    for j in range(3):
        second = np.diff(lam[:, j].real, 2)
        assert np.abs(second).max() < 1e-9, 'a branch swapped at the crossing'
    branches = sorted((lam[0, j].real, lam[-1, j].real) for j in range(3))
    np.testing.assert_allclose(branches, [(-3.0, -3.0), (0.0, 1.0), (1.0, 0.0)], atol=1e-12)


def _analytic_f(x, u, v):
    """Oscillator with damping 2 (v - 1) and a real mode v - 2, plus cubic terms."""
    w2 = 4.0
    return np.array([x[1] + x[0] ** 3,
                     -w2 * x[0] - 2.0 * (v - 1.0) * x[1] + u[0] + x[1] * x[2] ** 2,
                     (v - 2.0) * x[2] + np.sin(x[0]) ** 2])


def _analytic_problem(method='central'):
    return ls.StraightRunning(f=_analytic_f, equilibrium=lambda v: (np.zeros(3), np.zeros(1)),
                              state_names=('a', 'a_dot', 'b'), method=method, name='analytic')


def test_jacobian_against_analytic_system():
    def fun(x):
        return np.array([np.sin(x[0]) * x[1], np.exp(x[1]) + x[2] ** 2, x[0] * x[1] * x[2]])

    x0 = np.array([0.3, -1.2, 2.5])
    exact = np.array([[np.cos(0.3) * -1.2, np.sin(0.3), 0.0],
                      [0.0, np.exp(-1.2), 5.0],
                      [-1.2 * 2.5, 0.3 * 2.5, 0.3 * -1.2]])
    J, err = ls.numeric_jacobian(fun, x0, 'central', return_error=True)
    np.testing.assert_allclose(J, exact, rtol=0, atol=1e-10)
    assert err.max() < 1e-5
    np.testing.assert_allclose(ls.numeric_jacobian(fun, x0, 'complex'), exact, rtol=1e-15,
                               atol=1e-15)
    for method in ('central', 'complex'):
        A = ls.state_matrix(_analytic_problem(method), 1.5)
        np.testing.assert_allclose(A, [[0, 1, 0], [-4, -1, 0], [0, 0, -0.5]], atol=1e-10)


def test_stability_changes_of_analytic_system():
    prob = _analytic_problem()
    sweep = ls.eigen_sweep(prob, np.linspace(0.0, 3.0, 31))
    osc, real = ls.stability_changes(prob, sweep)
    assert osc.oscillatory and osc.direction == -1 and abs(osc.speed - 1.0) < 1e-9
    assert abs(osc.frequency - 2.0) < 1e-7
    assert not real.oscillatory and real.direction == 1 and abs(real.speed - 2.0) < 1e-9
    assert ls.stable_intervals(sweep, (osc, real)) == ((osc.speed, real.speed),)


def test_state_subset_is_checked():
    base = _analytic_problem()
    # b is driven by a but does not act on (a, a_dot): dropping it is fine
    sub = ls.StraightRunning(f=base.f, equilibrium=base.equilibrium,
                             state_names=base.state_names, states=(0, 1))
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(ls.state_matrix(sub, 1.5))),
                               np.sort_complex(np.linalg.eigvals([[0, 1], [-4, -1]])),
                               atol=1e-10)
    # a_dot and a couple both ways: dropping a_dot must fail
    bad = ls.StraightRunning(f=base.f, equilibrium=base.equilibrium,
                             state_names=base.state_names, states=(0, 2))
    with pytest.raises(ValueError, match='couple both ways'):
        ls.state_matrix(bad, 1.5)


def test_plot_is_small_png(tmp_path, benchmark_sweep):
    _, sweep, changes = benchmark_sweep
    path = ls.plot_sweep(sweep, tmp_path / 'b.png', changes=changes, ylim=(-10, 10))
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert path.stat().st_size < 200_000


def test_lagrangian_lateral_block_is_exact():
    prob = ls.lagrangian_problem()
    full = ls.StraightRunning(f=prob.f, equilibrium=prob.equilibrium,
                              state_names=prob.state_names, scale=prob.scale)
    for v in (0.2, 10.0):
        x_e, u_e = prob.equilibrium(v)
        dx = prob.f(x_e, u_e, v)
        assert abs(dx[5]) < 1e-9       # v_rx_dot: drive force trimmed against drag
        lat = np.linalg.eigvals(ls.state_matrix(prob, v))
        every = np.linalg.eigvals(ls.state_matrix(full, v))
        for z in lat:
            assert np.min(np.abs(every - z)) < 1e-6 * max(1.0, abs(z))


@pytest.mark.parametrize('steer_free', [False, True])
def test_lagrangian_linearisation_predicts_nonlinear_roll_divergence(steer_free):
    """The largest eigenvalue is the growth rate of a small roll disturbance in the plant."""
    from dataclasses import replace

    from moto_dynamics.lagrangian.model import rk4_integrate, S
    from moto_dynamics.params import load_params

    params = load_params('table1_racing')
    if steer_free:
        params = replace(params, steer_dynamic=1.0, K_servo_p=0.0, K_servo=6.944)
    prob = ls.lagrangian_problem(params)
    v = 15.0
    lam = np.linalg.eigvals(ls.state_matrix(prob, v))
    top = lam[np.argmax(lam.real)]
    assert top.real > 0 and abs(top.imag) < 1e-9       # a real divergence: the bike falls
    x_e, u_e = prob.equilibrium(v)
    p = params.to_array()
    x0 = x_e.copy()
    x0[S.phi] = 1e-7
    x1, _, status1 = rk4_integrate(x0, u_e, p, params.dt, 1000)   # 1 s: faster modes die out
    x2, _, status2 = rk4_integrate(x1, u_e, p, params.dt, 1000)   # 1 s more
    assert status1 == status2 == 0
    growth = np.log(abs(x2[S.phi] / x1[S.phi])) / 1.0
    assert abs(growth - top.real) < 0.01 * top.real
    # the trimmed equilibrium holds its speed in the nonlinear plant
    x_eq, _, _ = rk4_integrate(x_e, u_e, p, params.dt, 2000)
    assert abs(x_eq[S.v_rx] - v) < 1e-9 and x_eq[S.phi] == 0.0
