"""
Velocity field (moto_control.velocity_field): eqs. (65)-(67), the special trajectory, closed loop.

The printed forms are the ``length_scale = 1 m`` case; the field is the (scaled) negative
gradient of the potential; dV/dt (feedforward) matches finite differences; the closed loop of
eq. (68) shows the Fig. 16 trend (larger beta2: smaller error, lower tau').
"""

import math

from moto_control.eic import EICConfig
from moto_control.errors import GainError
from moto_control.offline import run_closed_loop
from moto_control.references import eq68
from moto_control.velocity_field import (field, field_rate, potential, special_trajectory,
                                         VelocityFieldGains, vf_step)
from moto_dynamics.lagrangian.model import initial_state
from moto_dynamics.params import load_params
import numpy as np
import pytest

RNG = np.random.default_rng(5)


def test_printed_potential_and_field_are_length_scale_one():
    """(65)-(67) as printed: U, lambda1, lambda2, V with h = k_f, and tau' = lambda1."""
    g = VelocityFieldGains(beta1=0.0025, beta2=100.0, k_f=0.8, length_scale=1.0)
    P = eq68().evaluate(3.3)
    for X, Y in RNG.normal(scale=2.0, size=(10, 2)) + P[0]:
        U = 0.5 * 0.0025 * ((1 - math.cos(X - P[0, 0])) + (1 - math.cos(Y - P[0, 1])))
        lam1, lam2 = math.exp(-100.0 * U), 2.0 - math.exp(-100.0 * U)
        fp = field(X, Y, P, g)
        assert fp.U == pytest.approx(U, rel=1e-12)
        assert (fp.lambda1, fp.lambda2) == pytest.approx((lam1, lam2), rel=1e-12)
        assert fp.V_x == pytest.approx(lam1 * P[1, 0] - lam2 * 0.8 * math.sin(X - P[0, 0]))
        assert fp.V_y == pytest.approx(lam1 * P[1, 1] - lam2 * 0.8 * math.sin(Y - P[0, 1]))
        assert 0.0 < fp.lambda1 <= 1.0 and 1.0 <= fp.lambda2 < 2.0     # Remark 5
        tau_n, ref, _ = vf_step(eq68(), VelocityFieldGains(feedforward=False), 3.3, X, Y, 0.01)
        assert tau_n == pytest.approx(3.3 + 0.01 * field(X, Y, P, VelocityFieldGains()).lambda1)


def test_field_correction_is_the_gradient_of_the_potential():
    """-lambda2 k_f L sin(e/L) = -(2 k_f / beta1) lambda2 dU/dX for any length scale."""
    for L in (1.0, 4.0, 10.0):
        g = VelocityFieldGains(beta1=0.003, beta2=50.0, k_f=1.3, length_scale=L)
        P = np.zeros((5, 2))                       # a resting path point: V is the correction
        for X, Y in RNG.normal(scale=3.0, size=(5, 2)):
            h = 1e-6
            U_p = potential(X + h, Y, 0, 0, g.beta1, L)
            U_m = potential(X - h, Y, 0, 0, g.beta1, L)
            dUdX = (U_p - U_m) / (2 * h)
            fp = field(X, Y, P, g)
            assert fp.V_x == pytest.approx(-2 * g.k_f / g.beta1 * fp.lambda2 * dUdX, rel=1e-6)
        # small errors: U ~ beta1 |e|^2 / 4 whatever L
        assert potential(0.01, -0.02, 0, 0, 0.003, L) == pytest.approx(
            0.003 * (0.01 ** 2 + 0.02 ** 2) / 4, rel=1e-4)


def test_printed_potential_aliases_errors_of_2pi_metres():
    """With L = 1 m an error of 2 pi m is invisible; with L = 10 m it is not."""
    P = eq68().evaluate(0.0)
    printed = field(P[0, 0] - 2 * math.pi, P[0, 1], P, VelocityFieldGains(length_scale=1.0))
    assert printed.U == pytest.approx(0.0, abs=1e-15) and printed.lambda1 == pytest.approx(1)
    scaled = field(P[0, 0] - 2 * math.pi, P[0, 1], P, VelocityFieldGains(length_scale=10.0))
    assert scaled.lambda1 < 0.7 and scaled.V_x > P[1, 0]        # slows tau, speeds the bike
    # the progression never drops below exp(-2 beta1 beta2) with the printed form
    worst = field(P[0, 0] + math.pi, P[0, 1] + math.pi, P, VelocityFieldGains(length_scale=1))
    assert worst.lambda1 == pytest.approx(math.exp(-2 * 0.0025 * 100.0))


def test_field_rate_matches_finite_differences():
    """dV/dt along a motion with velocity (X', Y') and tau' = lambda1 (feedforward term)."""
    path = eq68()
    g = VelocityFieldGains(k_f=1.1, length_scale=5.0)
    tau, X, Y = 7.0, *(path.evaluate(7.0)[0] + [0.8, -0.5])
    Xd, Yd = 5.0, -3.0
    fp = field(X, Y, path.evaluate(tau), g)
    ax, ay = field_rate(fp, path.evaluate(tau), Xd, Yd, g)
    h = 1e-6
    fp2 = field(X + h * Xd, Y + h * Yd, path.evaluate(tau + h * fp.lambda1), g)
    fp1 = field(X - h * Xd, Y - h * Yd, path.evaluate(tau - h * fp.lambda1), g)
    assert ax == pytest.approx((fp2.V_x - fp1.V_x) / (2 * h), rel=1e-5)
    assert ay == pytest.approx((fp2.V_y - fp1.V_y) / (2 * h), rel=1e-5)


def test_special_trajectory_of_sec_5_3_2():
    """X_d = X, X_d' = V, higher derivatives 0 (or dV/dt in X_d'' with feedforward)."""
    ref = special_trajectory(1.0, 2.0, 3.0, 4.0)
    np.testing.assert_array_equal(ref, [[1, 2], [3, 4], [0, 0], [0, 0], [0, 0]])
    path = eq68()
    _, ref, fp = vf_step(path, VelocityFieldGains(feedforward=False), 2.0, 10.0, 35.0, 0.01)
    np.testing.assert_allclose(ref[0], [10.0, 35.0])
    np.testing.assert_allclose(ref[1], [fp.V_x, fp.V_y])
    assert not ref[2:].any()
    _, ref, fp = vf_step(path, VelocityFieldGains(), 2.0, 10.0, 35.0, 0.01, 5.0, -1.0)
    assert ref[2].any() and not ref[3:].any()


def test_gains_are_validated():
    """beta1 > 0, beta2 >= 0, k_f >= 0, length_scale > 0."""
    for bad in ({'beta1': 0.0}, {'beta2': -1.0}, {'k_f': -0.1}, {'length_scale': 0.0}):
        with pytest.raises(GainError):
            VelocityFieldGains(**bad)


def _run(beta2, T=20.0):
    p = load_params('table1_racing')
    path = eq68()
    log = run_closed_loop(p, EICConfig(params=p), initial_state(p, v0=0.1, X=0.0, Y=40.0),
                          T, path=path, vf_gains=VelocityFieldGains(beta2=beta2),
                          record_every=5)
    m = log.col('t') >= 5.0
    cte = [path.closest_point(X, Y).distance for X, Y in zip(log.col('X')[m], log.col('Y')[m])]
    return log, max(cte) if cte else math.inf, float(np.mean(log.col('tau_dot')[m]))


def test_beta2_trend_of_fig16():
    """
    Larger beta2: smaller error (Fig. 16a); beta2 = 0 (no time suspension) fails.

    The progression trend of Fig. 16b is not asserted: once converged the errors are a few
    centimetres and tau' > 0.99 on average for every beta2 (bench/bench_controller.py prints
    the sweep).
    """
    _, e50, td50 = _run(50.0)
    _, e200, td200 = _run(200.0)
    assert e200 < 0.9 * e50             # measured: 0.27 m -> 0.21 m
    assert 0.95 < td50 <= 1.0 and 0.95 < td200 <= 1.0
    log0, _, _ = _run(0.0, T=8.0)       # the reference runs away from the 0.1 m/s start
    assert log0.fallen


def test_speed_cap_limits_the_paths_lateral_acceleration():
    """Optional cap: mu <= 1, ~1 where the path is gentle, a_n mu^2 <= ~a_lat_max (eq. 69)."""
    from moto_control.references import eq69
    from moto_control.velocity_field import speed_cap
    path = eq69()
    for tau in np.linspace(0.0, 8.0, 41):
        mu, dmu = speed_cap(path, tau, 4.0)
        D = path.evaluate(tau)
        a_n = abs(D[1, 0] * D[2, 1] - D[1, 1] * D[2, 0]) / np.hypot(*D[1])
        assert 0.0 < mu <= 1.0
        assert a_n * mu ** 2 <= 4.0 * 1.001
        h = 1e-5
        num = (speed_cap(path, tau + h, 4.0)[0] - speed_cap(path, tau - h, 4.0)[0]) / (2 * h)
        assert dmu == pytest.approx(num, rel=1e-3, abs=1e-6)
    assert speed_cap(eq68(), 0.0, 40.0)[0] > 0.999          # 2.5 m/s^2 << 40


def test_top_speed_cap_and_the_turning_jerk_feedforward():
    """v_max cap: |P'| mu <= v_max, analytic dmu/dtau; turning X_d''' / X_d'''' on a circle."""
    from moto_control.references import Circle, eq69
    from moto_control.velocity_field import top_speed_cap
    path = eq69()
    for tau in np.linspace(0.0, 8.0, 33):
        D = path.evaluate(tau)
        mu, dmu = top_speed_cap(D, 4.0)
        assert 0.0 < mu <= 1.0 and np.hypot(*D[1]) * mu <= 4.0 * (1 + 1e-12)
        h = 1e-6
        num = (top_speed_cap(path.evaluate(tau + h), 4.0)[0]
               - top_speed_cap(path.evaluate(tau - h), 4.0)[0]) / (2 * h)
        assert dmu == pytest.approx(num, rel=1e-5, abs=1e-9)
    assert top_speed_cap(path.evaluate(2.0), 1e3)[0] == pytest.approx(1.0)
    # the re-timed path runs at v_max (eq. 69 asks >= 7.95 m/s at tau' = 1)
    _, ref, fp = vf_step(path, VelocityFieldGains(beta1=0.00825, beta2=80.0, v_max=4.0), 0.7,
                         *path.evaluate(0.7)[0], 0.01)
    assert math.hypot(fp.V_x, fp.V_y) == pytest.approx(4.0, rel=1e-3)
    # a uniform circle: V' = A, V'' = w J A, V''' = -w^2 A exactly
    c = Circle(radius=5.0, speed=3.0)
    D = c.evaluate(1.3)
    ref = special_trajectory(*D[0], *D[1], *D[2], turning=1.0)
    np.testing.assert_allclose(ref[3:], D[3:], atol=1e-12)
    half = special_trajectory(*D[0], *D[1], *D[2], turning=0.5)
    np.testing.assert_allclose(half[3:], 0.5 * D[3:], atol=1e-12)
    with pytest.raises(GainError):
        VelocityFieldGains(v_max=0.0)
    with pytest.raises(GainError):
        VelocityFieldGains(jerk_feedforward=1.5)


def test_eq69_agile_path_following_stays_up_for_a_full_loop():
    """
    Eq. (69) from (0, 15) at 0.1 m/s, beta2 = 80, beta1 = 0.00825, paper noise: one loop up.

    The agile scenario's settings (config/scenarios/agile_figure8.yaml): the ``'agile'`` EIC
    preset (roll-margin lateral bound, speed along the reference), the path driven at
    v_max = 5 m/s (its R = 3.4 m turns at tau' = 1 ask 8 m/s and 63 deg of roll) and the
    turning-field jerk feedforward. Measured (seed 1): loop (tau 0 -> 8 s) in 21 s,
    cross-track after 5 s max 1.0 m, rms 0.5 m, max roll 30 deg, slip angles below 5 deg.
    """
    from moto_control.references import eq69
    from moto_dynamics.sensors import NoiseConfig
    path = eq69()
    vf = VelocityFieldGains(beta1=0.00825, beta2=80.0, v_max=5.0, jerk_feedforward=1.0,
                            jerk_source='turning')
    p = load_params('table1_racing')
    x0 = initial_state(p, v0=0.1, X=0.0, Y=15.0)
    log = run_closed_loop(p, EICConfig.preset('agile', params=p), x0, 23.0, path=path,
                          vf_gains=vf, noise=NoiseConfig(), seed=1, record_every=5)
    tau, t = log.col('tau'), log.col('t')
    m = t >= 5.0
    cte = np.array([path.closest_point(X, Y).distance
                    for X, Y in zip(log.col('X')[m], log.col('Y')[m])])
    t_loop = t[np.argmax(tau >= 8.0)] if tau[-1] >= 8.0 else math.inf
    print(f'eq. (69): loop {t_loop:.1f} s, cte after 5 s max {cte.max():.3f} m, rms '
          f'{np.sqrt(np.mean(cte ** 2)):.3f} m, max roll '
          f'{np.degrees(np.abs(log.col("phi")).max()):.1f} deg, slip front '
          f'{np.degrees(np.abs(log.col("gamma_f")).max()):.1f} rear '
          f'{np.degrees(np.abs(log.col("gamma_r")).max()):.1f} deg')
    assert not log.fallen and log.t_end == pytest.approx(23.0)
    assert t_loop < 23.0                              # tau went through 0 -> 8 s
    assert cte.max() < 1.3 and np.sqrt(np.mean(cte ** 2)) < 0.6
    assert np.degrees(np.abs(log.col('phi'))).max() < 35.0
    assert np.degrees(np.abs(log.col('gamma_r'))).max() < 6.0     # rear below its peak
    # steering clear of its 35 deg stop: the turns keep their lock margin (measured 26.8 deg)
    assert np.degrees(np.abs(log.col('steer'))[m]).max() < 31.0
    # the speed the cap asks for, not the 8-17 m/s of the path at tau' = 1
    v = log.col('v_rx')[m]
    print(f'speed after 5 s: median {np.median(v):.2f}, min {v.min():.2f}, max {v.max():.2f} m/s')
    assert 4.3 < np.median(v) < 5.3 and v.min() > 4.0 and v.max() < 6.5


def test_path_jerk_is_the_paths_own_curvature_rate_not_the_turning_approximation():
    """
    On the path the special trajectory's jerk is the path's jerk, with its normal part.

    A slalom's lateral jerk ``v^3 kappa'`` is normal to the path; the turning approximation
    (uniform circular motion, ``w J A``) gives only the tangential ``-v^3 kappa^2`` and so no
    normal jerk at all. With ``jerk_source='path'`` the jerk and snap rows are the path's
    (no caps); with a ``v_max`` cap they are the time derivatives of the re-timed path's
    acceleration (checked against a difference of vf_step's own X_d'' along the motion).
    """
    from moto_control.references.spec import build_reference
    from moto_control.velocity_field import path_jerk_snap, vf_step
    path = build_reference({'type': 'slalom', 'speed': 6.0, 'amplitude': 1.2,
                            'wavelength': 24.0, 'cycles': 2.0, 'lead': 12.0})
    tau = 0.5 * path.t_end                      # mid-slalom: curvature changing fastest
    D = path.evaluate(tau)
    n = np.array([-D[1][1], D[1][0]]) / math.hypot(D[1][0], D[1][1])
    kw = {'X_dot': D[1][0], 'Y_dot': D[1][1]}     # on the path, moving with it
    _, ref_p, fp = vf_step(path, VelocityFieldGains(jerk_feedforward=1.0), tau, D[0][0],
                           D[0][1], 0.01, **kw)
    _, ref_t, _ = vf_step(path, VelocityFieldGains(jerk_feedforward=1.0,
                                                   jerk_source='turning'), tau, D[0][0],
                          D[0][1], 0.01, **kw)
    assert fp.lambda1 == pytest.approx(1.0)
    np.testing.assert_allclose(ref_p[3], D[3], rtol=1e-12)
    np.testing.assert_allclose(ref_p[4], D[4], rtol=1e-12)
    assert abs(np.dot(D[3], n)) > 1.0                     # the slalom's normal jerk [m/s^3]
    assert abs(np.dot(ref_t[3], n)) < 1e-6                # the turning term has none
    # with a cap: the third time derivative of the point P(s(t)) moving at s' = mu(s),
    # by a difference of positions along that motion (s integrated with RK4)
    from moto_control.velocity_field import top_speed_cap
    g = VelocityFieldGains(jerk_feedforward=1.0, v_max=4.0)
    J, _ = path_jerk_snap(path, tau, g)

    def mu(s_):
        return top_speed_cap(path.evaluate(s_), 4.0)[0]

    def s_at(t_, n=40):
        s_, dt_ = tau, t_ / n
        for _ in range(n):
            k1 = mu(s_)
            k2 = mu(s_ + 0.5 * dt_ * k1)
            k3 = mu(s_ + 0.5 * dt_ * k2)
            s_ += dt_ / 6.0 * (k1 + 2 * k2 + 2 * k3 + mu(s_ + dt_ * k3))
        return s_

    d = 0.02
    X = [path.evaluate(s_at(k * d))[0] for k in (-2, -1, 1, 2)]
    J_fd = (-X[0] + 2 * X[1] - 2 * X[2] + X[3]) / (2 * d ** 3)
    np.testing.assert_allclose(J, J_fd, rtol=0.02, atol=0.02)


@pytest.mark.parametrize('offset', [15.0, 40.0, 200.0])
def test_the_approach_from_far_away_never_speeds_the_bike_past_the_caps(offset):
    """Far from the path the field asks 2 k_f L per axis; with v_cap it asks <= 1.5 |P'|."""
    from moto_control.references import Circle
    from moto_control.velocity_field import APPROACH_FACTOR
    path = Circle(15.0, 2.5)
    X, Y = 15.0 + offset, -offset                  # outside the circle, far off
    free = vf_step(path, VelocityFieldGains(), 0.0, X, Y, 0.01)[1]
    assert math.hypot(*free[1]) > 10.0             # what the printed field asks
    for cap in (3.0, 100.0):
        ref = vf_step(path, VelocityFieldGains(v_cap=cap), 0.0, X, Y, 0.01)[1]
        speed = math.hypot(*ref[1])
        assert speed <= min(cap, APPROACH_FACTOR * 2.5) * (1 + 1e-12)
        # the direction is the field's: the cap scales the velocity, it does not turn it
        assert ref[1][0] * free[1][1] - ref[1][1] * free[1][0] == pytest.approx(0.0, abs=1e-9)
    # on the path the cap does not bind: the same reference
    near = [vf_step(path, VelocityFieldGains(v_cap=v), 1.0, 15.0 * math.cos(2.5 / 15.0),
                    15.0 * math.sin(2.5 / 15.0), 0.01)[1] for v in (3.0, math.inf)]
    np.testing.assert_allclose(np.asarray(near[0]), np.asarray(near[1]), rtol=0, atol=0)
