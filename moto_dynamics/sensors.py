"""
Sensor models of the riderless bike: IMU, odometry, encoders and ground truth (no ROS).

Every function takes the plant state ``x`` (SAE, :data:`moto_dynamics.lagrangian.model.S` order)
and the outputs ``out`` (:data:`moto_dynamics.lagrangian.model.OUT` order, e.g.
``plant.outputs()['_out']``) and returns samples in ROS axes (REP 103; signs converted by
:mod:`moto_dynamics.frames` only). The samples are what ``/imu/data``, ``/odom`` and
``/joint_states`` carry (``docs/interface.md``):

- IMU (REP 145), in ``imu_link`` (fixed to the rear frame, axes parallel to ``base_link``):
  orientation ``Rz(yaw) Rx(roll)``; angular velocity
  ``(roll_rate, yaw_rate sin(roll), yaw_rate cos(roll))``; specific force
  ``f = R^T (a_P - g)`` at the IMU point ``P`` (``params.imu_x`` forward of C2 and
  ``params.imu_z`` above it in the rear frame), where ``a_P`` comes from
  :func:`moto_dynamics.lagrangian.model.point_acceleration` and ``g = (0, 0, +g)`` in SAE. Upright
  at rest this reads ``(0, 0, -g)`` SAE, i.e. ``(0, 0, +g)`` ROS, as REP 145 requires.
- Odometry: C2 position in ``odom`` with a yaw-only orientation; twist in ``base_footprint``:
  ``(v_rx, v_ry, yaw_rate)``.
- Encoders: steer angle and rate, wheel spin angles (integrated by the caller, e.g. with
  :func:`integrate_wheel_angles`) and spin rates.

Noise is white and Gaussian, from one ``numpy.random.Generator`` seeded by the caller. Every
sample draws the same count of standard normals whatever the levels, so a given seed gives the
same stream, and changing one level leaves the other channels' noise unchanged. Message
covariances are the variances ``sigma^2`` of this model (0 where a channel is exact). The
default levels are the paper's Sec. 5.4 (Yi and Zhang): 0.02 m/s velocity, 0.005 m/s^2
acceleration, 0.3 deg roll and 0.6 deg yaw.
"""

from dataclasses import dataclass
import math

import numpy as np

from . import frames
from .lagrangian.model import OUT, point_acceleration, S
from .noise import NoiseConfig
from .params import LagrangianParams

__all__ = ['NoiseConfig', 'ImuSample', 'OdomSample', 'EncoderSample', 'SensorModel',
           'specific_force', 'imu_truth', 'odom_truth', 'encoder_truth',
           'integrate_wheel_angles', 'ground_truth_state', 'GROUND_TRUTH_NAMES']


@dataclass(frozen=True)
class ImuSample:
    """One ``sensor_msgs/Imu`` sample in ``imu_link`` (ROS axes, SI)."""

    roll: float                         #: measured roll [rad]
    yaw: float                          #: measured yaw [rad]
    orientation: np.ndarray             #: quaternion (x, y, z, w) of Rz(yaw) Rx(roll)
    angular_velocity: np.ndarray        #: [rad/s], imu_link axes
    linear_acceleration: np.ndarray     #: specific force [m/s^2], imu_link axes
    orientation_covariance: tuple       #: 9 entries, row major, about x, y, z [rad^2]
    angular_velocity_covariance: tuple  #: 9 entries [rad^2/s^2]
    linear_acceleration_covariance: tuple  #: 9 entries [m^2/s^4]
    pitch: float = 0.0                  #: pitch [rad] (ZYX); 0 for the Lagrangian rear frame


@dataclass(frozen=True)
class OdomSample:
    """One ``nav_msgs/Odometry`` sample: pose of C2 in ``odom``, twist in ``base_footprint``."""

    x: float                  #: C2 position east [m]
    y: float                  #: C2 position north [m]
    yaw: float                #: yaw [rad] (unwrapped)
    roll: float               #: roll [rad]; 0 on /odom (yaw-only), the true roll on ground truth
    orientation: np.ndarray   #: quaternion (x, y, z, w) of Rz(yaw) Rx(roll)
    v_x: float                #: v_rx [m/s]
    v_y: float                #: v_ry, lateral sliding, positive left [m/s]
    yaw_rate: float           #: [rad/s], counter-clockwise positive
    roll_rate: float          #: [rad/s]; 0 on /odom
    pose_covariance: tuple    #: 36 entries (x, y, z, rot x, rot y, rot z)
    twist_covariance: tuple   #: 36 entries


@dataclass(frozen=True)
class EncoderSample:
    """One ``sensor_msgs/JointState`` sample (ROS signs)."""

    steer: float        #: steer angle, positive left [rad]
    steer_rate: float   #: steer rate [rad/s]
    front_angle: float  #: front wheel spin angle, positive rolling forward [rad]
    rear_angle: float   #: rear wheel spin angle [rad]
    front_rate: float   #: front wheel spin rate [rad/s]
    rear_rate: float    #: rear wheel spin rate [rad/s]


def _diag3(a: float, b: float, c: float) -> tuple:
    """Return a row-major 3x3 diagonal covariance."""
    return (a, 0.0, 0.0, 0.0, b, 0.0, 0.0, 0.0, c)


def _diag6(values) -> tuple:
    """Return a row-major 6x6 diagonal covariance."""
    cov = [0.0] * 36
    for i, v in enumerate(values):
        cov[7 * i] = float(v)
    return tuple(cov)


def specific_force(x: np.ndarray, out: np.ndarray, params: LagrangianParams) -> np.ndarray:
    """
    Return the specific force at the IMU point in ``imu_link`` axes (ROS) [m/s^2].

    ``f = Rx(phi)^T (a_P - g)`` in SAE with ``g = (0, 0, +g)`` (z down), where ``a_P`` is the
    acceleration of the IMU point in the yawed wheel-base frame; then ``T`` to ROS axes.

    :param x: plant state (SAE)
    :param out: plant outputs at ``x``
    :param params: plant parameters (``imu_x``, ``imu_z``, ``g``)
    """
    a = point_acceleration(np.asarray(x, dtype=np.float64), np.asarray(out, dtype=np.float64),
                           params.imu_x, params.imu_z)
    f_wb = np.array([a[0], a[1], a[2] - params.g])   # wheel-base frame, SAE
    phi = float(x[S.phi])
    c, s = math.cos(phi), math.sin(phi)
    # Rx(phi)^T: yawed frame -> rolled rear frame
    f_body = np.array([f_wb[0], c * f_wb[1] + s * f_wb[2], -s * f_wb[1] + c * f_wb[2]])
    return frames.vector_to_ros(f_body)


def imu_truth(x: np.ndarray, out: np.ndarray, params: LagrangianParams) -> ImuSample:
    """Return the noise-free IMU sample (zero covariances)."""
    roll = frames.roll_to_ros(x[S.phi])
    yaw = frames.yaw_to_ros(x[S.psi])
    yaw_rate = frames.yaw_rate_to_ros(out[OUT.psi_dot])
    zero = _diag3(0.0, 0.0, 0.0)
    return ImuSample(
        roll=roll, yaw=yaw, orientation=frames.quaternion_from_roll_yaw(roll, yaw),
        angular_velocity=frames.body_rate_ros(roll, float(x[S.phi_dot]), yaw_rate),
        linear_acceleration=specific_force(x, out, params),
        orientation_covariance=zero, angular_velocity_covariance=zero,
        linear_acceleration_covariance=zero)


def odom_truth(x: np.ndarray, out: np.ndarray, full_attitude: bool = False) -> OdomSample:
    """
    Return the noise-free odometry of C2 (zero covariances).

    :param x: plant state (SAE)
    :param out: plant outputs at ``x``
    :param full_attitude: include roll and roll rate (ground truth) instead of yaw only
    """
    px, py = frames.position_to_ros(x[S.X], x[S.Y])
    yaw = frames.yaw_to_ros(x[S.psi])
    roll = frames.roll_to_ros(x[S.phi]) if full_attitude else 0.0
    return OdomSample(
        x=px, y=py, yaw=yaw, roll=roll, orientation=frames.quaternion_from_roll_yaw(roll, yaw),
        v_x=float(x[S.v_rx]), v_y=frames.lateral_to_ros(x[S.v_ry]),
        yaw_rate=frames.yaw_rate_to_ros(out[OUT.psi_dot]),
        roll_rate=float(x[S.phi_dot]) if full_attitude else 0.0,
        pose_covariance=_diag6([0.0] * 6), twist_covariance=_diag6([0.0] * 6))


def encoder_truth(x: np.ndarray, wheel_angles=(0.0, 0.0)) -> EncoderSample:
    """Return the noise-free encoder sample; ``wheel_angles`` = (front, rear) [rad]."""
    return EncoderSample(
        steer=frames.steer_to_ros(x[S.steer]), steer_rate=frames.steer_to_ros(x[S.steer_rate]),
        front_angle=float(wheel_angles[0]), rear_angle=float(wheel_angles[1]),
        front_rate=float(x[S.omega_f]), rear_rate=float(x[S.omega_r]))


def integrate_wheel_angles(angles, x_before: np.ndarray, x_after: np.ndarray,
                           duration: float) -> tuple:
    """
    Advance the wheel spin angles over ``duration`` [s] by the trapezoidal rule.

    :param angles: (front, rear) spin angles at the start [rad]
    :param x_before: plant state at the start
    :param x_after: plant state at the end
    :return: (front, rear) spin angles at the end [rad]
    """
    half = 0.5 * duration
    return (float(angles[0]) + half * (x_before[S.omega_f] + x_after[S.omega_f]),
            float(angles[1]) + half * (x_before[S.omega_r] + x_after[S.omega_r]))


class SensorModel:
    """Noisy IMU, odometry and encoder samples with a seeded ``numpy`` generator."""

    #: standard normals drawn per IMU, odometry and encoder sample (fixed, see module doc)
    N_IMU = 8
    N_ODOM = 6
    N_ENC = 4

    def __init__(self, params: LagrangianParams, noise: NoiseConfig = NoiseConfig(),
                 seed: int = 0):
        """
        Create the model.

        :param params: plant parameters (IMU lever arm, gravity); None for a plant that
            supplies its own noise-free samples (only the ``noisy_*`` methods are used)
        :param noise: noise levels
        :param seed: seed of ``numpy.random.default_rng``
        """
        self.params = params
        self.noise = noise
        self.reset(seed)

    def reset(self, seed: int) -> None:
        """Restart the noise stream from ``seed``."""
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)

    def imu(self, x: np.ndarray, out: np.ndarray) -> ImuSample:
        """Return a noisy IMU sample (orientation, angular velocity, specific force)."""
        return self.noisy_imu(imu_truth(x, out, self.params))

    def noisy_imu(self, t: ImuSample) -> ImuSample:
        """Return the noise-free IMU sample ``t`` (of any plant) with this model's noise."""
        n = self.noise
        e = self.rng.standard_normal(self.N_IMU)
        roll = t.roll + n.roll * e[0]
        yaw = t.yaw + n.yaw * e[1]
        return ImuSample(
            roll=roll, yaw=yaw,
            orientation=frames.quaternion_from_roll_pitch_yaw(roll, t.pitch, yaw),
            angular_velocity=t.angular_velocity + n.angular_velocity * e[2:5],
            linear_acceleration=t.linear_acceleration + n.acceleration * e[5:8],
            orientation_covariance=_diag3(n.roll ** 2, 0.0, n.yaw ** 2),
            angular_velocity_covariance=_diag3(*([n.angular_velocity ** 2] * 3)),
            linear_acceleration_covariance=_diag3(*([n.acceleration ** 2] * 3)),
            pitch=t.pitch)

    def odom(self, x: np.ndarray, out: np.ndarray) -> OdomSample:
        """Return a noisy odometry sample (yaw-only orientation)."""
        return self.noisy_odom(odom_truth(x, out))

    def noisy_odom(self, t: OdomSample) -> OdomSample:
        """Return the noise-free odometry ``t`` (yaw only) with this model's noise."""
        n = self.noise
        e = self.rng.standard_normal(self.N_ODOM)
        yaw = t.yaw + n.yaw * e[2]
        return OdomSample(
            x=t.x + n.position * e[0], y=t.y + n.position * e[1], yaw=yaw, roll=0.0,
            orientation=frames.quaternion_from_yaw(yaw),
            v_x=t.v_x + n.velocity * e[3], v_y=t.v_y + n.velocity * e[4],
            yaw_rate=t.yaw_rate + n.yaw_rate * e[5], roll_rate=0.0,
            pose_covariance=_diag6([n.position ** 2, n.position ** 2, 0.0, 0.0, 0.0,
                                    n.yaw ** 2]),
            twist_covariance=_diag6([n.velocity ** 2, n.velocity ** 2, 0.0, 0.0, 0.0,
                                     n.yaw_rate ** 2]))

    def encoders(self, x: np.ndarray, wheel_angles=(0.0, 0.0)) -> EncoderSample:
        """Return a noisy encoder sample; ``wheel_angles`` = (front, rear) [rad], exact."""
        return self.noisy_encoders(encoder_truth(x, wheel_angles))

    def noisy_encoders(self, t: EncoderSample) -> EncoderSample:
        """Return the noise-free encoder sample ``t`` with this model's noise (angles exact)."""
        n = self.noise
        e = self.rng.standard_normal(self.N_ENC)
        return EncoderSample(
            steer=t.steer + n.steer * e[0], steer_rate=t.steer_rate + n.steer_rate * e[1],
            front_angle=t.front_angle, rear_angle=t.rear_angle,
            front_rate=t.front_rate + n.wheel_speed * e[2],
            rear_rate=t.rear_rate + n.wheel_speed * e[3])


# (name [unit], source, index, sign): the ground-truth state vector, REP 103 signs.
# source 'x' is the state, 'out' the outputs; sign -1 flips SAE y / z / clockwise quantities.
_GT = (
    ('x [m]', 'x', S.X, 1.0),
    ('y [m]', 'x', S.Y, -1.0),
    ('yaw [rad]', 'x', S.psi, -1.0),
    ('roll [rad]', 'x', S.phi, 1.0),
    ('roll_rate [rad/s]', 'x', S.phi_dot, 1.0),
    ('v_rx [m/s]', 'x', S.v_rx, 1.0),
    ('v_ry [m/s]', 'x', S.v_ry, -1.0),
    ('steer [rad]', 'x', S.steer, -1.0),
    ('steer_rate [rad/s]', 'x', S.steer_rate, -1.0),
    ('front_wheel_speed [rad/s]', 'x', S.omega_f, 1.0),
    ('rear_wheel_speed [rad/s]', 'x', S.omega_r, 1.0),
    ('slip_ratio_front [1]', 'out', OUT.lam_s_f, 1.0),
    ('slip_ratio_rear [1]', 'out', OUT.lam_s_r, 1.0),
    ('side_slip_ratio_front [1]', 'x', S.lam_g_f, -1.0),
    ('side_slip_ratio_rear [1]', 'x', S.lam_g_r, -1.0),
    ('a_Gx_lagged [m/s^2]', 'x', S.a_Gx, 1.0),
    ('yaw_rate [rad/s]', 'out', OUT.psi_dot, -1.0),
    ('yaw_accel [rad/s^2]', 'out', OUT.psi_ddot, -1.0),
    ('roll_accel [rad/s^2]', 'out', OUT.phi_ddot, 1.0),
    ('v_rx_dot [m/s^2]', 'out', OUT.v_rx_dot, 1.0),
    ('v_ry_dot [m/s^2]', 'out', OUT.v_ry_dot, -1.0),
    ('sigma [1]', 'out', OUT.sigma, -1.0),
    ('omega_sigma [1/s]', 'out', OUT.omega_sigma, -1.0),
    ('slip_angle_front [rad]', 'out', OUT.gamma_f, -1.0),
    ('slip_angle_rear [rad]', 'out', OUT.gamma_r, -1.0),
    ('normal_load_front [N]', 'out', OUT.F_fz, 1.0),
    ('normal_load_rear [N]', 'out', OUT.F_rz, 1.0),
    ('tyre_force_front_x [N]', 'out', OUT.F_fx, 1.0),
    ('tyre_force_front_y [N]', 'out', OUT.F_fy, -1.0),
    ('tyre_force_rear_x [N]', 'out', OUT.F_rx, 1.0),
    ('tyre_force_rear_y [N]', 'out', OUT.F_ry, -1.0),
    ('tyre_saturated_front [1]', 'out', OUT.sat_f, 1.0),
    ('tyre_saturated_rear [1]', 'out', OUT.sat_r, 1.0),
    ('camber_front [rad]', 'out', OUT.camber_f, 1.0),
    ('steering_moment [N m]', 'out', OUT.M_s, -1.0),
    ('servo_torque [N m]', 'out', OUT.tau_s, -1.0),
    ('a_Gx [m/s^2]', 'out', OUT.a_Gx_true, 1.0),
)

#: Names of :func:`ground_truth_state`, ``"<quantity> [<unit>]"``, then fallen and status.
GROUND_TRUTH_NAMES = tuple(e[0] for e in _GT) + ('fallen [1]', 'plant_status [1]')


def ground_truth_state(x: np.ndarray, out: np.ndarray, fallen: bool = False,
                       status: int = 0) -> np.ndarray:
    """
    Return the ground-truth vector in :data:`GROUND_TRUTH_NAMES` order, REP 103 signs.

    Lateral quantities (y, v_ry, lateral forces, side-slip ratios and slip angles) are
    positive towards +y (left); yaw, yaw rate, steer, sigma and moments about the steering
    axis are positive counter-clockwise seen from above; roll and camber are positive right
    side down. Longitudinal slip ratios are positive when braking. Tyre forces are on the
    bike, the front ones in the front-wheel frame. ``plant_status`` is 0 ok, 1 fallen,
    2 stopped on a non-finite state.

    :param x: plant state (SAE)
    :param out: plant outputs at ``x``
    :param fallen: the plant has fallen
    :param status: plant status code
    """
    v = np.empty(len(GROUND_TRUTH_NAMES))
    for i, (_name, src, idx, sign) in enumerate(_GT):
        v[i] = sign * float(x[idx] if src == 'x' else out[idx])
    v[-2] = 1.0 if fallen else 0.0
    v[-1] = float(status)
    return v
