"""
Synthetic bags for the bag tool tests (test_bag_*.py): rosbags' own writer, known answers.

:func:`write_bag` writes rosbag2 (version 9, MCAP or SQLite 3) from rclpy messages, serialised
by rosbags (:func:`serialize`); :class:`CircleRun` is a run on a circle whose cross-track and
along-track errors are known exactly.
"""

import math
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, PoseStamped
from moto_dynamics import frames
from moto_sim_node.bag.typesys import typestore
from nav_msgs.msg import Odometry, Path as PathMsg
import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from .ros import stamp

T0_NS = 1_000_000_000_000  # synthetic bags start at 1000 s [ns]
INFINITE = QosTime(9223372036, 854775807)


def qos(reliable=True, transient_local=False):
    """Return a rosbags ``Qos`` as a recorder would store it for a publisher."""
    return Qos(QosHistory.UNKNOWN, 0,
               QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
               INFINITE, INFINITE, QosLiveliness.AUTOMATIC, INFINITE, False)


TYPES = {Imu: 'sensor_msgs/msg/Imu', Odometry: 'nav_msgs/msg/Odometry',
         JointState: 'sensor_msgs/msg/JointState', PathMsg: 'nav_msgs/msg/Path',
         DiagnosticArray: 'diagnostic_msgs/msg/DiagnosticArray', Clock: 'rosgraph_msgs/msg/Clock',
         PointStamped: 'geometry_msgs/msg/PointStamped',
         PoseStamped: 'geometry_msgs/msg/PoseStamped'}


_DTYPES = {'bool': np.bool_, 'byte': np.uint8, 'char': np.uint8, 'octet': np.uint8,
           'int8': np.int8, 'uint8': np.uint8, 'int16': np.int16, 'uint16': np.uint16,
           'int32': np.int32, 'uint32': np.uint32, 'int64': np.int64, 'uint64': np.uint64,
           'float32': np.float32, 'float64': np.float64}


def to_rosbags(msg, msgtype):
    """
    Convert an rclpy message to the rosbags message of ``msgtype`` (field by field).

    rclpy's ``serialize_message`` leaves padding bytes uninitialised and pads empty
    sequences, which rosbags' strict decoder rejects; bags are written with rosbags'
    serializer instead.

    :param msg: rclpy message
    :param msgtype: its type name
    """
    store = typestore()
    kwargs = {}
    for name, (nodetype, desc) in store.fielddefs[msgtype][1]:
        value = getattr(msg, name)
        if nodetype == 2:  # NAME: a nested message
            kwargs[name] = to_rosbags(value, desc)
        elif nodetype == 1:  # BASE; rclpy gives 'byte' as bytes, rosbags wants an int
            kwargs[name] = value[0] if isinstance(value, bytes) else value
        else:  # ARRAY / SEQUENCE
            (sub, subdesc), _ = desc
            if sub == 2:
                kwargs[name] = [to_rosbags(v, subdesc) for v in value]
            elif subdesc[0] == 'string':
                kwargs[name] = list(value)
            else:
                kwargs[name] = np.asarray(value, dtype=_DTYPES[subdesc[0]])
    return store.types[msgtype](**kwargs)


def serialize(msg):
    """Return the CDR bytes (rosbags' serializer) and the type name of an rclpy message."""
    msgtype = TYPES[type(msg)]
    return bytes(typestore().serialize_cdr(to_rosbags(msg, msgtype), msgtype)), msgtype


def write_bag(path, messages, *, storage='mcap', custom=None, latched=('/moto/reference_path',)):
    """
    Write ``messages`` with rosbags' own Writer (rosbag2 v9, for the player and report tests).

    :param path: bag directory to create
    :param messages: ``(topic, log_ns, msg)`` with rclpy messages (see :func:`serialize`) or
        ``(topic, log_ns, raw, msgtype)``
    :param storage: ``mcap`` or ``sqlite3``
    :param custom: custom_data entries
    :param latched: topics stored as transient local
    """
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    store = typestore()
    conns = {}
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        for key, value in (custom or {}).items():
            writer.set_custom_data(key, str(value))
        for item in sorted(messages, key=lambda m: m[1]):
            topic, log = item[0], item[1]
            if len(item) == 4:
                raw, msgtype = item[2], item[3]
            else:
                raw, msgtype = serialize(item[2])
            if topic not in conns:
                known = {'typestore': store} if msgtype in store.fielddefs else {
                    'msgdef': '', 'rihs01': 'RIHS01_' + '0' * 64}
                conns[topic] = writer.add_connection(
                    topic, msgtype, **known,
                    offered_qos_profiles=[qos(transient_local=topic in latched)])
            writer.write(conns[topic], log, raw)
    return Path(path)


def _joint_state(ns, names, position=(), velocity=()):
    msg = JointState()
    msg.header.stamp = stamp(ns)
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    return msg


def _odometry(ns, x, y, yaw, roll, v):
    msg = Odometry()
    msg.header.stamp = stamp(ns)
    msg.header.frame_id = 'odom'
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
    q = frames.quaternion_from_roll_yaw(roll, yaw)
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = (float(c) for c in q)
    msg.twist.twist.linear.x = float(v)
    return msg


class CircleRun:
    """
    A synthetic run on a circle, with known answers.

    Reference: circle of radius ``R`` about the origin (counter-clockwise). The bike drives
    counter-clockwise on radius ``R + 2.0`` for the first 5 s, then ``R + 0.5``: the
    cross-track error after 5 s is exactly 0.5 m (to the chord sagitta,
    ``R (1 - cos(pi / n))``). The reference point leads the bike by ``LEAD`` rad, so the
    along-track error is ``R * LEAD``.
    """

    R = 20.0
    LEAD = 0.1
    RATE = 50.0
    DURATION = 12.0
    OMEGA = 0.25

    def __init__(self, ground_truth=True, fall_at=None, vertices=2000):
        """Build the samples; ``fall_at`` [s] switches the fall flag or diagnostic on."""
        n = int(self.DURATION * self.RATE) + 1
        self.t = np.arange(n) / self.RATE
        self.theta = self.OMEGA * self.t
        self.radius = np.where(self.t < 5.0, self.R + 2.0, self.R + 0.5)
        self.x = self.radius * np.cos(self.theta)
        self.y = self.radius * np.sin(self.theta)
        self.yaw = self.theta + math.pi / 2
        self.roll = -0.3 * np.sin(0.7 * self.t) - 0.05
        self.steer = 0.1 * np.sin(0.9 * self.t + 0.2)
        self.slip = {'slip_ratio_front': 0.02 * np.sin(self.t), 'slip_ratio_rear': -0.04 *
                     np.cos(self.t), 'slip_angle_front': 0.03 * np.sin(2 * self.t),
                     'slip_angle_rear': -0.025 * np.cos(1.5 * self.t)}
        self.speed = 5.0 + 0.1 * np.sin(self.t)
        self.fallen = (self.t >= fall_at) if fall_at is not None else np.zeros(n, dtype=bool)
        self.ground_truth = ground_truth
        self.fall_at = fall_at
        ang = np.linspace(0.0, 2 * math.pi, vertices + 1)
        self.path = np.column_stack([self.R * np.cos(ang), self.R * np.sin(ang)])

    def messages(self):
        """Return the ``(topic, log_ns, msg)`` list of the run."""
        out = []
        path = PathMsg()
        path.header.frame_id = 'odom'
        path.header.stamp = stamp(T0_NS)
        for px, py in self.path:
            pose = PoseStamped()
            pose.pose.position.x, pose.pose.position.y = float(px), float(py)
            path.poses.append(pose)
        out.append(('/moto/reference_path', T0_NS, path))
        for i, t in enumerate(self.t):
            ns = T0_NS + int(round(t * 1e9))
            out.append(('/clock', ns, Clock(clock=stamp(ns))))
            if self.ground_truth:
                out.append(('/ground_truth/odom', ns, _odometry(
                    ns, self.x[i], self.y[i], self.yaw[i], self.roll[i], self.speed[i])))
                names = ['x [m]', 'y [m]', 'roll [rad]', 'steer [rad]', 'v_rx [m/s]',
                         'slip_ratio_front [1]', 'slip_ratio_rear [1]',
                         'slip_angle_front [rad]', 'slip_angle_rear [rad]',
                         'normal_load_front [N]', 'normal_load_rear [N]', 'fallen [1]']
                values = [self.x[i], self.y[i], self.roll[i], self.steer[i], self.speed[i],
                          *(self.slip[k][i] for k in ('slip_ratio_front', 'slip_ratio_rear',
                                                      'slip_angle_front', 'slip_angle_rear')),
                          500.0 + 50 * math.sin(t), 700.0 - 50 * math.sin(t),
                          float(self.fallen[i])]
                out.append(('/ground_truth/state', ns, _joint_state(ns, names, values)))
            noisy = _odometry(ns, self.x[i] + 0.01, self.y[i], self.yaw[i], 0.0, self.speed[i])
            out.append(('/odom', ns, noisy))
            imu = Imu()
            imu.header.stamp = stamp(ns)
            q = frames.quaternion_from_roll_yaw(self.roll[i], self.yaw[i])
            imu.orientation.x, imu.orientation.y, imu.orientation.z, imu.orientation.w = (
                float(c) for c in q)
            out.append(('/imu/data', ns, imu))
            out.append(('/joint_states', ns, _joint_state(
                ns, ['steering', 'front_wheel', 'rear_wheel'], [self.steer[i], 0.0, 0.0],
                [0.0, 16.0, 16.0])))
            out.append(('/moto/command', ns + 200_000, _joint_state(
                ns, ['steering', 'front_wheel', 'rear_wheel'], velocity=[
                    0.2 * math.sin(t), 16.0, 16.5])))
            ref = PointStamped()
            ref.header.stamp = stamp(ns)
            ref.point.x = self.R * math.cos(self.theta[i] + self.LEAD)
            ref.point.y = self.R * math.sin(self.theta[i] + self.LEAD)
            out.append(('/moto/reference_point', ns + 100_000, ref))
            if self.ground_truth:  # the controller's self-describing state
                out.append(('/moto/controller_state', ns + 200_000, _joint_state(
                    ns, ['phi_e [rad]', 'tau [s]', 'tau_dot [1]'],
                    [-0.05, t, 0.25 + 0.01 * t])))
            if i % 10 == 0:
                diag = DiagnosticArray()
                diag.header.stamp = stamp(ns)
                status = DiagnosticStatus(name='controller_node: path following',
                                          level=DiagnosticStatus.OK, message='tracking')
                status.values = [KeyValue(key='tau_dot [1/s]', value=f'{0.25 + 0.01 * t:.6f}'),
                                 KeyValue(key='roll_equilibrium [rad]', value='-0.05')]
                diag.status.append(status)
                if not self.ground_truth and self.fall_at is not None and t >= self.fall_at:
                    diag.status.append(DiagnosticStatus(
                        name='sim_node: plant', level=DiagnosticStatus.ERROR,
                        message='fallen: |roll| beyond the roll limit'))
                out.append(('/diagnostics', ns, diag))
        return out
