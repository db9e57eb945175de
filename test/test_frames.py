"""SAE <-> REP 103 adapter: rotations, quaternions and the contract's sign conventions."""

import math

from moto_dynamics import frames
from moto_dynamics.lagrangian.model import evaluate, initial_state, OUT, S
from moto_dynamics.params import LagrangianParams
from moto_dynamics.sensors import imu_truth, odom_truth, specific_force
from moto_dynamics.units import G_STANDARD
import numpy as np
import pytest


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _quat_matrix(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _outputs(x, u=(0.0, 0.0, 0.0), p=None):
    p = LagrangianParams() if p is None else p
    dx = np.empty(len(S))
    out = np.empty(len(OUT))
    evaluate(np.asarray(x, float), np.asarray(u, float), p.to_array(), dx, out)
    return out


def test_conjugation_by_t_gives_rz_minus_psi_rx_phi():
    """R_ros = T R_sae T = Rz(-psi) Rx(phi) (the module docstring's proof, numerically)."""
    rng = np.random.default_rng(3)
    T = frames.T_SAE_ROS
    for psi, phi in rng.uniform(-3.0, 3.0, size=(50, 2)):
        r_sae = _rz(psi) @ _rx(phi)
        np.testing.assert_allclose(T @ r_sae @ T, _rz(-psi) @ _rx(phi), atol=1e-15)
        np.testing.assert_allclose(
            frames.rotation_ros(frames.roll_to_ros(phi), frames.yaw_to_ros(psi)),
            T @ r_sae @ T, atol=1e-15)


def test_vector_and_scalar_conversions():
    """Vectors map to (x, -y, -z); positions, yaw, steer and lateral flip; roll does not."""
    np.testing.assert_array_equal(frames.vector_to_ros([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])
    np.testing.assert_array_equal(frames.vector_from_ros(frames.vector_to_ros([1, 2, 3])),
                                  [1.0, 2.0, 3.0])
    assert frames.position_to_ros(3.0, 4.0) == (3.0, -4.0)
    assert frames.position_from_ros(*frames.position_to_ros(3.0, 4.0)) == (3.0, 4.0)
    assert frames.yaw_to_ros(0.3) == -0.3 and frames.yaw_from_ros(-0.3) == 0.3
    assert frames.roll_to_ros(0.3) == 0.3 and frames.roll_from_ros(0.3) == 0.3
    assert frames.steer_to_ros(0.2) == -0.2 and frames.steer_from_ros(-0.2) == 0.2
    assert frames.lateral_to_ros(0.5) == -0.5
    assert frames.yaw_rate_to_ros(0.1) == -0.1
    np.testing.assert_array_equal(frames.command_to_sae(0.5, 10.0, 12.0), [-0.5, 10.0, 12.0])
    np.testing.assert_array_equal(frames.command_from_sae(frames.command_to_sae(0.5, 1, 2)),
                                  [0.5, 1.0, 2.0])


def test_roll_positive_is_right_side_down_in_both_conventions():
    """A positive roll lowers the right side: SAE +y (right) gains +z (down), ROS -y loses z."""
    phi = 0.2
    right_sae = _rx(phi) @ np.array([0.0, 1.0, 0.0])
    assert right_sae[2] > 0.0   # SAE z points down: right side down
    right_ros = frames.rotation_ros(frames.roll_to_ros(phi), 0.0) @ np.array([0.0, -1.0, 0.0])
    assert right_ros[2] < 0.0   # ROS z points up: right side down


def test_body_rate_matches_rotation_derivative():
    """imu_link angular velocity equals the skew part of R^T dR/dt (finite difference)."""
    roll, yaw, roll_rate, yaw_rate, h = 0.3, 1.1, 0.7, -0.4, 1e-6
    r0 = frames.rotation_ros(roll - roll_rate * h, yaw - yaw_rate * h)
    r1 = frames.rotation_ros(roll + roll_rate * h, yaw + yaw_rate * h)
    r = frames.rotation_ros(roll, yaw)
    w_hat = r.T @ (r1 - r0) / (2 * h)
    w = np.array([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]])
    np.testing.assert_allclose(frames.body_rate_ros(roll, roll_rate, yaw_rate), w, atol=1e-8)


@pytest.mark.parametrize('roll,yaw', [(0.0, 0.0), (0.3, 2.0), (-1.2, -3.0), (0.9, 3.1),
                                      (-0.01, 1e-9), (1.4, -1.5)])
def test_quaternion_round_trip_and_matrix(roll, yaw):
    """q(roll, yaw) is unit, matches Rz(yaw) Rx(roll), and decodes back with zero pitch."""
    q = frames.quaternion_from_roll_yaw(roll, yaw)
    assert math.isclose(np.linalg.norm(q), 1.0, rel_tol=1e-15)
    np.testing.assert_allclose(_quat_matrix(q), frames.rotation_ros(roll, yaw), atol=1e-15)
    r, p, y = frames.quaternion_to_roll_pitch_yaw(q)
    assert abs(p) < 1e-12
    np.testing.assert_allclose([r, y], [roll, yaw], atol=1e-12)
    np.testing.assert_allclose(frames.quaternion_to_roll_yaw(-q), [roll, yaw], atol=1e-12)
    np.testing.assert_allclose(frames.quaternion_to_roll_yaw(3.0 * q), [roll, yaw], atol=1e-12)


def test_quaternion_random_round_trip_and_yaw_wrap():
    """Random angles round-trip; yaw decodes wrapped into (-pi, pi]."""
    rng = np.random.default_rng(7)
    for roll, yaw in zip(rng.uniform(-1.5, 1.5, 200), rng.uniform(-20.0, 20.0, 200)):
        r, y = frames.quaternion_to_roll_yaw(frames.quaternion_from_roll_yaw(roll, yaw))
        assert math.isclose(r, roll, abs_tol=1e-12)
        assert math.isclose(math.remainder(y - yaw, 2 * math.pi), 0.0, abs_tol=1e-12)
    np.testing.assert_allclose(frames.quaternion_from_yaw(0.5),
                               frames.quaternion_from_roll_yaw(0.0, 0.5))
    with pytest.raises(ValueError):
        frames.quaternion_to_roll_yaw([0.0, 0.0, 0.0, 0.0])


def test_left_turn_signs_from_the_plant_kinematics():
    """Left steer (ROS > 0) makes the plant yaw counter-clockwise: ROS yaw rate > 0."""
    p = LagrangianParams()
    x = initial_state(p, v0=5.0, steer=frames.steer_from_ros(0.05))
    out = _outputs(x, p=p)
    assert out[OUT.psi_dot] < 0.0       # SAE: clockwise positive, so a left turn is negative
    odom = odom_truth(x, out)
    assert odom.yaw_rate > 0.0          # ROS: counter-clockwise positive
    assert math.isclose(odom.yaw_rate, 5.0 * math.tan(0.05) * math.cos(p.xi) / p.l,
                        rel_tol=1e-12)
    imu = imu_truth(x, out, p)
    assert imu.angular_velocity[2] > 0.0
    # a leaning left-turn state in SAE numbers maps to the contract's signs
    x[S.phi] = -0.2
    out = _outputs(x, p=p)
    truth = odom_truth(x, out, full_attitude=True)
    assert truth.yaw_rate > 0.0 and truth.roll < 0.0 and frames.steer_to_ros(x[S.steer]) > 0.0
    r, y = frames.quaternion_to_roll_yaw(truth.orientation)
    assert r < 0.0 and math.isclose(r, -0.2, rel_tol=1e-12)


def test_specific_force_upright_at_rest_is_plus_g_up():
    """REP 145: at rest upright the accelerometer reads (0, 0, +g) in imu_link."""
    p = LagrangianParams()
    x = initial_state(p, v0=0.0)
    out = _outputs(x, p=p)
    np.testing.assert_allclose(specific_force(x, out, p), [0.0, 0.0, G_STANDARD], atol=1e-12)
    imu = imu_truth(x, out, p)
    np.testing.assert_allclose(imu.orientation, [0.0, 0.0, 0.0, 1.0], atol=0.0)
    np.testing.assert_allclose(imu.angular_velocity, [0.0, 0.0, 0.0], atol=0.0)
