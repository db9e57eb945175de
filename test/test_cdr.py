"""
moto_sim_node.msgs.cdr against rclpy's own serialization (the independent reader and writer).

Every writer's bytes must read back with ``rclpy.serialization.deserialize_message`` as the
message built with rclpy (and be no longer than ``serialize_message`` makes it; rclpy leaves
its padding bytes uninitialised and may end with 4 bytes more, so the bytes themselves cannot
be compared), and every reader must
give the fields that ``deserialize_message`` gives, over random values and frame ids / joint
names of every length modulo the alignments (0-9 characters).
"""

import random

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped, TransformStamped
from moto_sim_node.msgs import cdr
from nav_msgs.msg import Odometry
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from tf2_msgs.msg import TFMessage

RNG = random.Random(20261217)


def _name(n):
    return ''.join(RNG.choice('abcxyz_/0') for _ in range(n))


def _v(n):
    return [RNG.uniform(-1e3, 1e3) for _ in range(n)]


def _stamp():
    return RNG.randrange(-2 ** 31, 2 ** 31), RNG.randrange(0, 10 ** 9)


def _same(writer, msg, data) -> bool:
    """Check that the writer's bytes read back (rclpy) as ``msg``, no longer than rclpy's."""
    mine = writer.data()
    return len(mine) <= len(data) and deserialize_message(mine, type(msg)) == msg


@pytest.mark.parametrize('n', range(10))
def test_imu_writer_and_reader_match_rclpy(n):
    """Imu: the writer's bytes are rclpy's; the reader gives rclpy's fields."""
    frame = _name(n)
    w = cdr.ImuWriter(frame)
    sec, nsec = _stamp()
    q, qc, av, avc, la, lac = _v(4), _v(9), _v(3), _v(9), _v(3), _v(9)
    w.set_stamp(sec, nsec)
    w.pack(q, qc, av, avc, la, lac)
    m = Imu()
    m.header.stamp, m.header.frame_id = Time(sec=sec, nanosec=nsec), frame
    m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = q
    m.orientation_covariance = qc
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = av
    m.angular_velocity_covariance = avc
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = la
    m.linear_acceleration_covariance = lac
    data = serialize_message(m)
    assert _same(w, m, data)
    r = cdr.read_imu(data)
    ref = deserialize_message(data, Imu)
    assert (r.header.stamp.sec, r.header.stamp.nanosec, r.header.frame_id) == (
        ref.header.stamp.sec, ref.header.stamp.nanosec, ref.header.frame_id)
    o = ref.orientation
    assert (r.orientation.x, r.orientation.y, r.orientation.z, r.orientation.w) == (
        o.x, o.y, o.z, o.w)
    assert list(r.orientation_covariance) == list(ref.orientation_covariance)
    for a in ('angular_velocity', 'linear_acceleration'):
        x, y = getattr(r, a), getattr(ref, a)
        assert (x.x, x.y, x.z) == (y.x, y.y, y.z)
        assert list(getattr(r, a + '_covariance')) == list(getattr(ref, a + '_covariance'))


@pytest.mark.parametrize('n', range(10))
def test_odometry_writer_and_reader_match_rclpy(n):
    """Odometry: frame and child frame of every length; every number in place."""
    frame, child = _name(n), _name((3 * n + 1) % 10)
    w = cdr.OdometryWriter(frame, child)
    sec, nsec = _stamp()
    p, q, pc, lin, ang, tc = _v(3), _v(4), _v(36), _v(3), _v(3), _v(36)
    w.set_stamp(sec, nsec)
    w.pack(p, q, pc, lin, ang, tc)
    m = Odometry()
    m.header.stamp, m.header.frame_id, m.child_frame_id = Time(sec=sec, nanosec=nsec), frame, \
        child
    pp = m.pose.pose
    pp.position.x, pp.position.y, pp.position.z = p
    pp.orientation.x, pp.orientation.y, pp.orientation.z, pp.orientation.w = q
    m.pose.covariance = pc
    tw = m.twist.twist
    tw.linear.x, tw.linear.y, tw.linear.z = lin
    tw.angular.x, tw.angular.y, tw.angular.z = ang
    m.twist.covariance = tc
    data = serialize_message(m)
    assert _same(w, m, data)
    r = cdr.read_odometry(data)
    ref = deserialize_message(data, Odometry)
    assert r.child_frame_id == ref.child_frame_id and r.header.frame_id == ref.header.frame_id
    assert r.header.stamp.sec == sec and r.header.stamp.nanosec == nsec
    rp, fp = r.pose.pose, ref.pose.pose
    assert (rp.position.x, rp.position.y, rp.position.z) == (fp.position.x, fp.position.y,
                                                             fp.position.z)
    assert (rp.orientation.x, rp.orientation.w) == (fp.orientation.x, fp.orientation.w)
    assert list(r.pose.covariance) == list(ref.pose.covariance)
    rt, ft = r.twist.twist, ref.twist.twist
    assert (rt.linear.x, rt.linear.y, rt.angular.z) == (ft.linear.x, ft.linear.y, ft.angular.z)
    assert list(r.twist.covariance) == list(ref.twist.covariance)


@pytest.mark.parametrize('n', range(10))
@pytest.mark.parametrize('position, velocity', [(True, True), (True, False), (False, True)])
def test_joint_state_writer_and_reader_match_rclpy(n, position, velocity):
    """JointState: 1-4 names of every length, positions and / or velocities."""
    frame = _name(n)
    names = [_name(RNG.randrange(10)) for _ in range(1 + n % 4)]
    w = cdr.JointStateWriter(frame, names, velocity=velocity, position=position)
    sec, nsec = _stamp()
    pos, vel = _v(len(names)), _v(len(names))
    w.set_stamp(sec, nsec)
    w.pack(pos if position else None, vel if velocity else None)
    m = JointState()
    m.header.stamp, m.header.frame_id = Time(sec=sec, nanosec=nsec), frame
    m.name = names
    if position:
        m.position = pos
    if velocity:
        m.velocity = vel
    data = serialize_message(m)
    assert _same(w, m, data)
    m.effort = _v(len(names)) if n % 2 else []       # the reader reads efforts too
    data = serialize_message(m)
    r = cdr.read_joint_state(data)
    ref = deserialize_message(data, JointState)
    assert r.name == list(ref.name) and r.header.frame_id == frame
    assert list(r.position) == list(ref.position) and list(r.velocity) == list(ref.velocity)
    assert list(r.effort) == list(ref.effort)


def test_clock_point_and_tf_writers_match_rclpy():
    """Clock, PointStamped and a TFMessage of five transforms with frames of assorted lengths."""
    sec, nsec = _stamp()
    for n in range(10):
        frame = _name(n)
        w = cdr.PointStampedWriter(frame)
        w.set_stamp(sec, nsec)
        x, y, z = _v(3)
        w.pack(x, y, z)
        m = PointStamped()
        m.header.stamp, m.header.frame_id = Time(sec=sec, nanosec=nsec), frame
        m.point.x, m.point.y, m.point.z = x, y, z
        assert _same(w, m, serialize_message(m))
    w = cdr.ClockWriter()
    w.set_stamp(sec, nsec)
    m = Clock(clock=Time(sec=sec, nanosec=nsec))
    assert _same(w, m, serialize_message(m))
    pairs = [('odom', 'base_footprint'), ('base_footprint', 'base_link'), ('a', 'bb'),
             ('ccc', ''), ('', 'dddd')]
    w = cdr.TFWriter(pairs)
    w.set_stamp(sec, nsec)
    msg = TFMessage()
    for i, (parent, child) in enumerate(pairs):
        t, q = _v(3), _v(4)
        w.pack(i, t, q)
        ts = TransformStamped()
        ts.header.stamp, ts.header.frame_id, ts.child_frame_id = \
            Time(sec=sec, nanosec=nsec), parent, child
        tr = ts.transform
        tr.translation.x, tr.translation.y, tr.translation.z = t
        tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w = q
        msg.transforms.append(ts)
    assert _same(w, msg, serialize_message(msg))


def test_big_endian_plain_cdr_is_read():
    """A big-endian sender (encapsulation 00 00): the same fields."""
    m = JointState()
    m.header.frame_id, m.name, m.position, m.velocity = 'f', ['steering'], [0.25], [-2.0]
    m.header.stamp.sec, m.header.stamp.nanosec = 7, 9
    le = serialize_message(m)
    # re-encode by hand in big endian: stamp, frame 'f', 1 name, 1 position, 1 velocity, 0
    import struct
    be = (b'\x00\x00\x00\x00' + struct.pack('>iI', 7, 9) + struct.pack('>I', 2) + b'f\x00'
          + b'\x00\x00' + struct.pack('>I', 1) + struct.pack('>I', 9) + b'steering\x00'
          + b'\x00\x00\x00' + struct.pack('>I', 1) + struct.pack('>d', 0.25)
          + struct.pack('>I', 1) + b'\x00' * 4 + struct.pack('>d', -2.0) + struct.pack('>I', 0))
    assert len(be) <= len(le)
    r = cdr.read_joint_state(be)
    assert (r.header.stamp.sec, r.header.stamp.nanosec, r.header.frame_id) == (7, 9, 'f')
    assert r.name == ['steering'] and list(r.position) == [0.25] and list(r.velocity) == [-2.0]


def test_read_stamp_is_a_real_time_message():
    """The stamp read can go into a published message as it is (field checks on or off)."""
    m = Imu()
    m.header.stamp = Time(sec=3, nanosec=4)
    r = cdr.read_imu(serialize_message(m))
    assert isinstance(r.header.stamp, Time) and r.header.stamp == m.header.stamp
