"""
The robot model: a URDF generated from a Lagrangian parameter set, and its joint transforms.

ROS-free (``tools/make_urdf.py`` and the tests use it without rclpy). Frames follow REP 103 /
REP 105 and docs/interface.md:

- ``base_link``: the URDF's root, fixed to the rear frame. Its origin is the rear-wheel contact
  point C2 (the point the Lagrangian model rolls about: the rear frame rolls about the ground
  line through C2 and C1), x forward along the wheelbase, z up when upright. ``sim_node``
  broadcasts ``base_footprint -> base_link`` as the pure roll ``Rx(roll)`` with no translation
  (REP 103 sign: positive right side down).
- ``imu_link``: fixed joint ``imu_joint`` at ``(imu_x, 0, imu_z)`` of the parameter set.
- ``rear_wheel_link``: joint ``rear_wheel`` (continuous, axis +y: positive spin is rolling
  forward) at the rear axle ``(0, 0, r)``.
- ``steering_link``: joint ``steering`` (revolute about the steering axis, positive = left turn,
  limits ``+-steer_max``, velocity ``steer_rate_max``, effort ``tau_s_max``). The axis meets the
  ground the trail ``l_t`` ahead of the front contact point C1 = ``(l, 0, 0)`` and leans back by
  the caster angle ``xi``; the joint frame's origin is the axis point at the front axle's height
  ``r`` and its z axis points up along the steering axis.
- ``front_wheel_link``: joint ``front_wheel`` (continuous, axis +y of an upright frame at zero
  steer) at the front axle ``(l, 0, r)`` at zero steer. When ``l_t != r tan(xi)`` the axle sits
  a fork offset ``r sin(xi) - l_t cos(xi)`` ahead of the axis (the Lagrangian model's sets put it
  on the axis to within a few millimetres).

Masses: the rear frame carries ``m`` at G = ``(b, 0, h)`` with ``ixx = I_x`` (roll inertia
about G). The Lagrangian model has no pitch or yaw inertia and no wheel or fork masses of its
own (``J_s`` is the steering assembly's inertia about its axis): ``iyy``/``izz`` of the rear
frame are set to ``I_x`` and the wheels and fork carry a nominal 1 % of ``m`` each, as
placeholders so that tools which need a positive inertia accept the file; they are not plant
parameters.
"""

from dataclasses import dataclass
import math
from typing import Dict, List, Tuple
from xml.sax.saxutils import quoteattr

import numpy as np

from .contract import FRAME_BASE_LINK, FRAME_IMU

__all__ = ['RobotGeometry', 'urdf', 'joint_transforms', 'moving_joints', 'JOINTS', 'LINKS',
           'FRAME_BASE_LINK', 'FRAME_IMU', 'quat_from_rpy', 'quat_multiply', 'axis_angle_quat']

#: joints of the contract, in /joint_states order
JOINTS = ('steering', 'front_wheel', 'rear_wheel')
#: child link of each joint
LINKS = {'steering': 'steering_link', 'front_wheel': 'front_wheel_link',
         'rear_wheel': 'rear_wheel_link'}
_PLACEHOLDER_MASS_FRACTION = 0.01


@dataclass(frozen=True)
class RobotGeometry:
    """The geometry and masses the URDF is made of (SI, from a Lagrangian parameter set)."""

    name: str
    l: float            #: wheelbase C1C2 [m]  # noqa: E741
    r: float            #: wheel radius [m]
    xi: float           #: caster angle [rad]
    l_t: float          #: mechanical trail [m]
    b: float            #: horizontal distance C2 -> G [m]
    h: float            #: height of G [m]
    m: float            #: mass of the rear frame with wheels [kg]
    I_x: float          #: roll inertia about G [kg m^2]
    steer_max: float    #: steer limit [rad]
    steer_rate_max: float   #: steer-rate limit [rad/s]
    tau_s_max: float    #: steering torque limit [N m]
    omega_max: float    #: wheel-speed limit [rad/s]
    imu_x: float        #: IMU forward of C2 in the rear frame [m]
    imu_z: float        #: IMU above C2 in the rear frame [m]

    @classmethod
    def from_params(cls, params, name: str) -> 'RobotGeometry':
        """
        Return the geometry of a :class:`moto_dynamics.params.LagrangianParams`.

        :param params: the parameter set
        :param name: robot name (the parameter set's name)
        """
        return cls(name=name, **{f: float(getattr(params, f)) for f in (
            'l', 'r', 'xi', 'l_t', 'b', 'h', 'm', 'I_x', 'steer_max', 'steer_rate_max',
            'tau_s_max', 'omega_max', 'imu_x', 'imu_z')})

    @property
    def steering_origin(self) -> Tuple[float, float, float]:
        """Return the steering joint's origin in base_link: the axis at axle height [m]."""
        return (self.l + self.l_t - self.r * math.tan(self.xi), 0.0, self.r)

    @property
    def fork_offset(self) -> float:
        """Return the front axle's distance ahead of the steering axis [m]."""
        return self.r * math.sin(self.xi) - self.l_t * math.cos(self.xi)

    def front_wheel_origin(self) -> Tuple[float, float, float]:
        """Return the front_wheel joint's origin in the steering frame [m]."""
        dx = self.l - self.steering_origin[0]      # along base_link x, at axle height
        return (dx * math.cos(self.xi), 0.0, -dx * math.sin(self.xi))


def quat_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Return the quaternion (x, y, z, w) of URDF ``rpy`` (``Rz(yaw) Ry(pitch) Rx(roll)``)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy])


def axis_angle_quat(axis, angle: float) -> np.ndarray:
    """Return the quaternion (x, y, z, w) of a rotation by ``angle`` [rad] about unit ``axis``."""
    a = np.asarray(axis, dtype=float)
    s = math.sin(angle / 2)
    return np.array([a[0] * s, a[1] * s, a[2] * s, math.cos(angle / 2)])


def quat_multiply(q1, q2) -> np.ndarray:
    """Return the Hamilton product ``q1 q2`` of quaternions (x, y, z, w)."""
    x1, y1, z1, w1 = q1
    x2, y2, z2, w2 = q2
    return np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
                     w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])


def _joint_table(g: RobotGeometry) -> List[Dict]:
    """Return the URDF joints: name, type, parent, child, xyz, rpy, axis, limits."""
    keys = ('name', 'type', 'parent', 'child', 'xyz', 'rpy', 'axis', 'limit')
    rows = [
        ('steering', 'revolute', FRAME_BASE_LINK, LINKS['steering'], g.steering_origin,
         (0.0, -g.xi, 0.0), (0.0, 0.0, 1.0),
         (-g.steer_max, g.steer_max, g.tau_s_max, g.steer_rate_max)),
        ('front_wheel', 'continuous', LINKS['steering'], LINKS['front_wheel'],
         g.front_wheel_origin(), (0.0, g.xi, 0.0), (0.0, 1.0, 0.0), None),
        ('rear_wheel', 'continuous', FRAME_BASE_LINK, LINKS['rear_wheel'], (0.0, 0.0, g.r),
         (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), None),
        ('imu_joint', 'fixed', FRAME_BASE_LINK, FRAME_IMU, (g.imu_x, 0.0, g.imu_z),
         (0.0, 0.0, 0.0), None, None),
    ]
    return [dict(zip(keys, row)) for row in rows]


def moving_joints(g: RobotGeometry) -> List[Dict]:
    """Return the URDF's moving joints (name, type, parent, child, xyz, rpy, axis, limit)."""
    return [j for j in _joint_table(g) if j['type'] != 'fixed']


def joint_transforms(g: RobotGeometry, positions: Dict[str, float]) -> List[Tuple]:
    """
    Return the transforms of the moving joints, as robot_state_publisher computes them.

    :param g: the geometry
    :param positions: joint name -> position [rad] (``steering``, ``front_wheel``,
        ``rear_wheel``)
    :returns: ``[(parent, child, xyz, quaternion (x, y, z, w)), ...]``
    """
    out = []
    for j in moving_joints(g):
        q = quat_multiply(quat_from_rpy(*j['rpy']),
                          axis_angle_quat(j['axis'], float(positions[j['name']])))
        out.append((j['parent'], j['child'], tuple(float(c) for c in j['xyz']), q))
    return out


def _num(x: float) -> str:
    """Format a number for the URDF (short, exact enough: 9 significant digits)."""
    return f'{float(x):.9g}'


def _vec(v) -> str:
    return ' '.join(_num(c) for c in v)


def _inertial(mass: float, xyz, ixx: float, iyy: float, izz: float) -> List[str]:
    return ['    <inertial>',
            f'      <origin xyz="{_vec(xyz)}" rpy="0 0 0"/>',
            f'      <mass value="{_num(mass)}"/>',
            f'      <inertia ixx="{_num(ixx)}" ixy="0" ixz="0" iyy="{_num(iyy)}" iyz="0" '
            f'izz="{_num(izz)}"/>',
            '    </inertial>']


def _wheel_link(name: str, g: RobotGeometry) -> List[str]:
    mass = _PLACEHOLDER_MASS_FRACTION * g.m
    width = 0.4 * g.r
    i_spin = 0.5 * mass * g.r ** 2
    i_dia = mass * (3 * g.r ** 2 + width ** 2) / 12
    return ([f'  <link name="{name}">',
             '    <visual>',
             f'      <origin xyz="0 0 0" rpy="{_num(math.pi / 2)} 0 0"/>',
             f'      <geometry><cylinder radius="{_num(g.r)}" length="{_num(width)}"/>'
             '</geometry>',
             '      <material name="tyre"/>',
             '    </visual>']
            + _inertial(mass, (0, 0, 0), i_dia, i_spin, i_dia) + ['  </link>'])


def urdf(g: RobotGeometry) -> str:
    """
    Return the URDF of a geometry, as text (deterministic: the shipped files are compared).

    :param g: the geometry (:meth:`RobotGeometry.from_params`)
    """
    frame_len, frame_w, frame_h = 0.6 * g.l, 0.15 * g.l, 0.2 * g.l
    fork_len = 1.6 * g.r
    lines = [
        '<?xml version="1.0"?>',
        '<!-- Generated by tools/make_urdf.py from the parameter set '
        f'{g.name!r} (moto_sim_node.msgs.robot_model); do not edit. -->',
        f'<robot name={quoteattr("moto_" + g.name)}>',
        '  <material name="frame"><color rgba="0.8 0.1 0.1 1"/></material>',
        '  <material name="fork"><color rgba="0.6 0.6 0.6 1"/></material>',
        '  <material name="tyre"><color rgba="0.1 0.1 0.1 1"/></material>',
        '  <material name="imu"><color rgba="0.1 0.4 0.9 1"/></material>',
        f'  <!-- wheelbase l = {_num(g.l)} m, wheel radius r = {_num(g.r)} m, caster xi = '
        f'{_num(g.xi)} rad, trail l_t = {_num(g.l_t)} m, fork offset '
        f'{_num(g.fork_offset)} m -->',
        f'  <link name="{FRAME_BASE_LINK}">',
        '    <visual>',
        f'      <origin xyz="{_vec((g.b, 0, g.h))}" rpy="0 0 0"/>',
        f'      <geometry><box size="{_vec((frame_len, frame_w, frame_h))}"/></geometry>',
        '      <material name="frame"/>',
        '    </visual>',
    ] + _inertial(g.m, (g.b, 0, g.h), g.I_x, g.I_x, g.I_x) + [
        '  </link>',
        f'  <link name="{LINKS["steering"]}">',
        '    <visual>',
        f'      <origin xyz="0 0 {_num(fork_len / 2)}" rpy="0 0 0"/>',
        f'      <geometry><cylinder radius="{_num(0.1 * g.r)}" length="{_num(fork_len)}"/>'
        '</geometry>',
        '      <material name="fork"/>',
        '    </visual>',
    ] + _inertial(_PLACEHOLDER_MASS_FRACTION * g.m, (0, 0, 0), 1e-3, 1e-3, 1e-3) + [
        '  </link>',
    ] + _wheel_link(LINKS['front_wheel'], g) + _wheel_link(LINKS['rear_wheel'], g) + [
        f'  <link name="{FRAME_IMU}">',
        '    <visual>',
        '      <geometry><box size="0.05 0.05 0.02"/></geometry>',
        '      <material name="imu"/>',
        '    </visual>',
        '  </link>',
    ]
    for j in _joint_table(g):
        lines += [f'  <joint name="{j["name"]}" type="{j["type"]}">',
                  f'    <parent link="{j["parent"]}"/>',
                  f'    <child link="{j["child"]}"/>',
                  f'    <origin xyz="{_vec(j["xyz"])}" rpy="{_vec(j["rpy"])}"/>']
        if j['axis'] is not None:
            lines.append(f'    <axis xyz="{_vec(j["axis"])}"/>')
        if j['limit'] is not None:
            lo, hi, effort, velocity = j['limit']
            lines.append(f'    <limit lower="{_num(lo)}" upper="{_num(hi)}" '
                         f'effort="{_num(effort)}" velocity="{_num(velocity)}"/>')
        lines.append('  </joint>')
    lines.append('</robot>')
    return '\n'.join(lines) + '\n'
