"""
The one adapter between the paper's SAE axes and ROS REP 103 / REP 105 (ENU) axes.

The plant (:mod:`moto_dynamics.lagrangian.model`) works in the paper's SAE convention: x forward,
y right, z down; yaw ``psi`` clockwise seen from above; steer angle positive to the right.
Every published ROS quantity follows REP 103: x forward, y left, z up; yaw counter-clockwise
seen from above; steer angle positive to the left (right hand about a steering axis that
points up). No other module converts signs; they call these functions.

Both conventions are related by the constant rotation ``T = diag(1, -1, -1)`` (half a turn
about x; ``T = T^T = T^-1`` and ``det T = +1``, so it is a proper rotation and maps vectors and
pseudo-vectors such as angular velocities alike). Applied to a vector it gives
``(x, y, z)_ros = (x, -y, -z)_sae``.

Attitude. The rear frame's attitude in the paper is yaw then roll (3-1 of the 3-1-2 sequence
of eq. 1, before the steering rotation): ``R_sae = Rz(psi) Rx(phi)``, mapping rear-frame
(body) vectors to ground-frame vectors, both SAE. The same attitude in ROS axes is

``R_ros = T R_sae T = (T Rz(psi) T)(T Rx(phi) T) = Rz(-psi) Rx(phi)``,

because ``T T = I``; ``T Rz(a) T`` flips the sign of the (0, 1) and (1, 0) entries (they pair
one unflipped with one flipped axis), giving ``Rz(-a)``; and ``T Rx(a) T`` leaves ``Rx(a)``
unchanged (its off-diagonal entries pair y with z, both flipped). Hence

- ``yaw_ros = -psi`` (counter-clockwise positive), and
- ``roll_ros = phi``: roll is the same number in both conventions, positive right side down
  about x forward. (In SAE a positive rotation about x moves +y (right) towards +z (down); in
  ROS it moves +y (left) towards +z (up): in both the right side goes down.)

Angular velocity of the rear frame. The world angular velocity is ``psi_dot e_z + phi_dot
e_x'`` (``e_x'`` the yawed x axis), so in rear-frame (``imu_link``) axes it is
``Rx(phi)^T (phi_dot, 0, psi_dot) = (phi_dot, psi_dot sin(phi), psi_dot cos(phi))`` in SAE and,
applying ``T``, ``(phi_dot, yaw_rate sin(roll), yaw_rate cos(roll))`` in ROS with
``yaw_rate = -psi_dot``.

Quaternions are ``(x, y, z, w)`` as in ``geometry_msgs/Quaternion``, Hamilton convention,
mapping body to world.

ISO axes (the multibody plant, :mod:`moto_dynamics.multibody.model`): x forward, y left,
z up; yaw ``psi`` about z up (counter-clockwise seen from above), roll ``phi`` about x forward
(positive leans right: +y, left, moves towards +z, up, so the right side goes down), pitch
``theta`` about y left (positive nose down), steer ``delta`` about the steering axis pointing
up (positive left), wheel spins about y left (positive rolling forward). These are the REP 103
axes and the contract's signs, so the map ISO -> ROS is the identity ``T_ISO_ROS = I``: the
``*_iso_to_ros`` functions below return their arguments unchanged (as float64), and exist so
that every conversion still goes through this module. The multibody rear body's attitude is
``Rz(psi) Rx(phi) Ry(theta)`` (eqs. 14-16), a 3-1-2 sequence; its ROS roll, pitch and yaw
(ZYX, :func:`quaternion_to_roll_pitch_yaw`) are those of :func:`roll_pitch_yaw_from_matrix`.
"""

import math

import numpy as np

__all__ = [
    'T_SAE_ROS', 'position_to_ros', 'position_from_ros', 'yaw_to_ros', 'yaw_from_ros',
    'roll_to_ros', 'roll_from_ros', 'steer_to_ros', 'steer_from_ros', 'lateral_to_ros',
    'yaw_rate_to_ros', 'lateral_from_ros', 'yaw_rate_from_ros', 'planar_derivatives_from_ros',
    'curvature_to_ros', 'curvature_from_ros',
    'vector_to_ros', 'vector_from_ros', 'body_rate_ros',
    'rotation_ros', 'quaternion_from_roll_yaw', 'quaternion_from_yaw',
    'quaternion_to_roll_pitch_yaw', 'quaternion_to_roll_yaw', 'command_to_sae',
    'command_from_sae', 'T_ISO_ROS', 'vector_iso_to_ros', 'angle_iso_to_ros',
    'rotation_iso_to_ros', 'quaternion_from_roll_pitch_yaw', 'quaternion_from_matrix',
    'roll_pitch_yaw_from_matrix', 'command_to_iso',
]

#: ``T = diag(1, -1, -1)``: maps SAE vectors to ROS vectors and back (``T = T^-1``).
T_SAE_ROS = np.diag([1.0, -1.0, -1.0])
#: ISO (x forward, y left, z up) to ROS axes: the identity (module doc).
T_ISO_ROS = np.eye(3)


def position_to_ros(X: float, Y: float) -> tuple:
    """
    Return the ENU ground position ``(x, y)`` [m] of the SAE position ``(X, Y)`` [m].

    :param X: SAE ground x (forward at zero yaw) [m]
    :param Y: SAE ground y (right at zero yaw) [m]
    :return: ``(X, -Y)`` [m]
    """
    return float(X), -float(Y)


def position_from_ros(x: float, y: float) -> tuple:
    """Return the SAE ground position ``(X, Y)`` [m] of the ENU position ``(x, y)`` [m]."""
    return float(x), -float(y)


def yaw_to_ros(psi: float) -> float:
    """Return the ROS yaw [rad] (counter-clockwise from above) of the SAE yaw ``psi`` [rad]."""
    return -float(psi)


def yaw_from_ros(yaw: float) -> float:
    """Return the SAE yaw ``psi`` [rad] (clockwise from above) of the ROS yaw [rad]."""
    return -float(yaw)


def roll_to_ros(phi: float) -> float:
    """Return the ROS roll [rad]: the same number, positive right side down (module doc)."""
    return float(phi)


def roll_from_ros(roll: float) -> float:
    """Return the SAE roll [rad] of the ROS roll [rad]: the same number."""
    return float(roll)


def steer_to_ros(steer_sae: float) -> float:
    """Return the ROS steer angle or rate (positive left) of the SAE one (positive right)."""
    return -float(steer_sae)


def steer_from_ros(steer_ros: float) -> float:
    """Return the SAE steer angle or rate (positive right) of the ROS one (positive left)."""
    return -float(steer_ros)


def lateral_to_ros(v_sae: float) -> float:
    """
    Return a lateral (body or ground y) component in ROS axes: ``-v`` (y right -> y left).

    Used for the lateral sliding velocity ``v_ry``, lateral forces, side-slip ratios and slip
    angles, whose positive direction follows the y axis.
    """
    return -float(v_sae)


def yaw_rate_to_ros(psi_dot: float) -> float:
    """Return the ROS yaw rate [rad/s] (counter-clockwise positive) of ``psi_dot`` [rad/s]."""
    return -float(psi_dot)


def lateral_from_ros(v_ros: float) -> float:
    """Return the SAE lateral component (y right) of a ROS one (y left): the inverse flip."""
    return -float(v_ros)


def yaw_rate_from_ros(yaw_rate: float) -> float:
    """Return ``psi_dot`` [rad/s] (SAE, clockwise positive) of a ROS yaw rate [rad/s]."""
    return -float(yaw_rate)


def curvature_to_ros(kappa: float) -> float:
    """
    Return the ROS path curvature [1/m] (positive turning left) of an SAE one.

    SAE ``kappa = psi_dot / v`` is positive turning right (clockwise seen from above), as the
    yaw rate; in ``odom`` (ENU) a counter-clockwise (left) turn is positive.
    """
    return -float(kappa)


def curvature_from_ros(kappa_ros: float) -> float:
    """Return the SAE path curvature [1/m] (positive turning right) of a ROS one."""
    return -float(kappa_ros)


def planar_derivatives_from_ros(d) -> np.ndarray:
    """
    Return planar ground-frame derivatives ``[[X, Y], [X', Y'], ...]`` in SAE axes.

    A reference written in ``odom`` (ENU) numbers keeps X and mirrors Y (and every derivative
    of Y): this is how a scenario's curve reaches the SAE controller core.

    :param d: (k, 2) array of ENU positions and their time derivatives
    """
    out = np.array(d, dtype=float)
    out[:, 1] *= -1.0
    return out


def vector_to_ros(v_sae) -> np.ndarray:
    """
    Return a body or world vector in ROS axes: ``(x, -y, -z)`` of the SAE ``(x, y, z)``.

    :param v_sae: vector of 3 components in SAE axes (any unit)
    :return: float64 array of 3 components in REP 103 axes (same unit)
    """
    v = np.asarray(v_sae, dtype=np.float64)
    return np.array([v[0], -v[1], -v[2]])


def vector_from_ros(v_ros) -> np.ndarray:
    """Return a ROS-axes vector in SAE axes (``T`` is its own inverse)."""
    return vector_to_ros(v_ros)


def body_rate_ros(roll: float, roll_rate: float, yaw_rate: float) -> np.ndarray:
    """
    Return the rear frame's angular velocity in ``imu_link`` axes (ROS) [rad/s].

    ``(roll_rate, yaw_rate sin(roll), yaw_rate cos(roll))``; derivation in the module doc.

    :param roll: ROS roll [rad]
    :param roll_rate: ROS roll rate [rad/s]
    :param yaw_rate: ROS yaw rate [rad/s]
    """
    return np.array([roll_rate, yaw_rate * math.sin(roll), yaw_rate * math.cos(roll)])


def rotation_ros(roll: float, yaw: float) -> np.ndarray:
    """
    Return ``Rz(yaw) Rx(roll)``: rear-frame (body) to ``odom`` axes, both ROS.

    :param roll: ROS roll [rad]
    :param yaw: ROS yaw [rad]
    """
    cr, sr = math.cos(roll), math.sin(roll)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ rx


def quaternion_from_roll_yaw(roll: float, yaw: float) -> np.ndarray:
    """
    Return the quaternion ``(x, y, z, w)`` of ``Rz(yaw) Rx(roll)`` (ROS angles) [rad].

    ``q = q_z(yaw) q_x(roll) = (cy sr, sy sr, sy cr, cy cr)`` with ``cy = cos(yaw/2)``,
    ``sr = sin(roll/2)`` and so on.
    """
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return np.array([cy * sr, sy * sr, sy * cr, cy * cr])


def quaternion_from_yaw(yaw: float) -> np.ndarray:
    """Return the quaternion ``(x, y, z, w)`` of ``Rz(yaw)`` (yaw-only, ``base_footprint``)."""
    return quaternion_from_roll_yaw(0.0, yaw)


def quaternion_to_roll_pitch_yaw(q) -> tuple:
    """
    Return ``(roll, pitch, yaw)`` [rad] of a quaternion ``(x, y, z, w)``, ZYX convention.

    The quaternion is normalised first. ``R = Rz(yaw) Ry(pitch) Rx(roll)``; with zero pitch this
    is the rear-frame attitude of :func:`rotation_ros`.
    """
    x, y, z, w = (float(c) for c in q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not n > 0.0 or not math.isfinite(n):
        raise ValueError(f'not a valid quaternion: {tuple(q)}')
    x, y, z, w = x / n, y / n, z / n, w / n
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sp = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    pitch = math.asin(sp)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def quaternion_to_roll_yaw(q) -> tuple:
    """Return ``(roll, yaw)`` [rad] (ROS) of a quaternion ``(x, y, z, w)``; yaw in (-pi, pi]."""
    roll, _pitch, yaw = quaternion_to_roll_pitch_yaw(q)
    return roll, yaw


def command_to_sae(steer_rate_ros: float, omega_front: float, omega_rear: float) -> np.ndarray:
    """
    Return the plant input ``u`` (SAE) of a ``/moto/command`` (ROS) triple.

    :param steer_rate_ros: steering-rate command, positive left [rad/s]
    :param omega_front: front wheel-speed command, positive rolling forward [rad/s]
    :param omega_rear: rear wheel-speed command, positive rolling forward [rad/s]
    :return: ``[steer_rate_cmd, omega_f_cmd, omega_r_cmd]`` for
        :meth:`moto_dynamics.lagrangian.model.LagrangianPlant.step` (wheel speeds unchanged)
    """
    return np.array([steer_from_ros(steer_rate_ros), float(omega_front), float(omega_rear)])


def command_from_sae(u_sae) -> np.ndarray:
    """Return the ROS command triple of a plant input ``u`` (SAE): the inverse of the above."""
    return np.array([steer_to_ros(u_sae[0]), float(u_sae[1]), float(u_sae[2])])


def vector_iso_to_ros(v_iso) -> np.ndarray:
    """Return an ISO-axes vector in ROS axes: the same components (``T_ISO_ROS = I``)."""
    return np.array(np.asarray(v_iso, dtype=np.float64)[:3])


def angle_iso_to_ros(a: float) -> float:
    """
    Return an ISO roll, pitch, yaw or steer angle (or rate) with the ROS sign: unchanged.

    Roll positive right side down, pitch nose down, yaw counter-clockwise seen from above,
    steer positive left: the ISO and ROS signs agree (module doc).
    """
    return float(a)


def rotation_iso_to_ros(r_iso) -> np.ndarray:
    """Return a body-to-world rotation of ISO axes in ROS axes: ``T R T`` with ``T = I``."""
    return np.array(r_iso, dtype=np.float64).reshape(3, 3)


def quaternion_from_roll_pitch_yaw(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """
    Return the quaternion ``(x, y, z, w)`` of ``Rz(yaw) Ry(pitch) Rx(roll)`` (ROS) [rad].

    The inverse of :func:`quaternion_to_roll_pitch_yaw`. With zero pitch the result equals
    :func:`quaternion_from_roll_yaw` bit for bit.
    """
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return np.array([cy * cp * sr - sy * sp * cr, cy * sp * cr + sy * cp * sr,
                     sy * cp * cr - cy * sp * sr, cy * cp * cr + sy * sp * sr])


def roll_pitch_yaw_from_matrix(r) -> tuple:
    """
    Return the ZYX ``(roll, pitch, yaw)`` [rad] of a body-to-world rotation matrix ``r``.

    ``r = Rz(yaw) Ry(pitch) Rx(roll)``; pitch in [-pi/2, pi/2], yaw in (-pi, pi].
    """
    r = np.asarray(r, dtype=np.float64)
    pitch = math.asin(max(-1.0, min(1.0, -float(r[2, 0]))))
    roll = math.atan2(float(r[2, 1]), float(r[2, 2]))
    yaw = math.atan2(float(r[1, 0]), float(r[0, 0]))
    return roll, pitch, yaw


def quaternion_from_matrix(r) -> np.ndarray:
    """Return the unit quaternion ``(x, y, z, w)`` of a rotation matrix (via its ZYX angles)."""
    return quaternion_from_roll_pitch_yaw(*roll_pitch_yaw_from_matrix(r))


def command_to_iso(steer_rate_ros: float, omega_front: float, omega_rear: float) -> np.ndarray:
    """
    Return the ISO command triple of a ``/moto/command`` (ROS) triple: the same numbers.

    :param steer_rate_ros: steering-rate command, positive left [rad/s]
    :param omega_front: front wheel-speed command, positive rolling forward [rad/s]
    :param omega_rear: rear wheel-speed command, positive rolling forward [rad/s]
    :return: ``[steer_rate_cmd, omega_f_cmd, omega_r_cmd]`` for
        :class:`moto_dynamics.multibody.actuators.InnerLoops` (ISO signs = ROS signs)
    """
    return np.array([angle_iso_to_ros(steer_rate_ros), float(omega_front), float(omega_rear)])
