"""
The contract's per-step messages in serialized form (CDR), without rclpy's conversions.

rclpy turns every message taken into a tree of generated Python objects and every message
published back into C structures; for the per-step sensor messages that costs more than the
DDS delivery (measured, one process: take of ``sensor_msgs/Imu`` 45 us, ``nav_msgs/Odometry``
72 us, ``sensor_msgs/JointState`` 31 us; raw 3-8 us). This module reads and writes those
messages as bytes (the subscription or publisher still has the real type: the graph, QoS
and bags see nothing different):

- **readers** (:func:`read_imu`, :func:`read_odometry`, :func:`read_joint_state`) return
  light objects with the fields of the message that the nodes use, under the same attribute
  paths (``msg.header.stamp.sec``, ``msg.pose.pose.orientation.x``, ...), so node code takes
  either; the stamp is a real ``builtin_interfaces/Time``. Plain CDR (XCDR1, little or big
  endian), as Fast DDS and Cyclone DDS send these types; any other encapsulation goes through
  ``rclpy.serialization.deserialize_message``.
- **writers** (:class:`ImuWriter`, :class:`OdometryWriter`, :class:`JointStateWriter`,
  :class:`ClockWriter`, :class:`TFWriter`, :class:`PointStampedWriter`) hold one message's
  bytes for fixed frame ids and names; a sample's numbers are packed into it at known offsets.

CDR (OMG DDS-XTypes 1.3, XCDR version 1; the ROS 2 wire format): a 4-byte encapsulation header
(``00 01``: little endian), then the fields in order, each primitive aligned to its size from
the end of the header; a string is a uint32 length (with the NUL) and its bytes; a sequence a
uint32 count and its elements; a fixed array its elements only. test_cdr.py checks every
writer against ``rclpy.serialization.serialize_message`` byte for byte and every reader
against ``deserialize_message``.
"""

import struct
from types import SimpleNamespace

from builtin_interfaces.msg import Time

__all__ = ['read_imu', 'read_odometry', 'read_joint_state', 'ImuWriter', 'OdometryWriter',
           'JointStateWriter', 'ClockWriter', 'TFWriter', 'PointStampedWriter']

_HEADER_LE = b'\x00\x01\x00\x00'
_U32 = {True: struct.Struct('<I'), False: struct.Struct('>I')}
_STAMP = {True: struct.Struct('<iI'), False: struct.Struct('>iI')}
_IMU_DOUBLES = {True: struct.Struct('<37d'), False: struct.Struct('>37d')}
_ODOM_DOUBLES = {True: struct.Struct('<85d'), False: struct.Struct('>85d')}


# -- reading ------------------------------------------------------------------------------------

class _Reader:
    """A cursor over one serialized message (offsets from the end of the 4-byte header)."""

    __slots__ = ('data', 'pos', 'le')

    def __init__(self, data: bytes):
        self.data = data
        self.pos = 4
        self.le = bool(data[1] & 1)

    def align(self, n: int) -> None:
        self.pos += (-(self.pos - 4)) % n

    def u32(self) -> int:
        self.align(4)
        (v,) = _U32[self.le].unpack_from(self.data, self.pos)
        self.pos += 4
        return v

    def string(self) -> str:
        n = self.u32()
        s = bytes(self.data[self.pos:self.pos + n - 1]).decode('utf-8') if n else ''
        self.pos += n
        return s

    def doubles(self, n: int) -> tuple:
        if n == 0:
            return ()
        self.align(8)
        v = struct.unpack_from(('<' if self.le else '>') + f'{n}d', self.data, self.pos)
        self.pos += 8 * n
        return v

    def header(self):
        self.align(4)
        sec, nanosec = _STAMP[self.le].unpack_from(self.data, self.pos)
        self.pos += 8
        # a real builtin_interfaces/Time: nodes copy it into the messages they publish
        return SimpleNamespace(stamp=Time(sec=sec, nanosec=nanosec), frame_id=self.string())


def _plain(data) -> bool:
    """Tell whether ``data`` is plain CDR (XCDR1, either byte order): what is read here."""
    return len(data) >= 4 and data[0] == 0 and data[1] in (0, 1)


def _xyz(v, i: int):
    return SimpleNamespace(x=v[i], y=v[i + 1], z=v[i + 2])


def _xyzw(v, i: int):
    return SimpleNamespace(x=v[i], y=v[i + 1], z=v[i + 2], w=v[i + 3])


def read_imu(data):
    """Return a ``sensor_msgs/Imu`` read from its serialized bytes (a light object)."""
    if not _plain(data):
        return _fallback(data, 'sensor_msgs.msg', 'Imu')
    r = _Reader(data)
    header = r.header()
    r.align(8)
    v = _IMU_DOUBLES[r.le].unpack_from(data, r.pos)
    return SimpleNamespace(header=header, orientation=_xyzw(v, 0),
                           orientation_covariance=v[4:13], angular_velocity=_xyz(v, 13),
                           angular_velocity_covariance=v[16:25],
                           linear_acceleration=_xyz(v, 25),
                           linear_acceleration_covariance=v[28:37])


def read_odometry(data):
    """Return a ``nav_msgs/Odometry`` read from its serialized bytes (a light object)."""
    if not _plain(data):
        return _fallback(data, 'nav_msgs.msg', 'Odometry')
    r = _Reader(data)
    header = r.header()
    child = r.string()
    r.align(8)
    v = _ODOM_DOUBLES[r.le].unpack_from(data, r.pos)
    pose = SimpleNamespace(pose=SimpleNamespace(position=_xyz(v, 0), orientation=_xyzw(v, 3)),
                           covariance=v[7:43])
    twist = SimpleNamespace(twist=SimpleNamespace(linear=_xyz(v, 43), angular=_xyz(v, 46)),
                            covariance=v[49:85])
    return SimpleNamespace(header=header, child_frame_id=child, pose=pose, twist=twist)


def read_joint_state(data):
    """Return a ``sensor_msgs/JointState`` read from its serialized bytes (a light object)."""
    if not _plain(data):
        return _fallback(data, 'sensor_msgs.msg', 'JointState')
    r = _Reader(data)
    header = r.header()
    name = [r.string() for _ in range(r.u32())]
    position = r.doubles(r.u32())
    velocity = r.doubles(r.u32())
    effort = r.doubles(r.u32())
    return SimpleNamespace(header=header, name=name, position=position, velocity=velocity,
                           effort=effort)


def _fallback(data, module: str, name: str):
    """Deserialize with rclpy (an encapsulation the readers here do not decode)."""
    import importlib
    from rclpy.serialization import deserialize_message
    return deserialize_message(bytes(data), getattr(importlib.import_module(module), name))


# -- writing ------------------------------------------------------------------------------------

class _Layout:
    """Builds a little-endian message: constant parts written, variable ones reserved."""

    def __init__(self):
        self.buf = bytearray(_HEADER_LE)

    def align(self, n: int) -> None:
        self.buf += b'\x00' * ((-(len(self.buf) - 4)) % n)

    def u32(self, v: int) -> None:
        self.align(4)
        self.buf += struct.pack('<I', v)

    def string(self, s: str) -> None:
        b = s.encode('utf-8') + b'\x00'
        self.u32(len(b))
        self.buf += b

    def stamp(self) -> int:
        """Reserve a builtin_interfaces/Time; return its offset."""
        self.align(4)
        off = len(self.buf)
        self.buf += b'\x00' * 8
        return off

    def header(self, frame_id: str) -> int:
        off = self.stamp()
        self.string(frame_id)
        return off

    def doubles(self, n: int) -> int:
        """Reserve ``n`` float64 (aligned, unless none); return their offset."""
        if n:
            self.align(8)
        off = len(self.buf)
        self.buf += b'\x00' * (8 * n)
        return off


_PACK_STAMP = struct.Struct('<iI').pack_into


class _Writer:
    """One message's bytes; :meth:`data` returns a copy to publish."""

    buf: bytearray
    _stamp_offsets: tuple

    def set_stamp(self, sec: int, nanosec: int) -> None:
        """Write the header stamp(s)."""
        for off in self._stamp_offsets:
            _PACK_STAMP(self.buf, off, sec, nanosec)

    def data(self) -> bytes:
        """Return the message's serialized bytes (for ``Publisher.publish``)."""
        return bytes(self.buf)


class ClockWriter(_Writer):
    """``rosgraph_msgs/Clock``."""

    def __init__(self):
        lay = _Layout()
        self._stamp_offsets = (lay.stamp(),)
        self.buf = lay.buf


class ImuWriter(_Writer):
    """``sensor_msgs/Imu`` of frame ``frame_id``: :meth:`pack` packs its 37 numbers."""

    _PACK = struct.Struct('<37d').pack_into

    def __init__(self, frame_id: str):
        lay = _Layout()
        self._stamp_offsets = (lay.header(frame_id),)
        self._off = lay.doubles(37)
        self.buf = lay.buf

    def pack(self, orientation, orientation_covariance, angular_velocity,
             angular_velocity_covariance, linear_acceleration,
             linear_acceleration_covariance) -> None:
        """Write the quaternion (x, y, z, w), the vectors and the 3x3 covariances (9 each)."""
        self._PACK(self.buf, self._off, *orientation, *orientation_covariance,
                   *angular_velocity, *angular_velocity_covariance, *linear_acceleration,
                   *linear_acceleration_covariance)


class OdometryWriter(_Writer):
    """``nav_msgs/Odometry`` of fixed frames: :meth:`pack` packs its 85 numbers."""

    _PACK = struct.Struct('<85d').pack_into

    def __init__(self, frame_id: str, child_frame_id: str):
        lay = _Layout()
        self._stamp_offsets = (lay.header(frame_id),)
        lay.string(child_frame_id)
        self._off = lay.doubles(85)
        self.buf = lay.buf

    def pack(self, position, orientation, pose_covariance, linear, angular,
             twist_covariance) -> None:
        """Write position (3), quaternion (x, y, z, w), 6x6 covariance (36), twist (3 + 3, 36)."""
        self._PACK(self.buf, self._off, *position, *orientation, *pose_covariance, *linear,
                   *angular, *twist_covariance)


class JointStateWriter(_Writer):
    """``sensor_msgs/JointState`` of fixed names: positions and / or velocities, no effort."""

    def __init__(self, frame_id: str, names, velocity: bool = True, position: bool = True):
        lay = _Layout()
        self._stamp_offsets = (lay.header(frame_id),)
        names = list(names)
        n = len(names)
        lay.u32(n)
        for name in names:
            lay.string(name)
        lay.u32(n if position else 0)
        self._pos = lay.doubles(n) if position else None
        lay.u32(n if velocity else 0)
        self._vel = lay.doubles(n) if velocity else None
        lay.u32(0)                      # effort
        self.buf = lay.buf
        self._pack = struct.Struct(f'<{n}d').pack_into

    def pack(self, position=None, velocity=None) -> None:
        """Write the positions and the velocities (those the message has)."""
        if self._pos is not None:
            self._pack(self.buf, self._pos, *position)
        if self._vel is not None:
            self._pack(self.buf, self._vel, *velocity)


class PointStampedWriter(_Writer):
    """``geometry_msgs/PointStamped`` of frame ``frame_id``."""

    _PACK = struct.Struct('<3d').pack_into

    def __init__(self, frame_id: str):
        lay = _Layout()
        self._stamp_offsets = (lay.header(frame_id),)
        self._off = lay.doubles(3)
        self.buf = lay.buf

    def pack(self, x: float, y: float, z: float = 0.0) -> None:
        """Write the point."""
        self._PACK(self.buf, self._off, x, y, z)


class TFWriter(_Writer):
    """``tf2_msgs/TFMessage`` of fixed ``(frame_id, child_frame_id)`` pairs, one stamp."""

    _PACK = struct.Struct('<7d').pack_into

    def __init__(self, pairs):
        lay = _Layout()
        pairs = list(pairs)
        lay.u32(len(pairs))
        stamps, offs = [], []
        for parent, child in pairs:
            stamps.append(lay.header(parent))
            lay.string(child)
            offs.append(lay.doubles(7))
        self._stamp_offsets = tuple(stamps)
        self._offs = tuple(offs)
        self.buf = lay.buf

    def pack(self, i: int, translation, rotation) -> None:
        """Write transform ``i``: translation (x, y, z), rotation (x, y, z, w)."""
        self._PACK(self.buf, self._offs[i], *translation, *rotation)
