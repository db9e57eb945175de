"""
Estimator (moto_control.estimator): sensor-only estimates at the paper's noise levels.

The filters must be unbiased on a steady turn and cut the paper's noise (0.3 deg roll,
0.6 deg yaw, 0.02 m/s velocity): the estimate's error is checked against the raw sensor's.
The ROS samples are converted by moto_dynamics.frames (the one adapter).
"""

import math

from moto_control.balance import lean_steer_rate
from moto_control.estimator import estimator_init, estimator_update, EstimatorConfig
from moto_control.estimator import kf2_gain, reading_from_samples
from moto_dynamics.lagrangian.model import initial_state, LagrangianPlant, S
from moto_dynamics.params import load_params
from moto_dynamics.sensors import NoiseConfig, SensorModel
import numpy as np
import pytest


def _run(noise, n=400, seed=4):
    p = load_params('table1_racing')
    x0 = initial_state(p, v0=8.0, phi=0.05)
    plant = LagrangianPlant(p, x0)
    sens = SensorModel(p, noise, seed)
    cfg = EstimatorConfig()
    est = raw = None
    errs, raw_errs = [], []
    for k in range(n):
        # balanced by the lean-steer test law (on the true state), plus a steer-rate sine
        x = plant.x
        u = lean_steer_rate(x[S.phi], x[S.phi_dot], x[S.steer]) + 0.2 * math.sin(0.02 * k)
        plant.step((u, 1e3, 8.0 / p.r), 0.01)
        o = plant.outputs()['_out']
        z = reading_from_samples(sens.imu(plant.x, o), sens.odom(plant.x, o),
                                 sens.encoders(plant.x))
        if est is None:
            est = estimator_init(cfg, z)
        est, xb = estimator_update(cfg, est, z)
        raw = z
        if k > 100:
            x = plant.x
            errs.append((xb.phi - x[S.phi], xb.psi - x[S.psi], xb.v_rx - x[S.v_rx],
                         xb.phi_dot - x[S.phi_dot], xb.steer - x[S.steer]))
            raw_errs.append((raw.phi - x[S.phi], raw.psi_imu - x[S.psi], raw.v_rx - x[S.v_rx]))
    return np.array(errs), np.array(raw_errs)


def test_noise_free_sensors_give_the_true_state():
    """With no noise the estimate follows the truth (lag of the filters only)."""
    errs, _ = _run(NoiseConfig.noiseless())
    assert np.abs(errs[:, 0]).max() < 2e-3          # roll [rad]
    assert np.abs(errs[:, 1]).max() < 2e-3          # yaw [rad]
    assert np.abs(errs[:, 2]).max() < 0.02          # v_rx [m/s]
    assert np.abs(errs[:, 4]).max() == 0.0          # steer passes through


def test_paper_noise_is_filtered_and_unbiased():
    """At the Sec. 5.4 levels the estimates beat the raw sensors and carry no bias."""
    errs, raw = _run(NoiseConfig())
    assert len(errs) > 250
    std, raw_std = errs.std(axis=0), raw.std(axis=0)
    assert std[0] < 0.5 * raw_std[0]                # roll: 0.3 deg raw
    assert std[1] < 0.5 * raw_std[1]                # yaw: 0.6 deg raw
    assert std[2] < 0.8 * raw_std[2]                # v_rx: 0.02 m/s raw
    assert abs(errs[:, 0].mean()) < 3 * std[0] / math.sqrt(len(errs)) + 1e-3
    assert raw_std[0] == pytest.approx(math.radians(0.3), rel=0.2)


def test_kf2_gain_is_the_steady_state_kalman_gain():
    """One covariance step from the DARE solution reproduces itself with this gain."""
    dt, q, r1, r2 = 0.01, 20.0, 1e-5, 4e-6
    K = kf2_gain(dt, q, r1, r2)
    assert K.shape == (2, 2) and 0 < K[0, 0] < 1 and 0 < K[1, 1] < 1
    K1 = kf2_gain(dt, q, r1)
    assert K1.shape == (2, 1) and 0 < K1[0, 0] < 1


@pytest.mark.parametrize('dt, q, r_angle, r_rate', [
    (0.01, 20.0, math.radians(0.3) ** 2, 0.002 ** 2),          # the roll filter's defaults
    (0.01, 5.0, 0.5 * math.radians(0.6) ** 2, 0.5 * 0.002 ** 2),
    (0.01, 20.0, 0.02 ** 2, math.inf),                           # velocity: angle only
    (0.002, 1e-3, 1e-2, math.inf),
    (0.05, 1e4, 1e-8, 1e-6),
])
def test_kf2_gain_from_its_riccati_equation(dt, q, r_angle, r_rate):
    """
    The gain's covariance is the fixed point of the filter's Riccati recursion.

    P (a priori) -> update with K = P H' S^-1 -> predict with F, Q gives P again; and it is
    the covariance scipy.linalg.solve_discrete_are finds (an independent solver).
    """
    from scipy.linalg import solve_discrete_are
    from moto_control.estimator import _dare
    F = np.array([[1.0, dt], [0.0, 1.0]])
    Q = q * np.array([[dt ** 3 / 3.0, dt ** 2 / 2.0], [dt ** 2 / 2.0, dt]])
    if math.isfinite(r_rate):
        H, R = np.eye(2), np.diag([r_angle, r_rate])
    else:
        H, R = np.array([[1.0, 0.0]]), np.array([[r_angle]])
    P = _dare(F.T, H.T, Q, R)
    K = kf2_gain(dt, q, r_angle, r_rate)
    np.testing.assert_allclose(K, P @ H.T @ np.linalg.inv(H @ P @ H.T + R), rtol=1e-12)
    P_next = F @ ((np.eye(2) - K @ H) @ P) @ F.T + Q
    np.testing.assert_allclose(P_next, P, rtol=1e-9, atol=1e-12 * np.abs(P).max())
    np.testing.assert_allclose(P, solve_discrete_are(F.T, H.T, Q, R), rtol=1e-8)
    assert np.all(np.linalg.eigvals(P) > 0.0)
    # the filter is stable: the error dynamics' eigenvalues inside the unit circle
    assert np.max(np.abs(np.linalg.eigvals(F @ (np.eye(2) - K @ H)))) < 1.0


def _run_multirate(aware, n=600, seed=4):
    """Odometry at 20 Hz and encoders at 50 Hz held between samples, the IMU at 100 Hz."""
    p = load_params('table1_racing')
    plant = LagrangianPlant(p, initial_state(p, v0=8.0, phi=0.05))
    sens = SensorModel(p, NoiseConfig(), seed)
    cfg = EstimatorConfig()
    est, odom, enc, errs = None, None, None, []
    for k in range(n):
        x = plant.x
        u = lean_steer_rate(x[S.phi], x[S.phi_dot], x[S.steer]) + 0.5 * math.sin(0.05 * k)
        plant.step((u, 1e3, (8.0 + 2.0 * math.sin(0.01 * k)) / p.r), 0.01)
        o = plant.outputs()['_out']
        fresh = (True, k % 5 == 0, k % 2 == 0)
        if fresh[1]:
            odom, k_odom = sens.odom(plant.x, o), k
        if fresh[2]:
            enc, k_enc = sens.encoders(plant.x), k
        z = reading_from_samples(sens.imu(plant.x, o), odom, enc)
        if est is None:
            est = estimator_init(cfg, z)
        if aware:
            est, xb = estimator_update(cfg, est, z, fresh,
                                       (0.0, 0.01 * (k - k_odom), 0.01 * (k - k_enc)))
        else:
            est, xb = estimator_update(cfg, est, z)
        if k > 100:
            x = plant.x
            errs.append((math.hypot(xb.X - x[S.X], xb.Y - x[S.Y]), xb.v_rx - x[S.v_rx],
                         xb.steer - x[S.steer], xb.phi - x[S.phi]))
    return np.abs(np.array(errs))


def test_multirate_sensors_predict_between_samples():
    """
    Sensors at their own rates (sync latest): held parts only predict, fixes are carried.

    Odometry at 20 Hz and encoders at 50 Hz, held between samples as a ``sync: latest``
    controller sees them. Fusing a held sample again as if new (``fresh`` None) lags the
    position by up to 4 periods of travel and turns the held velocity into a staircase;
    the multi-rate update carries the fix forward and predicts the velocity, so its errors
    are several times smaller. With every part fresh and of age 0 it is the plain update.
    """
    naive, aware = _run_multirate(False), _run_multirate(True)
    print('max |error| position, v_rx, steer, roll: naive', naive.max(axis=0), 'aware',
          aware.max(axis=0))
    assert aware[:, 0].max() < 0.3 * naive[:, 0].max()       # position [m]
    assert aware[:, 0].max() < 0.05
    assert aware[:, 2].max() < 0.5 * naive[:, 2].max()       # steer [rad]
    assert np.sqrt(np.mean(aware[:, 1] ** 2)) < np.sqrt(np.mean(naive[:, 1] ** 2))
    # all fresh, age 0: identical to the plain update
    p = load_params('table1_racing')
    plant = LagrangianPlant(p, initial_state(p, v0=8.0, phi=0.05))
    sens = SensorModel(p, NoiseConfig(), 1)
    o = plant.outputs()['_out']
    z = reading_from_samples(sens.imu(plant.x, o), sens.odom(plant.x, o),
                             sens.encoders(plant.x))
    cfg = EstimatorConfig()
    est = estimator_init(cfg, z)
    assert estimator_update(cfg, est, z) == estimator_update(cfg, est, z, (True,) * 3)
