"""
State estimation from the bike's own sensors (IMU, odometry, encoders), SAE, no ROS.

Produces the :class:`~moto_control.eic.BikeState` the controller reads. Inputs are plain
numbers in SAE axes (x forward, y right, z down; yaw clockwise seen from above), one
:class:`SensorReading` per control period; :func:`reading_from_samples` builds it from the
ROS-axes samples of :mod:`moto_dynamics.sensors` through :mod:`moto_dynamics.frames` (the one
SAE/REP 103 adapter). Ground truth is never read.

Filters (each a steady-state Kalman filter, gains from the discrete Riccati equation at
construction):

- roll ``[phi, phi']``: measured roll (IMU orientation, sigma 0.3 deg in the paper) and roll
  rate (gyro x, sigma ``gyro``); white roll-acceleration model;
- yaw ``[psi, psi']``: the IMU and odometry yaws (0.6 deg each, independent: averaged) and the
  yaw rate (gyro, converted from body rates ``(phi', psi' s_phi, psi' c_phi)``, averaged with
  the odometry yaw rate); innovations wrapped to (-pi, pi];
- velocities ``[v, v']`` for ``v_rx`` and ``v_ry``: odometry twist (0.02 m/s); white-jerk
  model. The accelerometer (0.005 m/s^2) is not fused: its specific force mixes gravity
  through the roll and the lever arm of the IMU, and the velocity filter already removes the
  0.02 m/s noise well inside the controller's bandwidth;
- position, steer angle and rate, wheel speeds: passed through (odometry / encoders).

``sigma`` follows from the steer angle and the filtered roll by eq. (3) inside the
controller. The design noise levels are :class:`EstimatorConfig`; the process noises set the
bandwidths (see ``gains``).
"""

from dataclasses import dataclass, field
import math
from typing import NamedTuple, Optional, Tuple

import numpy as np

from .eic import BikeState
from .errors import ControllerError

__all__ = ['EstimatorConfig', 'SensorReading', 'EstimatorState', 'kf2_gain',
           'estimator_init', 'estimator_update', 'reading_from_samples', 'euler_rates']


def _dare(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """
    Return the stabilising ``X`` of ``a'Xa - X - a'Xb (r + b'Xb)^-1 b'Xa + q = 0``.

    The structured doubling algorithm (Chu, Fan and Lin 2005): ``A <- A (I + G H)^-1 A``,
    ``G <- G + A (I + G H)^-1 G A'``, ``H <- H + A' H (I + G H)^-1 A`` from ``a``,
    ``b r^-1 b'``, ``q``; ``H`` converges quadratically to ``X``. The same equation and
    arguments as ``scipy.linalg.solve_discrete_are`` (which imports in ~0.3 s: this is
    numpy only, for the controller's start-up); test_estimator checks the two agree.
    """
    n = a.shape[0]
    A, G, H = a.copy(), b @ np.linalg.solve(r, b.T), q.copy()
    eye = np.eye(n)
    for _ in range(100):
        W = np.linalg.inv(eye + G @ H)
        H_next = H + A.T @ H @ W @ A
        G = G + A @ W @ G @ A.T
        A = A @ W @ A
        G = 0.5 * (G + G.T)
        H_next = 0.5 * (H_next + H_next.T)
        change = np.max(np.abs(H_next - H)) / np.max(np.abs(H_next))
        H = H_next
        if change <= 1e-15:
            return H
    if change <= 1e-10:         # settled but for rounding (none in 3000 random filters)
        return H
    raise ControllerError('estimator: the Riccati equation did not converge')


def kf2_gain(dt: float, q: float, r_angle: float, r_rate: float = math.inf) -> np.ndarray:
    """
    Return the steady-state Kalman gain (2 x m) of ``[theta, theta']`` with white accel.

    Model ``theta'' = w``, ``E[w w] = q delta`` (continuous), discretised exactly:
    ``Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]``. Measurements: ``theta`` (variance
    ``r_angle``) and, if ``r_rate`` is finite, ``theta'`` (variance ``r_rate``).

    :param dt: period [s]
    :param q: process noise density [unit^2/s^3]
    :param r_angle: variance of the angle measurement [unit^2]
    :param r_rate: variance of the rate measurement [unit^2/s^2]
    """
    F = np.array([[1.0, dt], [0.0, 1.0]])
    Q = q * np.array([[dt ** 3 / 3.0, dt ** 2 / 2.0], [dt ** 2 / 2.0, dt]])
    if math.isfinite(r_rate):
        H = np.eye(2)
        R = np.diag([r_angle, r_rate])
    else:
        H = np.array([[1.0, 0.0]])
        R = np.array([[r_angle]])
    P = _dare(F.T, H.T, Q, R)                       # a priori covariance
    S = H @ P @ H.T + R
    return P @ H.T @ np.linalg.inv(S)


@dataclass(frozen=True)
class EstimatorConfig:
    """Noise levels (1 sigma, SI) and process noises of the filters."""

    dt: float = 0.01                              #: update period [s]
    roll: float = math.radians(0.3)               #: IMU roll noise [rad]
    yaw: float = math.radians(0.6)                #: IMU / odometry yaw noise, each [rad]
    gyro: float = 0.002                           #: gyro noise, each axis [rad/s] (assumed)
    velocity: float = 0.02                        #: odometry velocity noise [m/s]
    q_roll: float = 20.0                          #: roll-acceleration density [rad^2/s^3]
    q_yaw: float = 5.0                            #: yaw-acceleration density [rad^2/s^3]
    q_vel: float = 20.0                           #: jerk density [m^2/s^5]
    gains: Tuple = field(default=(), compare=False, repr=False)

    def __post_init__(self):
        """Validate and compute the steady-state gains."""
        vals = (self.dt, self.roll, self.yaw, self.gyro, self.velocity, self.q_roll,
                self.q_yaw, self.q_vel)
        if not all(math.isfinite(v) and v > 0.0 for v in vals):
            raise ControllerError('estimator: every noise level and density must be > 0')
        K_roll = kf2_gain(self.dt, self.q_roll, self.roll ** 2, self.gyro ** 2)
        # two yaw angles and two yaw rates, averaged: variances halve
        K_yaw = kf2_gain(self.dt, self.q_yaw, 0.5 * self.yaw ** 2, 0.5 * self.gyro ** 2)
        K_vel = kf2_gain(self.dt, self.q_vel, self.velocity ** 2)
        object.__setattr__(self, 'gains', (tuple(map(tuple, K_roll.tolist())),
                                           tuple(map(tuple, K_yaw.tolist())),
                                           tuple(map(tuple, K_vel.tolist()))))


class SensorReading(NamedTuple):
    """One sample of every sensor, SAE axes, SI (what the adapter hands the estimator)."""

    X: float            #: odometry C2 position [m]
    Y: float            #: odometry C2 position [m]
    psi_odom: float     #: odometry yaw [rad]
    v_rx: float         #: odometry twist x [m/s]
    v_ry: float         #: odometry twist y (right) [m/s]
    psi_dot_odom: float  #: odometry yaw rate [rad/s]
    phi: float          #: IMU roll [rad]
    psi_imu: float      #: IMU yaw [rad]
    w_x: float          #: gyro about imu x [rad/s]
    w_y: float          #: gyro about imu y [rad/s]
    w_z: float          #: gyro about imu z [rad/s]
    steer: float        #: steer angle [rad]
    steer_rate: float   #: steer rate [rad/s]
    omega_f: float      #: front wheel spin rate [rad/s]
    omega_r: float      #: rear wheel spin rate [rad/s]


class EstimatorState(NamedTuple):
    """Filter states."""

    phi: float
    phi_dot: float
    psi: float
    psi_dot: float
    v_rx: float
    a_rx: float
    v_ry: float
    a_ry: float


def euler_rates(phi: float, w_y: float, w_z: float) -> float:
    """Return the yaw rate ``psi'`` from body rates ``(phi', psi' s_phi, psi' c_phi)`` [rad/s]."""
    return w_y * math.sin(phi) + w_z * math.cos(phi)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _angle_mean(a: float, b: float) -> float:
    return a + 0.5 * _wrap(b - a)


def estimator_init(cfg: EstimatorConfig, z: SensorReading) -> EstimatorState:
    """Return the filter state initialised at the first reading (rates from the gyro)."""
    psi = _angle_mean(z.psi_odom, z.psi_imu)
    return EstimatorState(z.phi, z.w_x, psi, 0.5 * (euler_rates(z.phi, z.w_y, z.w_z)
                                                    + z.psi_dot_odom),
                          z.v_rx, 0.0, z.v_ry, 0.0)


def _kf2(x, xd, K, z_angle, z_rate, dt, wrap=False):
    """Predict ``[x, xd]`` one step and update with the angle (and rate) measurement."""
    xp = x + dt * xd
    e0 = z_angle - xp
    if wrap:
        e0 = _wrap(e0)
    if z_rate is None:
        return xp + K[0][0] * e0, xd + K[1][0] * e0
    e1 = z_rate - xd
    return (xp + K[0][0] * e0 + K[0][1] * e1, xd + K[1][0] * e0 + K[1][1] * e1)


def estimator_update(cfg: EstimatorConfig, st: EstimatorState, z: SensorReading,
                     fresh: Optional[Tuple[bool, bool, bool]] = None,
                     ages: Tuple[float, float, float] = (0.0, 0.0, 0.0)
                     ) -> Tuple[EstimatorState, BikeState]:
    """
    Return ``(new_state, estimate)`` after one reading (a period ``cfg.dt`` later).

    :param fresh: None (every sensor sampled at this instant: lockstep, offline) or, for
        sensors at their own rates (``sync: latest``, hardware), whether the IMU, odometry
        and encoder parts of ``z`` are new since the last update. A part that is not is not
        fused again: its filters only predict (a multi-rate Kalman filter).
    :param ages: with ``fresh``: the age [s] of the odometry and encoder parts at the
        instant of the update (the IMU's is 0 by definition: its stamp is the instant);
        the passed-through position and steer angle are carried forward by their age with
        the estimated rates (dead reckoning between odometry fixes and encoder samples)
    """
    # the sum is finite when every value is (the check per value only when it is not)
    if not math.isfinite(sum(z)) and not all(math.isfinite(v) for v in z):
        raise ControllerError(f'non-finite sensor reading {z}')
    dt = cfg.dt
    K_roll, K_yaw, K_vel = cfg.gains
    if fresh is None:
        phi, phi_dot = _kf2(st.phi, st.phi_dot, K_roll, z.phi, z.w_x, dt)
        yaw_rate = 0.5 * (euler_rates(phi, z.w_y, z.w_z) + z.psi_dot_odom)
        psi, psi_dot = _kf2(st.psi, st.psi_dot, K_yaw, _angle_mean(z.psi_odom, z.psi_imu),
                            yaw_rate, dt, wrap=True)
        v_rx, a_rx = _kf2(st.v_rx, st.a_rx, K_vel, z.v_rx, None, dt)
        v_ry, a_ry = _kf2(st.v_ry, st.a_ry, K_vel, z.v_ry, None, dt)
        new = EstimatorState(phi, phi_dot, _wrap(psi), psi_dot, v_rx, a_rx, v_ry, a_ry)
        est = BikeState(z.X, z.Y, new.psi, phi, phi_dot, v_rx, v_ry, z.steer, z.steer_rate,
                        z.omega_f, z.omega_r)
        return new, est
    imu, odom, _ = fresh
    _, age_odom, age_enc = ages
    if imu:
        phi, phi_dot = _kf2(st.phi, st.phi_dot, K_roll, z.phi, z.w_x, dt)
    else:
        phi, phi_dot = st.phi + dt * st.phi_dot, st.phi_dot
    # yaw: the fresh one of the two yaws and yaw rates (both: their mean, as above)
    if imu or odom:
        rate_imu = euler_rates(phi, z.w_y, z.w_z)
        if imu and odom:
            yaw = _angle_mean(z.psi_odom, z.psi_imu)
            yaw_rate = 0.5 * (rate_imu + z.psi_dot_odom)
        elif imu:
            yaw, yaw_rate = z.psi_imu, rate_imu
        else:
            yaw, yaw_rate = z.psi_odom, z.psi_dot_odom
        psi, psi_dot = _kf2(st.psi, st.psi_dot, K_yaw, yaw, yaw_rate, dt, wrap=True)
    else:
        psi, psi_dot = st.psi + dt * st.psi_dot, st.psi_dot
    if odom:
        v_rx, a_rx = _kf2(st.v_rx, st.a_rx, K_vel, z.v_rx, None, dt)
        v_ry, a_ry = _kf2(st.v_ry, st.a_ry, K_vel, z.v_ry, None, dt)
    else:
        v_rx, a_rx = st.v_rx + dt * st.a_rx, st.a_rx
        v_ry, a_ry = st.v_ry + dt * st.a_ry, st.a_ry
    new = EstimatorState(phi, phi_dot, _wrap(psi), psi_dot, v_rx, a_rx, v_ry, a_ry)
    # the odometry fix and the steer angle carried forward from their stamps
    X, Y, steer = z.X, z.Y, z.steer
    if age_odom > 0.0:
        c, s = math.cos(new.psi), math.sin(new.psi)
        X += age_odom * (c * v_rx - s * v_ry)
        Y += age_odom * (s * v_rx + c * v_ry)
    if age_enc > 0.0:
        steer += age_enc * z.steer_rate
    est = BikeState(X, Y, new.psi, phi, phi_dot, v_rx, v_ry, steer, z.steer_rate,
                    z.omega_f, z.omega_r)
    return new, est


def reading_from_samples(imu, odom, enc) -> SensorReading:
    """
    Return the SAE reading of ROS-axes samples (``moto_dynamics.sensors``) via ``frames``.

    :param imu: ``ImuSample`` (roll, yaw, angular velocity in imu_link)
    :param odom: ``OdomSample`` (ENU position, yaw, twist in base_footprint)
    :param enc: ``EncoderSample`` (steer positive left, wheel rates)
    """
    from moto_dynamics import frames
    X, Y = frames.position_from_ros(odom.x, odom.y)
    w = frames.vector_from_ros(np.asarray(imu.angular_velocity, dtype=float))
    # lateral_to_ros and yaw_rate_to_ros are sign flips, their own inverses
    return SensorReading(
        float(X), float(Y), frames.yaw_from_ros(odom.yaw), float(odom.v_x),
        frames.lateral_to_ros(odom.v_y), frames.yaw_rate_to_ros(odom.yaw_rate),
        frames.roll_from_ros(imu.roll), frames.yaw_from_ros(imu.yaw),
        float(w[0]), float(w[1]), float(w[2]), frames.steer_from_ros(enc.steer),
        frames.steer_from_ros(enc.steer_rate), float(enc.front_rate), float(enc.rear_rate))
