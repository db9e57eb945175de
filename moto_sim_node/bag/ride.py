"""
Read a ride for identification from a bag: only what a real bike records (no rclpy).

The streams are ``imu/data`` (sensor_msgs/Imu), ``odom`` (nav_msgs/Odometry),
``joint_states`` (sensor_msgs/JointState) and ``moto/command`` (sensor_msgs/JointState), in
the bike's namespace; ``ground_truth/*`` is never read. Each message becomes the SAE channels
of :mod:`moto_control.identification.ride` at its header stamp; the message covariances give
the channels' noise (at least :data:`~moto_control.identification.ride.DEFAULT_SIGMA`).
"""

import math
from typing import Dict, List, Optional

from moto_control.identification.ride import (command_channels, imu_channels, joint_channels,
                                              odom_channels, Ride, ride_from_streams)
import numpy as np

from .errors import BagError
from .reader import iter_raw, open_reader
from .report import find_namespace, in_namespace
from .typesys import register_bag_types, typestore

__all__ = ['RIDE_TOPICS', 'read_ride']

#: The topics a ride is read from, with their types.
RIDE_TOPICS = {
    'imu': ('/imu/data', 'sensor_msgs/msg/Imu'),
    'odom': ('/odom', 'nav_msgs/msg/Odometry'),
    'joints': ('/joint_states', 'sensor_msgs/msg/JointState'),
    'command': ('/moto/command', 'sensor_msgs/msg/JointState'),
}
_NS = 1e-9


def _stamp(msg) -> float:
    return int(msg.header.stamp.sec) + int(msg.header.stamp.nanosec) * _NS


def _named(names, values) -> Dict[str, float]:
    return {str(n): float(v) for n, v in zip(names, values)}


def _sigma(cov, i) -> float:
    try:
        v = float(cov[i])
    except (IndexError, TypeError, ValueError):
        return 0.0
    return math.sqrt(v) if v > 0.0 and math.isfinite(v) else 0.0


def read_ride(path, namespace: Optional[str] = None) -> Ride:
    """
    Return the ride recorded in the bag at ``path``.

    :param path: bag directory or storage file
    :param namespace: the bike's namespace (None: the one the bag's plant topics are in)
    :raises BagError: the bag cannot be read, or lacks a topic the ride needs
    """
    reader = open_reader(path)
    try:
        return _read(reader, str(path), namespace)
    finally:
        reader.close()


def _read(reader, path: str, namespace: Optional[str]) -> Ride:
    if namespace is None:
        namespace = find_namespace(c.topic for c in reader.connections)
    register_bag_types(reader.connections)
    wanted = {}
    for key, (topic, msgtype) in RIDE_TOPICS.items():
        name = in_namespace(topic, namespace)
        conns = [c for c in reader.connections if c.topic == name]
        if not conns:
            raise BagError(f'{path}: no {name} ({msgtype}) in the bag: identify needs '
                           + ', '.join(in_namespace(t, namespace) for t, _ in
                                       RIDE_TOPICS.values()))
        if conns[0].msgtype != msgtype:
            raise BagError(f'{path}: {name} has type {conns[0].msgtype}, expected {msgtype}')
        wanted[conns[0].id] = key
    rows: Dict[str, List] = {k: [] for k in RIDE_TOPICS}
    sig = {'phi': [], 'v_rx': [], 'v_ry': []}
    store = typestore()
    conns = [c for c in reader.connections if c.id in wanted]
    for conn, log, raw in iter_raw(reader, conns):
        key = wanted[conn.id]
        try:
            msg = store.deserialize_cdr(raw, conn.msgtype)
        except Exception as err:  # noqa: B902 - any decoder failure means corrupt data
            raise BagError(f'{path}: a message on {conn.topic} does not decode: corrupt '
                           f'({err})') from None
        t = _stamp(msg)
        if key == 'imu':
            q, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
            try:
                ch = imu_channels((q.x, q.y, q.z, q.w), (w.x, w.y, w.z), (a.x, a.y, a.z))
            except ValueError:      # not a unit quaternion: a driver without orientation
                continue
            rows['imu'].append((t, ch))
            sig['phi'].append(_sigma(msg.orientation_covariance, 0))
        elif key == 'odom':
            tw = msg.twist.twist
            rows['odom'].append((t, odom_channels(tw.linear.x, tw.linear.y)))
            sig['v_rx'].append(_sigma(msg.twist.covariance, 0))
            sig['v_ry'].append(_sigma(msg.twist.covariance, 7))
        elif key == 'joints':
            pos = _named(msg.name, msg.position)
            vel = _named(msg.name, msg.velocity)
            rows['joints'].append((t, joint_channels(
                pos.get('steering', math.nan), vel.get('steering', math.nan),
                vel.get('front_wheel', math.nan), vel.get('rear_wheel', math.nan))))
        else:
            vel = _named(msg.name, msg.velocity)
            if 'steering' not in vel or 'rear_wheel' not in vel:
                continue
            rows['command'].append((t, command_channels(vel['steering'],
                                                        vel.get('front_wheel', 0.0),
                                                        vel['rear_wheel'])))
    for key in ('imu', 'odom', 'joints', 'command'):
        if not rows[key]:
            topic = in_namespace(RIDE_TOPICS[key][0], namespace)
            raise BagError(f'{path}: {topic} has no usable message')

    def stream(key):
        t = np.array([r[0] for r in rows[key]])
        names = rows[key][0][1].keys()
        return dict(t=t, **{n: np.array([r[1][n] for r in rows[key]]) for n in names})

    cmd = {'t': np.array([r[0] for r in rows['command']]),
           'u': np.array([r[1] for r in rows['command']])}
    sigma = {k: float(np.median(v)) for k, v in sig.items() if v}
    return ride_from_streams(cmd, stream('imu'), stream('odom'), stream('joints'), sigma,
                             source=path)
