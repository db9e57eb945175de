"""Sensor models: the IMU lever arm against finite differences, seeded noise statistics."""

from dataclasses import replace
import math

from moto_control.balance import lean_steer_rate
from moto_dynamics import frames
from moto_dynamics.lagrangian.model import initial_state, LagrangianPlant, OUT, S
from moto_dynamics.params import LagrangianParams
from moto_dynamics.sensors import (GROUND_TRUTH_NAMES, ground_truth_state, imu_truth,
                                   integrate_wheel_angles, NoiseConfig, odom_truth,
                                   SensorModel, specific_force)
from moto_dynamics.units import deg_to_rad
import numpy as np
import pytest


def _imu_point_world_sae(x, p):
    """World position (SAE) of the IMU point: C2 + Rz(psi) (imu_x, imu_z s, -imu_z c)."""
    psi, phi = x[S.psi], x[S.phi]
    r = np.array([p.imu_x, p.imu_z * math.sin(phi), -p.imu_z * math.cos(phi)])
    c, s = math.cos(psi), math.sin(psi)
    return np.array([x[S.X] + c * r[0] - s * r[1], x[S.Y] + s * r[0] + c * r[1], r[2]])


def _body_to_world_sae(x):
    c, s = math.cos(x[S.psi]), math.sin(x[S.psi])
    cp, sp = math.cos(x[S.phi]), math.sin(x[S.phi])
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]])
    return rz @ rx


def _trajectory(p, n=2500, v0=6.0):
    """
    Lean-steer balanced ride with a steering pulse and a speed change, every plant step.

    The commands are smooth: a step in a command is a jump in jerk, which the second
    difference of the position smears into an O(h) error that is not the model's.
    """
    plant = LagrangianPlant(p, initial_state(p, v0=v0, phi=0.05))
    xs, outs = [], []
    for k in range(n):
        x = plant.x
        t = k * p.dt
        rate = lean_steer_rate(x[S.phi], x[S.phi_dot], x[S.steer])
        if 0.5 < t < 0.9:        # a smooth steering pulse: large roll and yaw accelerations
            rate += 3.0 * math.sin(math.pi * (t - 0.5) / 0.4) ** 2
        ramp = min(max((t - 1.2) / 0.5, 0.0), 1.0)   # a smooth speed-up by 2 m/s
        omega = (v0 + 2.0 * ramp * ramp * (3.0 - 2.0 * ramp)) / p.r
        plant.step([rate, omega, omega], p.dt)
        xs.append(plant.x.copy())
        outs.append(plant.outputs()['_out'].copy())
        assert not plant.fallen
    return np.array(xs), np.array(outs)


@pytest.mark.parametrize('imu_x,imu_z', [(0.5, 0.5), (1.2, 0.9), (-0.3, 0.2)])
def test_imu_specific_force_matches_finite_difference_of_the_imu_point(imu_x, imu_z):
    """Specific force = R^T (d2 P/dt2 - g) in imu_link, P the simulated IMU point."""
    p = replace(LagrangianParams(), imu_x=imu_x, imu_z=imu_z)
    xs, outs = _trajectory(p)
    pos = np.array([_imu_point_world_sae(x, p) for x in xs])
    h = p.dt
    g_sae = np.array([0.0, 0.0, p.g])
    errs, mags = [], []
    for k in range(1, len(xs) - 1):
        a_world = (pos[k + 1] - 2.0 * pos[k] + pos[k - 1]) / (h * h)
        f_fd = frames.vector_to_ros(_body_to_world_sae(xs[k]).T @ (a_world - g_sae))
        f = specific_force(xs[k], outs[k], p)
        errs.append(np.abs(f - f_fd).max())
        mags.append(np.abs(f - frames.vector_to_ros(
            _body_to_world_sae(xs[k]).T @ -g_sae)).max())
    # the manoeuvre is not trivial: accelerations well above the tolerance
    assert max(mags) > 2.0
    # ~1e-5 of the signal at the median; the worst is the start transient
    assert max(errs) < 1.5e-3, max(errs)
    assert np.median(errs) < 1e-4, np.median(errs)


def test_imu_orientation_and_rates_follow_the_state():
    """Noise-free IMU: quaternion of (roll, -psi), gyro (phi_dot, yr s, yr c)."""
    p = LagrangianParams()
    xs, outs = _trajectory(p, n=800)
    x, out = xs[-1], outs[-1]
    imu = imu_truth(x, out, p)
    roll, yaw = frames.quaternion_to_roll_yaw(imu.orientation)
    assert math.isclose(roll, x[S.phi], abs_tol=1e-12)
    assert math.isclose(math.remainder(yaw + x[S.psi], 2 * math.pi), 0.0, abs_tol=1e-12)
    yr = -out[3]
    np.testing.assert_allclose(imu.angular_velocity,
                               [x[S.phi_dot], yr * math.sin(x[S.phi]), yr * math.cos(x[S.phi])])
    odom = odom_truth(x, out)
    assert odom.roll == 0.0 and odom.v_y == -x[S.v_ry] and odom.y == -x[S.Y]


def test_default_noise_is_the_papers_section_5_4():
    """0.02 m/s velocity, 0.005 m/s^2 acceleration, 0.3 deg roll, 0.6 deg yaw; others 0."""
    n = NoiseConfig()
    assert (n.velocity, n.acceleration) == (0.02, 0.005)
    assert n.roll == deg_to_rad(0.3) and n.yaw == deg_to_rad(0.6)
    assert n.angular_velocity == n.yaw_rate == n.position == n.steer == 0.0
    with pytest.raises(ValueError, match='velocity'):
        NoiseConfig(velocity=-1.0)
    with pytest.raises(ValueError, match='yaw'):
        NoiseConfig(yaw=float('nan'))


def _many_samples(model, x, out, n):
    imu, odom, enc = [], [], []
    for _ in range(n):
        imu.append(model.imu(x, out))
        odom.append(model.odom(x, out))
        enc.append(model.encoders(x, (1.0, 2.0)))
    return imu, odom, enc


def test_noise_statistics_match_the_configured_sigmas():
    """Sample std within 3 % of sigma (N = 20000: 6 standard errors), mean ~ 0."""
    p = LagrangianParams()
    noise = NoiseConfig(angular_velocity=0.01, yaw_rate=0.02, position=0.1, steer=0.003,
                        steer_rate=0.03, wheel_speed=0.5)
    model = SensorModel(p, noise, seed=42)
    x = initial_state(p, v0=5.0, phi=0.1, psi=0.4)
    out = np.zeros(len(OUT))
    from moto_dynamics.lagrangian.model import evaluate
    evaluate(x, np.zeros(3), p.to_array(), np.empty(len(S)), out)
    n = 20000
    imu, odom, enc = _many_samples(model, x, out, n)
    truth_imu = imu_truth(x, out, p)
    truth_odom = odom_truth(x, out)

    def check(values, truth, sigma):
        err = np.asarray(values) - truth
        assert abs(err.std() / sigma - 1.0) < 0.03, (err.std(), sigma)
        assert abs(err.mean()) < 5.0 * sigma / math.sqrt(n)

    check([s.roll for s in imu], truth_imu.roll, noise.roll)
    check([s.yaw for s in imu], truth_imu.yaw, noise.yaw)
    r_y = np.array([frames.quaternion_to_roll_yaw(s.orientation) for s in imu[:2000]])
    np.testing.assert_allclose(r_y[:, 0], [s.roll for s in imu[:2000]], atol=1e-12)
    for axis in range(3):
        check([s.linear_acceleration[axis] for s in imu], truth_imu.linear_acceleration[axis],
              noise.acceleration)
        check([s.angular_velocity[axis] for s in imu], truth_imu.angular_velocity[axis],
              noise.angular_velocity)
    check([s.v_x for s in odom], truth_odom.v_x, noise.velocity)
    check([s.v_y for s in odom], truth_odom.v_y, noise.velocity)
    check([s.yaw for s in odom], truth_odom.yaw, noise.yaw)
    check([s.yaw_rate for s in odom], truth_odom.yaw_rate, noise.yaw_rate)
    check([s.x for s in odom], truth_odom.x, noise.position)
    check([s.steer for s in enc], frames.steer_to_ros(x[S.steer]), noise.steer)
    check([s.rear_rate for s in enc], x[S.omega_r], noise.wheel_speed)
    assert all(s.front_angle == 1.0 and s.rear_angle == 2.0 for s in enc)
    # covariances are sigma^2 of the model
    s = imu[0]
    assert s.orientation_covariance[0] == noise.roll ** 2
    assert s.orientation_covariance[8] == noise.yaw ** 2
    assert s.linear_acceleration_covariance[4] == noise.acceleration ** 2
    assert s.angular_velocity_covariance[8] == noise.angular_velocity ** 2
    o = odom[0]
    assert o.twist_covariance[0] == o.twist_covariance[7] == noise.velocity ** 2
    assert o.twist_covariance[35] == noise.yaw_rate ** 2
    assert o.pose_covariance[35] == noise.yaw ** 2 and o.pose_covariance[0] == noise.position ** 2


def test_same_seed_same_samples_other_seed_other_samples():
    """The noise stream is a function of the seed only; reset restarts it."""
    p = LagrangianParams()
    x = initial_state(p, v0=3.0)
    out = np.zeros(len(OUT))
    a = SensorModel(p, NoiseConfig(), seed=5)
    b = SensorModel(p, NoiseConfig(), seed=5)
    c = SensorModel(p, NoiseConfig(), seed=6)
    sa = _many_samples(a, x, out, 50)
    sb = _many_samples(b, x, out, 50)
    sc = _many_samples(c, x, out, 50)
    ra = [s.linear_acceleration.tobytes() for s in sa[0]]
    assert ra == [s.linear_acceleration.tobytes() for s in sb[0]]
    assert [s.v_x for s in sa[1]] == [s.v_x for s in sb[1]]
    assert ra != [s.linear_acceleration.tobytes() for s in sc[0]]
    a.reset(5)
    assert [s.linear_acceleration.tobytes() for s in _many_samples(a, x, out, 50)[0]] == ra


def test_changing_one_level_leaves_the_other_channels_alone():
    """Fixed draws per sample: the roll noise does not shift when the velocity level changes."""
    p = LagrangianParams()
    x = initial_state(p, v0=3.0)
    out = np.zeros(len(OUT))
    a = SensorModel(p, NoiseConfig(), seed=9)
    b = SensorModel(p, NoiseConfig(velocity=0.0, acceleration=0.0), seed=9)
    sa = _many_samples(a, x, out, 20)
    sb = _many_samples(b, x, out, 20)
    assert [s.roll for s in sa[0]] == [s.roll for s in sb[0]]
    assert all(s.v_x == x[S.v_rx] for s in sb[1])


def test_noiseless_samples_equal_truth():
    """With zero noise the samples are the ground truth."""
    p = LagrangianParams()
    xs, outs = _trajectory(p, n=300)
    model = SensorModel(p, NoiseConfig.noiseless(), seed=1)
    imu = model.imu(xs[-1], outs[-1])
    np.testing.assert_array_equal(imu.linear_acceleration,
                                  imu_truth(xs[-1], outs[-1], p).linear_acceleration)
    assert imu.orientation_covariance == (0.0,) * 9


def test_wheel_angles_integrate_the_spin_rate():
    """Trapezoidal spin angle over a period; positive rolling forward."""
    p = LagrangianParams()
    a = initial_state(p, v0=3.0)
    b = initial_state(p, v0=3.3)
    f, r = integrate_wheel_angles((1.0, 2.0), a, b, 0.01)
    assert math.isclose(f, 1.0 + 0.005 * (10.0 + 11.0), rel_tol=1e-12)
    assert math.isclose(r, 2.0 + 0.005 * (10.0 + 11.0), rel_tol=1e-12)


def test_ground_truth_vector_is_self_describing_with_ros_signs():
    """Every entry is '<name> [<unit>]'; lateral and yaw quantities carry ROS signs."""
    p = LagrangianParams()
    xs, outs = _trajectory(p, n=700)
    x, out = xs[-1], outs[-1]
    v = ground_truth_state(x, out, fallen=False, status=0)
    assert len(v) == len(GROUND_TRUTH_NAMES) == len(set(GROUND_TRUTH_NAMES))
    assert all(n.count('[') == 1 and n.endswith(']') for n in GROUND_TRUTH_NAMES)
    d = dict(zip(GROUND_TRUTH_NAMES, v))
    assert d['y [m]'] == -x[S.Y] and d['yaw [rad]'] == -x[S.psi]
    assert d['roll [rad]'] == x[S.phi] and d['steer [rad]'] == -x[S.steer]
    assert d['v_ry [m/s]'] == -x[S.v_ry] and d['yaw_rate [rad/s]'] == -out[3]
    assert d['fallen [1]'] == 0.0
    for name in ('slip_ratio_front [1]', 'slip_angle_rear [rad]', 'normal_load_front [N]',
                 'tyre_force_rear_y [N]', 'sigma [1]', 'tyre_saturated_front [1]'):
        assert name in d
    assert ground_truth_state(x, out, fallen=True, status=1)[-2:].tolist() == [1.0, 1.0]
