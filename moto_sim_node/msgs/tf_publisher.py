"""
``sim_node``'s TF and robot model: ``tf``, ``tf_static`` and ``robot_description``.

What is published (topic names relative, so ``-r __ns:=/bike1`` moves them with the bike):

- ``tf`` (tf2_msgs/TFMessage), one message per sample, stamped with the sample time:
  ``odom -> base_footprint`` (ground-truth position of C2 and yaw only), ``base_footprint ->
  base_link`` (the rear frame's attitude relative to its yaw, i.e. ``Rx(roll)`` with roll
  positive right side down (REP 103); no translation: base_link's origin is C2, see
  :mod:`moto_sim_node.msgs.robot_model`), and, with ``publish_joint_tf`` and a robot model, the
  links of the joints ``steering``, ``front_wheel``, ``rear_wheel`` computed from the
  ``/joint_states`` sample exactly as robot_state_publisher computes them from the URDF. The
  plant is a simulator, so the tree is the noise-free one (the 3D view shows what the bike
  does); on the real bike the drivers or robot_localization broadcast ``odom ->
  base_footprint`` from their estimate. On a full ROS install with a robot_state_publisher fed
  by ``/joint_states`` and ``robot_description``, set ``publish_joint_tf:=false``.
- ``tf_static`` (tf2_msgs/TFMessage, once, latched): ``base_link -> imu_link`` at the
  parameter set's IMU mount ``(imu_x, 0, imu_z)``.
- ``robot_description`` (std_msgs/String, once, latched): the URDF generated from the parameter
  set (:func:`moto_sim_node.msgs.robot_model.urdf`; the shipped sets' files are in ``urdf/``).

QoS as tf2_ros and robot_state_publisher use: ``tf`` reliable, volatile, KEEP_LAST 100
(``DynamicBroadcasterQoS``); ``tf_static`` and ``robot_description`` reliable, transient
local, KEEP_LAST 1 (``StaticBroadcasterQoS``; robot_state_publisher's description publisher).

Without tf2_msgs (a pip venv made before ``make venv`` built it) the node warns once and
publishes ``robot_description`` only.

The multibody plant has no Lagrangian geometry: it gets the ``tf`` tree ``odom ->
base_footprint -> base_link`` (its full attitude, pitch included) but no robot model, joint
links or IMU mount (its IMU point moves with the suspension relative to C2).
"""

import math

from geometry_msgs.msg import TransformStamped
from moto_sim_node.msgs import cdr
from moto_sim_node.msgs.contract import (FRAME_BASE_FOOTPRINT, FRAME_ODOM, TOPIC_ROBOT_DESCRIPTION,
                                         TOPIC_TF, TOPIC_TF_STATIC)
from moto_sim_node.msgs.robot_model import (FRAME_BASE_LINK, FRAME_IMU, joint_transforms, JOINTS,
                                            moving_joints, quat_from_rpy, RobotGeometry, urdf)
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

try:
    from tf2_msgs.msg import TFMessage
except ImportError:     # a venv made before tf2_msgs was part of the bootstrap
    TFMessage = None

__all__ = ['TfPublisher', 'TF_QOS', 'TF_STATIC_QOS', 'ROBOT_DESCRIPTION_QOS', 'TOPIC_TF',
           'TOPIC_TF_STATIC', 'TOPIC_ROBOT_DESCRIPTION', 'FRAME_ODOM', 'FRAME_BASE_FOOTPRINT']


#: tf2_ros DynamicBroadcasterQoS
TF_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
#: tf2_ros StaticBroadcasterQoS
TF_STATIC_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: robot_state_publisher's robot_description publisher
ROBOT_DESCRIPTION_QOS = TF_STATIC_QOS


def _yaw_only(q) -> tuple:
    """Return the yaw-only quaternion (x, y, z, w) of the ZYX decomposition of ``q``."""
    x, y, z, w = q
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def _qmul(q1, q2) -> tuple:
    """Return the Hamilton product of quaternions (x, y, z, w), as floats."""
    x1, y1, z1, w1 = q1
    x2, y2, z2, w2 = q2
    return (w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2)


def _transform(parent: str, child: str, xyz, q) -> TransformStamped:
    t = TransformStamped()
    t.header.frame_id = parent
    t.child_frame_id = child
    _fill(t, xyz, q)
    return t


def _fill(t: TransformStamped, xyz, q) -> None:
    tr, rot = t.transform.translation, t.transform.rotation
    tr.x, tr.y, tr.z = (float(c) for c in xyz)
    rot.x, rot.y, rot.z, rot.w = (float(c) for c in q)


class TfPublisher:
    """The publishers and messages of ``tf``, ``tf_static`` and ``robot_description``."""

    def __init__(self, node, plant_params, params_name: str, publish_joint_tf: bool):
        """
        Create the publishers; publish the static transforms and the robot description.

        :param node: the sim node
        :param plant_params: the plant's parameters (a LagrangianParams gets a robot model)
        :param params_name: the parameter set's name (the robot's name)
        :param publish_joint_tf: also broadcast the joints' links (no robot_state_publisher)
        """
        self.geometry = None
        if all(hasattr(plant_params, f) for f in ('l', 'r', 'xi', 'l_t', 'imu_x', 'imu_z')):
            self.geometry = RobotGeometry.from_params(plant_params, params_name)
        self.pub_description = node.create_publisher(String, TOPIC_ROBOT_DESCRIPTION,
                                                     ROBOT_DESCRIPTION_QOS)
        self.description = String()
        if self.geometry is not None:
            self.description.data = urdf(self.geometry)
            self.pub_description.publish(self.description)
        self.enabled = TFMessage is not None
        if not self.enabled:
            node.get_logger().warning('tf2_msgs cannot be imported: no tf or tf_static (in the '
                                      'pip venv, make venv builds it: tools/build_tf2_msgs.py)')
            return
        self.pub_tf = node.create_publisher(TFMessage, TOPIC_TF, TF_QOS)
        self.pub_tf_static = node.create_publisher(TFMessage, TOPIC_TF_STATIC, TF_STATIC_QOS)
        self.joint_tf = bool(publish_joint_tf) and self.geometry is not None
        self._odom = _transform(FRAME_ODOM, FRAME_BASE_FOOTPRINT, (0, 0, 0), (0, 0, 0, 1))
        self._base = _transform(FRAME_BASE_FOOTPRINT, FRAME_BASE_LINK, (0, 0, 0), (0, 0, 0, 1))
        self._joints = []       # (transform, joint name, fixed rotation, axis)
        if self.joint_tf:
            for (p, c, xyz, q0), j in zip(
                    joint_transforms(self.geometry, dict.fromkeys(JOINTS, 0.0)),
                    moving_joints(self.geometry)):
                self._joints.append((_transform(p, c, xyz, q0), j['name'],
                                     tuple(float(v) for v in quat_from_rpy(*j['rpy'])),
                                     tuple(float(v) for v in j['axis'])))
        self._msg = TFMessage(transforms=[self._odom, self._base]
                              + [t for t, *_ in self._joints])
        # the same message serialized (moto_sim_node.msgs.cdr): what messages() publishes
        self._writer = cdr.TFWriter([(t.header.frame_id, t.child_frame_id)
                                     for t in self._msg.transforms])
        self._translations = [tuple(float(c) for c in (tr.x, tr.y, tr.z)) for tr in
                              (t.transform.translation for t in self._msg.transforms)]
        self.static_msg = TFMessage()
        if self.geometry is not None:
            g = self.geometry
            self.static_msg.transforms = [
                _transform(FRAME_BASE_LINK, FRAME_IMU, (g.imu_x, 0.0, g.imu_z), (0, 0, 0, 1))]

    def publish_static(self, stamp) -> None:
        """Publish ``tf_static`` once, stamped ``stamp`` (latched for late joiners)."""
        if self.enabled and self.static_msg.transforms:
            for t in self.static_msg.transforms:
                t.header.stamp = stamp
            self.pub_tf_static.publish(self.static_msg)

    def messages(self, s, stamp) -> list:
        """
        Return ``[(publisher, message)]`` of one sample's ``tf`` (empty without tf2_msgs).

        :param s: the :class:`moto_dynamics.simulator.SimSample`
        :param stamp: its builtin_interfaces/Time
        """
        if not self.enabled:
            return []
        w = self._writer
        w.set_stamp(stamp.sec, stamp.nanosec)
        for i, (xyz, q) in enumerate(self._poses(s)):
            w.pack(i, xyz, q)
        return [(self.pub_tf, w.data())]

    def message(self, s, stamp):
        """
        Fill and return the tf2_msgs/TFMessage of one sample.

        :param s: the :class:`moto_dynamics.simulator.SimSample`
        :param stamp: its builtin_interfaces/Time
        """
        for t, (xyz, q) in zip(self._msg.transforms, self._poses(s)):
            _fill(t, xyz, q)
            t.header.stamp = stamp
        return self._msg

    def _poses(self, s) -> list:
        """Return each transform's ``(translation, rotation (x, y, z, w))`` for a sample."""
        o = s.truth_odom
        q_full = tuple(float(c) for c in o.orientation)
        q_yaw = _yaw_only(q_full)
        q_inv = (-q_yaw[0], -q_yaw[1], -q_yaw[2], q_yaw[3])
        tr = self._translations
        poses = [((float(o.x), float(o.y), 0.0), q_yaw), (tr[1], _qmul(q_inv, q_full))]
        if self._joints:
            # as joint_transforms (the URDF's origin rotation, then the joint's rotation about
            # its axis), in plain floats: this runs once per sample
            e = s.encoders
            positions = {'steering': e.steer, 'front_wheel': e.front_angle,
                         'rear_wheel': e.rear_angle}
            for i, (_, name, q0, axis) in enumerate(self._joints, start=2):
                half = 0.5 * float(positions[name])
                sh = math.sin(half)
                poses.append((tr[i], _qmul(q0, (axis[0] * sh, axis[1] * sh, axis[2] * sh,
                                                math.cos(half)))))
        return poses
