"""
The fast offline loop gives the numbers of the code it replaced, bit for bit.

- :func:`moto_control.offline.loop.sensor_reading` equals ``reading_from_samples`` of the
  ROS-axes samples of :class:`moto_dynamics.sensors.SensorModel` (same seed, every noise
  level on), and leaves the generator where the three samples leave it;
- :func:`moto_control.offline.loop.run_closed_loop` with the plain-Python controller
  (``compiled=False``) equals, to the last bit, :func:`_reference_loop` below: the loop as
  it was before it was made fast (sensor samples and back, the log built row by row), on both modes
  and both bikes, with and without noise;
- ``PathTrajectory.evaluate`` (float arithmetic) and ``CurvatureSpeed.at`` (active bumps
  only) equal their former row-array and all-bumps versions, kept here.
"""

import math

from moto_control.eic import eic_init, eic_step, EICConfig
from moto_control.estimator import estimator_init, estimator_update, EstimatorConfig
from moto_control.estimator import reading_from_samples
from moto_control.offline import run_closed_loop, sensor_reading, true_bike_state
from moto_control.references import (
    Circle, double_lane_change, eq68, figure_eight, general_track, Lissajous, slalom, stadium,
    waypoint_trajectory)
from moto_control.velocity_field import VelocityFieldGains, vf_step
from moto_dynamics.lagrangian.model import evaluate, initial_state, LagrangianPlant, OUT, S
from moto_dynamics.lagrangian.steady_turn import start_state
from moto_dynamics.params import load_params
from moto_dynamics.sensors import NoiseConfig, SensorModel
import numpy as np
import pytest

POCKET = load_params('pocket_bike')
TABLE1 = load_params('table1_racing')
ALL_NOISE = NoiseConfig(velocity=0.02, acceleration=0.005, roll=0.005, yaw=0.01,
                        angular_velocity=0.003, yaw_rate=0.004, position=0.05, steer=0.002,
                        steer_rate=0.01, wheel_speed=0.1)


def _reference_loop(plant_params, cfg, x0, T, reference=None, path=None, vf_gains=None,
                    noise=None, seed=0, est_cfg=None, dt=0.01, record_every=1):
    """Return the log array of run_closed_loop as it was before it was made fast (fcc3903)."""
    vf = vf_gains or VelocityFieldGains()
    plant = LagrangianPlant(plant_params, x0)
    sensors = None
    if noise is not None:
        sensors = SensorModel(plant_params, noise, seed)
        if est_cfg is None:
            est_cfg = EstimatorConfig(dt=dt, roll=max(noise.roll, 1e-4),
                                      yaw=max(noise.yaw, 1e-4),
                                      velocity=max(noise.velocity, 1e-3))
    o = np.empty(len(OUT))
    dx = np.empty(len(S))

    def measure():
        evaluate(plant.x, plant.u, plant.p, dx, o)
        if sensors is None:
            x = plant.x
            return None, type(true_bike_state(x))(*(float(x[i]) for i in (
                S.X, S.Y, S.psi, S.phi, S.phi_dot, S.v_rx, S.v_ry, S.steer, S.steer_rate,
                S.omega_f, S.omega_r)))
        return reading_from_samples(sensors.imu(plant.x, o), sensors.odom(plant.x, o),
                                    sensors.encoders(plant.x)), None

    z, xb = measure()
    est = None
    if z is not None:
        est = estimator_init(est_cfg, z)
        est, xb = estimator_update(est_cfg, est, z)
    st = eic_init(cfg, xb)
    tau = 0.0
    rows = []
    for k in range(int(round(T / dt))):
        t = k * dt
        if k > 0:
            z, xb = measure()
        if k > 0 and z is not None:
            est, xb = estimator_update(est_cfg, est, z)
        tau_dot = 1.0
        if path is not None:
            c, s = math.cos(xb.psi), math.sin(xb.psi)
            Xd, Yd = c * xb.v_rx - s * xb.v_ry, s * xb.v_rx + c * xb.v_ry
            tau_n, ref, fp = vf_step(path, vf, tau, xb.X, xb.Y, dt, Xd, Yd)
            tau_dot = fp.lambda1
        else:
            ref = reference.evaluate(t)
        st, out = eic_step(cfg, st, xb, ref, dt)
        if k % record_every == 0:
            x = plant.x
            refp = path.evaluate(tau)[0] if path is not None else ref[0]
            rows.append((t, x[S.X], x[S.Y], x[S.psi], x[S.phi], x[S.phi_dot], x[S.v_rx],
                         x[S.v_ry], x[S.steer], out.phi_e, tau, tau_dot, o[OUT.gamma_f],
                         o[OUT.gamma_r], o[OUT.lam_s_f], o[OUT.lam_s_r],
                         float(out.flags.front_saturated or out.flags.rear_saturated),
                         refp[0], refp[1], float(sum(1 << i for i, f in enumerate(out.flags)
                                                     if f))))
        om_f = out.omega_f if math.isfinite(out.omega_f) else plant_params.omega_max
        plant.step((out.steer_rate, om_f, out.omega_r), dt)
        if path is not None:
            tau = tau_n
        if plant.fallen:
            break
    return np.array(rows)


def _cases():
    """Return ``(name, run_closed_loop kwargs)``: both modes on both bikes."""
    circle = Circle(5.0, 3.0)
    track = general_track()
    eight = Lissajous(12.0, 0.25, 18.0, 0.125)
    return [
        ('pocket tracking', {'plant_params': POCKET, 'cfg': EICConfig.preset('bike',
                                                                             params=POCKET),
                             'x0': start_state(POCKET, circle.evaluate(0.0)),
                             'reference': circle}),
        ('pocket path', {'plant_params': POCKET, 'cfg': EICConfig.preset('bike', params=POCKET),
                         'x0': start_state(POCKET, eight.evaluate(0.0)), 'path': eight,
                         'vf_gains': VelocityFieldGains(jerk_feedforward=1.0)}),
        ('table1 tracking', {'plant_params': TABLE1, 'cfg': EICConfig(params=TABLE1),
                             'x0': start_state(TABLE1, track.evaluate(0.0)),
                             'reference': track}),
        ('table1 path', {'plant_params': TABLE1, 'cfg': EICConfig(params=TABLE1),
                         'x0': initial_state(TABLE1, v0=0.1, X=0.0, Y=40.0), 'path': eq68(),
                         'vf_gains': VelocityFieldGains()}),
    ]


@pytest.mark.parametrize('name, kw', _cases(), ids=[c[0] for c in _cases()])
@pytest.mark.parametrize('noise', [NoiseConfig(), None], ids=['noise', 'true'])
def test_loop_equals_the_former_loop_bit_for_bit(name, kw, noise):
    """The plain-Python loop's log equals the former loop's, every bit, over 6 s."""
    log = run_closed_loop(**kw, T=6.0, noise=noise, seed=3, compiled=False, record_every=2)
    ref = _reference_loop(**kw, T=6.0, noise=noise, seed=3, record_every=2)
    assert not log.fallen
    assert log.data.shape == ref.shape == (300, 20)
    np.testing.assert_array_equal(log.data, ref)


def test_sensor_reading_equals_the_samples_bit_for_bit():
    """sensor_reading = reading_from_samples(imu, odom, encoders), same noise stream."""
    rng = np.random.default_rng(11)
    for params in (POCKET, TABLE1):
        fast = SensorModel(params, ALL_NOISE, seed=5)
        slow = SensorModel(params, ALL_NOISE, seed=5)
        plant = LagrangianPlant(params, initial_state(params, v0=4.0))
        o, dx = np.empty(len(OUT)), np.empty(len(S))
        for _ in range(200):
            x = plant.x + rng.normal(0.0, 0.2, plant.x.size)
            evaluate(x, np.array([0.1, 20.0, 21.0]), plant.p, dx, o)
            a = sensor_reading(fast, x, o)
            b = reading_from_samples(slow.imu(x, o), slow.odom(x, o), slow.encoders(x))
            assert type(a) is type(b)
            assert tuple(a) == tuple(b)
        # the generators are at the same place
        assert fast.rng.standard_normal() == slow.rng.standard_normal()


def _path_evaluate_before(traj, t):
    """Return ``PathTrajectory.evaluate`` as it was: numpy row arithmetic."""
    s = traj.arc_length_at(t)
    D = traj.path.derivatives(s)
    v, v1, v2, v3 = traj.speed.at(s % traj.path.length if traj.path.closed else s)
    s1, s2 = v, v1 * v
    s3 = v * (v2 * v + v1 * v1)
    s4 = v * (v3 * v * v + 4.0 * v * v1 * v2 + v1 ** 3)
    out = np.empty((5, 2))
    out[0] = D[0]
    out[1] = D[1] * s1
    out[2] = D[2] * s1 * s1 + D[1] * s2
    out[3] = D[3] * s1 ** 3 + 3.0 * D[2] * s1 * s2 + D[1] * s3
    out[4] = (D[4] * s1 ** 4 + 6.0 * D[3] * s1 * s1 * s2 + D[2] * (3.0 * s2 * s2
              + 4.0 * s1 * s3) + D[1] * s4)
    return out


def _speed_at_before(sp, s):
    """Return ``CurvatureSpeed.at`` as it was: a pass over every bump."""
    w, w1, w2, w3 = sp.v_max ** 2, 0.0, 0.0, 0.0
    from moto_control.references import smoothstep7
    for lo, hi, a, b, lr, dw in sp._flat:
        if lo < s < hi:
            if s < a:
                S0, S1, S2, S3, _ = smoothstep7((s - lo) / lr)
                sg = 1.0
            elif s <= b:
                S0, S1, S2, S3, sg = 1.0, 0.0, 0.0, 0.0, 1.0
            else:
                S0, S1, S2, S3, _ = smoothstep7((hi - s) / lr)
                sg = -1.0
            w -= dw * S0
            w1 -= sg * dw * S1 / lr
            w2 -= dw * S2 / lr ** 2
            w3 -= sg * dw * S3 / lr ** 3
    v = math.sqrt(w)
    v1 = 0.5 * w1 / v
    v2 = (0.5 * w2 - v1 * v1) / v
    v3 = (0.5 * w3 - 3.0 * v1 * v2) / v
    return v, v1, v2, v3


PATH_TRAJECTORIES = [
    general_track(), figure_eight(), stadium(),
    waypoint_trajectory([(0, 0), (50, 0), (80, 20), (90, 50), (60, 70), (10, 50), (-20, 20)],
                        speed=6.0),
    waypoint_trajectory([(0, 0), (60, 0), (120, 40), (160, 120), (80, 180), (-40, 120),
                         (-60, 40)], v_max=8.0),
    slalom(4.0, 1.0, 12.0), double_lane_change(5.0)]


@pytest.mark.parametrize('traj', PATH_TRAJECTORIES, ids=lambda t: t.name)
def test_path_trajectory_evaluate_bit_for_bit(traj):
    """PathTrajectory.evaluate on floats = the former row arithmetic, at 400 times."""
    T = traj.lap_time
    for t in np.linspace(0.0, T if math.isfinite(traj.period) else T - 1e-6, 400):
        t = float(t)
        np.testing.assert_array_equal(traj.evaluate(t), _path_evaluate_before(traj, t))


def test_curvature_speed_at_bit_for_bit():
    """CurvatureSpeed.at over the active bumps = the pass over all, also at bump ends."""
    sp = general_track().speed
    L = sp.length
    ss = list(np.linspace(-0.5 * L, 1.5 * L, 3001))
    ss += [e for f in sp._flat for e in (f[0], f[1], f[2], f[3])]
    for s in ss:
        assert sp.at(float(s)) == _speed_at_before(sp, float(s))


def _segment_derivatives_before(path, s):
    """Return ``SegmentPath.derivatives`` as it was (heading_curvature, position, rows)."""
    th, k, k1, k2 = path.heading_curvature(s)
    x, y = path.position(s)
    c, sn = math.cos(th), math.sin(th)
    out = np.empty((5, 2))
    out[0] = x, y
    out[1] = c, sn
    out[2] = -k * sn, k * c
    a, b = k1, -k * k
    out[3] = -a * sn + b * c, a * c + b * sn
    a, b = k2 - k ** 3, -3.0 * k * k1
    out[4] = -a * sn + b * c, a * c + b * sn
    return out


@pytest.mark.parametrize('make', [general_track, figure_eight, stadium])
def test_segment_path_derivatives_bit_for_bit(make):
    """SegmentPath.derivatives (one lookup, float rows) = the former two-lookup version."""
    path = make().path
    for s in np.linspace(-0.25 * path.length, 1.25 * path.length, 2001):
        s = float(s)
        np.testing.assert_array_equal(path.derivatives(s), _segment_derivatives_before(path, s))
        assert path.derivative_rows(s) == path.derivatives(s).tolist()


def test_speed_equals_at_v_bit_for_bit():
    """SpeedProfile.speed(s) = at(s)[0] for every profile (the lean CurvatureSpeed one too)."""
    from moto_control.references import ConstantSpeed, SinusoidalSpeed
    profiles = [general_track().speed, figure_eight().speed, ConstantSpeed(4.0),
                SinusoidalSpeed(6.0, 2.5, 40.0, 0.3),
                waypoint_trajectory([(0, 0), (60, 0), (120, 40), (160, 120), (80, 180),
                                     (-40, 120), (-60, 40)], v_max=8.0).speed]
    for sp in profiles:
        ss = list(np.linspace(-200.0, 2000.0, 4001))
        ss += [e for f in getattr(sp, '_flat', ()) for e in f[:4]]
        for s in ss:
            assert sp.speed(float(s)) == sp.at(float(s))[0]
