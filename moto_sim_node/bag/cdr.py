"""
Fast readers of the CDR messages ``bag_report`` reads by the thousand.

rosbags' generated deserializer builds a whole message object and checks every string: on
a 60 s run that was most of the report's time (a ``JointState`` of 30 names: ~90 us). These
readers take the fields the report uses straight from little-endian CDR bytes, with the
alignment and the checks of rosbags (:mod:`rosbags.serde.cdr`): string lengths and
terminators, UTF-8, sequence counts that fit, arrays inside the data, no more than 3 bytes
of padding after the message. What rosbags refuses they refuse too (``ValueError`` or
``struct.error``), and the caller then decodes with rosbags, which accepts the message or
names its problem; a big-endian message is left to rosbags as well.

Positions count from the start of the CDR payload, after the 4-byte encapsulation header
(CDR aligns to those); ``raw[4 + pos]`` is the byte at ``pos``. A reader is made per topic
(:func:`make_reader`): it remembers the strings it has already checked. (The nodes' own
readers, :mod:`moto_sim_node.msgs.cdr`, serve rclpy's raw subscriptions; these serve a bag and
refuse exactly what rosbags refuses.)
"""

import struct

import numpy as np

__all__ = ['make_reader', 'READERS']

_U32 = struct.Struct('<I').unpack_from
_TIME = struct.Struct('<iI').unpack_from
#: nav_msgs/Odometry after child_frame_id: pose.pose (position x y z: 0-2, orientation x y z
#: w: 3-6), pose.covariance (7-42), twist.twist (linear 43-45, angular 46-48), its covariance
_ODOMETRY = 85
#: sensor_msgs/Imu after the header: orientation (0-3), its covariance (4-12),
#: angular_velocity (13-15), its covariance (16-24), linear_acceleration (25-27), its cov.
_IMU = 37
#: geometry_msgs/PointStamped after the header: point x y z
_POINT = 3
_LITTLE_ENDIAN = b'\x00\x01'
_F64 = np.dtype('<f8')
_DOUBLES = {n: struct.Struct(f'<{n}d').unpack_from for n in (_ODOMETRY, _IMU, _POINT)}


def _payload_size(raw) -> int:
    """Return the payload length of a little-endian CDR message; refuse any other."""
    if len(raw) < 4 or raw[:2] != _LITTLE_ENDIAN:
        raise ValueError('not little-endian CDR')
    return len(raw) - 4


def _end(raw, pos: int) -> None:
    """Refuse more than 3 bytes after the message (rosbags' size check)."""
    if pos + 7 < len(raw):
        raise ValueError('CDR message size mismatch')


class _Reader:
    """The strings of one topic: each distinct one is decoded (checked as UTF-8) once."""

    def __init__(self):
        self._seen = set()

    def _string(self, raw, size: int, pos: int) -> int:
        """Check the string at ``pos`` (4-aligned here); return where it ends."""
        length, = _U32(raw, 4 + pos)
        end = pos + 4 + length
        if length < 1 or end > size or raw[3 + end] != 0:
            raise ValueError(f'invalid string at {pos}')
        text = bytes(raw[8 + pos:3 + end])
        if text not in self._seen:
            text.decode()
            self._seen.add(text)
        return end

    def _header(self, raw, size: int) -> tuple:
        """Return ``(header.stamp [ns], position after the header)``."""
        sec, nanosec = _TIME(raw, 4)
        return sec * 1_000_000_000 + nanosec, self._string(raw, size, 8)

    def _stamped(self, raw, n: int, frame: bool = False) -> tuple:
        """Return ``(stamp, n float64)`` after the header (and a ``child_frame_id``)."""
        size = _payload_size(raw)
        stamp, pos = self._header(raw, size)
        if frame:
            pos = self._string(raw, size, (pos + 3) & -4)
        pos = (pos + 7) & -8
        values = _DOUBLES[n](raw, 4 + pos)
        _end(raw, pos + 8 * n)
        return stamp, values


class _Odometry(_Reader):
    """``nav_msgs/Odometry``: ``(stamp, 85 float64)`` (indices: :data:`_ODOMETRY`)."""

    def __call__(self, raw) -> tuple:
        return self._stamped(raw, _ODOMETRY, frame=True)


class _Imu(_Reader):
    """``sensor_msgs/Imu``: ``(stamp, 37 float64)`` (indices: :data:`_IMU`)."""

    def __call__(self, raw) -> tuple:
        return self._stamped(raw, _IMU)


class _PointStamped(_Reader):
    """``geometry_msgs/PointStamped``: ``(stamp, (x, y, z))``."""

    def __call__(self, raw) -> tuple:
        return self._stamped(raw, _POINT)


class _Clock(_Reader):
    """``rosgraph_msgs/Clock``: ``(clock [ns], ())``."""

    def __call__(self, raw) -> tuple:
        _payload_size(raw)
        sec, nanosec = _TIME(raw, 4)
        _end(raw, 8)
        return sec * 1_000_000_000 + nanosec, ()


class _JointState(_Reader):
    """
    ``sensor_msgs/JointState``: ``(stamp, (names, position, velocity))``; effort is checked.

    A topic's names seldom change: a name block byte for byte the previous one's, at the
    same position, reuses its decoded names.
    """

    def __init__(self):
        super().__init__()
        self._at = -1           # payload position of the last name block
        self._block = b''       # its bytes: the count, the lengths, the strings
        self._names = ()
        self._block_end = 0

    def __call__(self, raw) -> tuple:
        size = _payload_size(raw)
        stamp, pos = self._header(raw, size)
        pos = (pos + 3) & -4
        if pos == self._at and raw[4 + pos:4 + self._block_end] == self._block:
            names, pos = self._names, self._block_end
        else:
            start = pos
            names, pos = self._read_names(raw, size, pos)
            self._at, self._block_end, self._names = start, pos, names
            self._block = bytes(raw[4 + start:4 + pos])
        position, pos = self._doubles(raw, size, pos)
        velocity, pos = self._doubles(raw, size, pos)
        _, pos = self._doubles(raw, size, pos)
        _end(raw, pos)
        return stamp, (names, position, velocity)

    def _read_names(self, raw, size: int, pos: int) -> tuple:
        count, = _U32(raw, 4 + pos)
        pos += 4
        if pos + 5 * count > size:
            raise ValueError(f'invalid sequence length {count}')
        names = []
        for _ in range(count):
            pos = (pos + 3) & -4
            end = self._string(raw, size, pos)
            names.append(bytes(raw[8 + pos:3 + end]).decode())
            pos = end
        return tuple(names), pos

    @staticmethod
    def _doubles(raw, size: int, pos: int) -> tuple:
        pos = (pos + 3) & -4
        count, = _U32(raw, 4 + pos)
        pos += 4
        if pos + 8 * count > size:
            raise ValueError(f'invalid sequence length {count}')
        if count:
            pos = (pos + 7) & -8
        values = np.frombuffer(raw, dtype=_F64, count=count, offset=4 + pos)
        return values, pos + 8 * count


#: the message types with a fast reader: type name -> reader class
READERS = {
    'nav_msgs/msg/Odometry': _Odometry,
    'sensor_msgs/msg/Imu': _Imu,
    'sensor_msgs/msg/JointState': _JointState,
    'rosgraph_msgs/msg/Clock': _Clock,
    'geometry_msgs/msg/PointStamped': _PointStamped,
}


def make_reader(msgtype: str):
    """Return a new reader ``raw -> (stamp [ns], fields)`` of ``msgtype``, or None."""
    cls = READERS.get(msgtype)
    return cls() if cls is not None else None
