"""
Record topics into a Jazzy rosbag2 directory with MCAP storage, raw and losing nothing.

Usage::

    bag_recorder [-o BAG] [TOPIC ...] [--use-sim-time] [--chunk-size BYTES] ...
    bag_recorder --recover BAG [-o NEW_BAG]
    python -m moto_sim_node.bag.recorder ...   (same thing)

Exit status: 0 closed; 1 a write error stopped the recording (what was complete is kept and
closed); 2 bad input (option, parameter, output directory), one line each.

With no topics it records every topic that has a publisher; ``--ros-args -p name:=value``
sets any parameter below (see ``config/bag_recorder.yaml``). Relative topic names resolve in
the recorder's namespace, like every node's: ``bag_recorder odom --ros-args -r __ns:=/bike1``
records ``/bike1/odom``; ``/clock`` is absolute.

How it records:

- **Discovery.** The ROS graph is polled every ``discovery_period`` [s]; a topic that appears
  mid-run is subscribed at the next poll. A topic's publishers must exist for it to be
  subscribed (their QoS and type hash are needed).
- **Raw.** Subscriptions are ``raw=True``: the CDR bytes go to the bag untouched.
- **QoS.** History KEEP_ALL (nothing dropped, :mod:`moto_sim_node.runtime.qos`). Reliability and
  durability adapt to the publishers as ``ros2 bag record`` does: reliable unless a publisher
  is best effort (a reliable reader would not match it), transient local when every publisher
  is (so latched topics such as ``/moto/reference_path`` are caught late). The publishers'
  QoS profiles are stored as the topic's ``offered_qos_profiles``.
- **Types.** The RIHS01 type hash comes from the publishers' endpoint info (rmw computes it;
  it is what rosbag2 stores). The message definition comes from rosbags' Jazzy type store, or
  from ``share/<pkg>/msg/*.msg``. Both go into ``metadata.yaml``, the MCAP schema (so Foxglove
  decodes the bag) and the MCAP channel metadata (``topic_type_hash``). A type that cannot be
  imported in Python cannot be subscribed; it is reported once and skipped.
- **Stamps.** The log time is the node clock at receipt, so ``use_sim_time`` stamps in sim
  time: the last ``/clock`` received (the recorder follows ``/clock`` with a subscription of
  its own, because the node clock reads 0 both before the first ``/clock`` and at a sim time
  of 0). Messages that arrive before the first ``/clock`` are held and written with its time:
  nothing is stamped 0 for want of a clock.
- **Durability.** Chunks are built in memory (``chunk_size`` bytes, at most 1 MiB, which is
  rosbags' own limit) and flushed to the OS when full and every ``chunk_duration`` [s]. After a
  SIGKILL every flushed chunk is readable; ``--recover`` rewrites them into a closed bag.
  Memory stays flat: one open chunk plus a small index entry per chunk.
- **Shutdown.** SIGINT and SIGTERM set a flag. The recorder then takes what is still queued
  in the DDS readers (up to ``drain_timeout`` [s]), writes the summary and ``metadata.yaml``.
  rclpy's own signal handlers are not installed: they shut the context down at once, and the
  queued messages could no longer be taken. A second signal skips the drain.
- **Write errors** (a full disk, ENOSPC, or any other ``OSError`` on write): the recording
  stops at once, without a drain. The chunk that failed is dropped and the file cut back to
  the last complete chunk; then the summary and ``metadata.yaml`` are written for what is
  there (counts included). One line says so, ``bag_recorder: error: recording stopped:
  cannot write <file>: No space left on device; <bag> keeps N messages on M topic(s)
  (summary and metadata.yaml written)``, and the exit code is 1. When not even the summary
  fits, the line says so: the file then reads as a killed recorder's, and ``--recover``
  rewrites it.
- **Housekeeping timers** (discovery, chunk flush, status) run on the steady clock, not the
  node clock: they must run before ``/clock`` starts and while sim time is paused.
- **Custom data** in ``metadata.yaml``: ``wall_time_s``, the wall time over which the log
  time advanced (under sim time: from the first ``/clock`` to the last new sim time, the
  run's wall time), ``recording_wall_time_s`` (open to close), ``use_sim_time``.
- **Splitting** (optional): ``max_bag_size`` [byte] / ``max_bag_duration`` [s of log time]
  start a new ``<bag>_<i>.mcap`` in the same directory, as rosbag2 does.
"""

import argparse
from dataclasses import dataclass
import datetime
import signal
import struct
import sys
import time

from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.clock import Clock as RosClock, ClockType
from rclpy.exceptions import InvalidHandle, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosgraph_msgs.msg import Clock

from .errors import BagError, BagWriteError
from .metadata import normalise_topic, qos_time
from .reader import recover_bag
from .typesys import import_msg_class, message_definition
from .writer import BagWriter
from ..errors import StartupError
from ..runtime.cli import (ArgumentParser, EXIT_BAD_INPUT, parameter_help, quiet_broken_pipe,
                           split_ros_args)
from ..runtime.declare import declare_table
from ..runtime.event_loop import make_loop
from ..runtime.parameters import EVENT_LOOP_PARAMETERS, RECORDER_PARAMETERS
from ..runtime.qos import SENSOR_QOS
from ..runtime.start import refuse_undeclared, ros_init, startup_message

__all__ = ['BagRecorder', 'RecorderConfig', 'main', 'qos_to_rosbags', 'subscription_qos']

#: Exit code when a write error (disk full) stopped the recording; the bag keeps what was
#: complete before it.
EXIT_WRITE_ERROR = 1
#: Most messages taken from one topic per executor callback [messages].
_BURST = 256


def _clock_ns(data: bytes) -> int:
    """
    Return the time [ns] of a serialized rosgraph_msgs/Clock.

    CDR: a 4-byte header, then int32 sec and uint32 nanosec in the byte order that the
    header's second byte names.
    """
    sec, nanosec = struct.unpack_from('<iI' if data[1] & 1 else '>iI', data, 4)
    return sec * 1_000_000_000 + nanosec


class _Topic:
    """A recorded topic: its bag connection and its raw subscription."""

    __slots__ = ('conn', 'sub', 'clock')

    def __init__(self, conn):
        self.conn = conn
        self.sub = None
        self.clock = False      #: /clock under sim time: each message also sets the log time


@dataclass(frozen=True)
class RecorderConfig:
    """Recorder settings, copied once from the node parameters."""

    output: str                 #: bag directory to create
    topics: tuple               #: topics to record; empty for all
    exclude_topics: tuple       #: topics never recorded
    include_hidden_topics: bool  #: also record hidden topics (a segment starting with ``_``)
    discovery_period: float     #: graph poll period [s]
    chunk_size: int             #: MCAP chunk size [byte]
    chunk_duration: float       #: flush the open chunk at least this often [s]; 0 never
    compression: str            #: ``none`` or ``zstd`` chunk compression
    max_bag_size: int           #: split after this many bytes [byte]; 0 never
    max_bag_duration: float     #: split after this much log time [s]; 0 never
    status_period: float        #: status line period [s]; 0 never
    drain_timeout: float        #: time allowed to take queued messages at shutdown [s]
    #: shortest time between two wake-ups of the event loop (more messages per wake-up) [s]
    min_wake_interval: float = 0.0


def _qos_time(duration):
    return qos_time(duration.nanoseconds)


def qos_to_rosbags(profile):
    """
    Convert an rclpy ``QoSProfile`` (as in a publisher's endpoint info) to a rosbags ``Qos``.

    :param profile: rclpy QoS profile
    """
    def enum(cls, value, unknown):
        try:
            return cls(int(value))
        except ValueError:
            return unknown

    return Qos(
        history=enum(QosHistory, profile.history, QosHistory.UNKNOWN),
        depth=int(profile.depth),
        reliability=enum(QosReliability, profile.reliability, QosReliability.UNKNOWN),
        durability=enum(QosDurability, profile.durability, QosDurability.UNKNOWN),
        deadline=_qos_time(profile.deadline),
        lifespan=_qos_time(profile.lifespan),
        liveliness=enum(QosLiveliness, profile.liveliness, QosLiveliness.UNKNOWN),
        liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def subscription_qos(offered):
    """
    Return the recorder's subscription QoS for a topic whose publishers offer ``offered``.

    KEEP_ALL always; reliable unless a publisher is best effort; transient local when every
    publisher is.

    :param offered: rclpy QoS profiles of the topic's publishers
    """
    qos = QoSProfile(history=SENSOR_QOS.history, depth=SENSOR_QOS.depth,
                     reliability=SENSOR_QOS.reliability, durability=SENSOR_QOS.durability)
    if any(p.reliability == ReliabilityPolicy.BEST_EFFORT for p in offered):
        qos.reliability = ReliabilityPolicy.BEST_EFFORT
    else:
        qos.reliability = ReliabilityPolicy.RELIABLE
    if offered and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered):
        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    else:
        qos.durability = DurabilityPolicy.VOLATILE
    return qos


class BagRecorder(Node):
    """Record topics raw into a rosbag2 directory with MCAP storage."""

    #: the parameters it declares (``declare_table``; ``--help`` lists them)
    PARAMETERS = RECORDER_PARAMETERS

    def __init__(self, **kwargs):
        """Declare parameters, open the bag, start discovery; ``kwargs`` go to ``Node``."""
        super().__init__('bag_recorder', **kwargs)
        v = declare_table(self, self.PARAMETERS)    # compression: 'none' or 'zstd'

        def topics(names):
            # relative names resolve in the recorder's namespace (-r __ns:=/bike1: 'odom' is
            # /bike1/odom), as every node's topics do
            return tuple(normalise_topic(t, self.get_namespace(), self.get_name())
                         for t in names if t.strip())

        cfg = RecorderConfig(
            output=v['output'] or datetime.datetime.now().strftime('rosbag2_%Y_%m_%d-%H_%M_%S'),
            topics=topics(v['topics']), exclude_topics=topics(v['exclude_topics']),
            **{f: v[f] for f in ('include_hidden_topics', 'discovery_period', 'chunk_size',
                                 'chunk_duration', 'compression', 'max_bag_size',
                                 'max_bag_duration', 'status_period', 'drain_timeout',
                                 'min_wake_interval')})
        refuse_undeclared(self)
        self.cfg = cfg
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._writer = BagWriter(
            cfg.output, chunk_size=cfg.chunk_size, compression=cfg.compression,
            max_file_size=cfg.max_bag_size,
            max_file_duration=int(round(cfg.max_bag_duration * 1e9)))
        self._writer.create()
        self._use_sim_time = bool(self.get_parameter('use_sim_time').value)
        self._subscriptions_by_topic = {}
        self._skipped = {}
        self._pending = []
        self._wall_open = time.monotonic()
        self._wall_first = None
        self._wall_last = None
        self._last_log = -1
        self._sim_now = None
        self._clock_sub = None
        if self._use_sim_time:
            # The recorder follows /clock itself: the node clock reads 0 both before the first
            # /clock and at a sim time of 0 s, which a sim may well start at.
            # (until /clock itself is recorded: then its recording subscription sets the time
            # too, one reader fewer for the sim to deliver each step to)
            self._clock_sub = self.create_subscription(
                Clock, '/clock', self._on_clock,
                QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        self._last_status = (self._wall_open, 0)
        self._closed = False
        #: the write error (e.g. ENOSPC) that stopped the recording; '' while recording
        self.error = ''
        #: what close() could not write after such an error; '' when everything was closed
        self.close_problem = ''

        steady = RosClock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(cfg.discovery_period, self.discover, clock=steady)
        if cfg.chunk_duration > 0.0:
            self.create_timer(cfg.chunk_duration, self._flush_chunk, clock=steady)
        self._status_timer = None
        if cfg.status_period > 0.0:
            self._status_timer = self.create_timer(cfg.status_period, self._status, clock=steady)
        what = ', '.join(cfg.topics) if cfg.topics else 'all topics'
        self.get_logger().info(
            f'recording {what} to {cfg.output} (MCAP, chunk {cfg.chunk_size} B, '
            f"{'sim' if self._use_sim_time else 'system'} time)")
        self.discover()

    # -- parameters ---------------------------------------------------------------------------

    def _on_set_parameters(self, params):
        """Refuse changes while recording: every parameter is read once at start."""
        for param in params:
            if param.name != 'use_sim_time':
                return SetParametersResult(
                    successful=False, reason=f'{param.name} is read once at start')
        return SetParametersResult(successful=True)

    # -- discovery ----------------------------------------------------------------------------

    def _wanted(self, topic):
        cfg = self.cfg
        if cfg.topics and topic not in cfg.topics:
            return False
        if topic in cfg.exclude_topics:
            return False
        if not cfg.include_hidden_topics and not cfg.topics and topic_or_service_is_hidden(topic):
            return False
        return True

    def _skip(self, topic, reason):
        if self._skipped.get(topic) != reason:
            self._skipped[topic] = reason
            self.get_logger().warn(f'not recording {topic}: {reason}')

    def discover(self):
        """Subscribe every wanted topic that has publishers and is not yet recorded."""
        if self._closed:
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subscriptions_by_topic or not self._wanted(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            msgtype = types[0]
            if len(types) > 1:
                self._skip(topic, f'several types {types}; recording {msgtype} only')
            try:
                msg_class = import_msg_class(msgtype)
            except (ImportError, ValueError) as err:
                self._skip(topic, f'unknown message type {msgtype} (cannot import it: {err})')
                continue
            try:
                msgdef, rihs01 = message_definition(msgtype)
            except BagError as err:
                self.get_logger().warn(f'{topic}: {err}; stored without a schema')
                msgdef, rihs01 = '', ''
            offered_hash = next((str(p.topic_type_hash) for p in publishers
                                 if p.topic_type == msgtype
                                 and str(p.topic_type_hash).startswith('RIHS01_')), '')
            if offered_hash and rihs01 and offered_hash != rihs01:
                self.get_logger().warn(
                    f'{topic}: publisher type hash {offered_hash} differs from the '
                    f"definition found for {msgtype} ({rihs01}); keeping the publisher's")
            rihs01 = offered_hash or rihs01 or 'RIHS01_' + '0' * 64
            offered = [p.qos_profile for p in publishers if p.topic_type == msgtype]
            conn = self._writer.add_connection(
                topic, msgtype, msgdef=msgdef, rihs01=rihs01,
                offered_qos_profiles=[qos_to_rosbags(q) for q in offered])
            entry = _Topic(conn)
            entry.clock = (self._use_sim_time and topic == '/clock'
                           and msgtype == 'rosgraph_msgs/msg/Clock')
            entry.sub = self.create_subscription(
                msg_class, topic, lambda data, entry=entry: self._on_message(entry, data),
                subscription_qos(offered), raw=True)
            self._subscriptions_by_topic[topic] = entry
            if entry.clock and self._clock_sub is not None:
                self.destroy_subscription(self._clock_sub)
                self._clock_sub = None
            self._skipped.pop(topic, None)
            self.get_logger().info(f'subscribed {topic} [{msgtype}]')

    @property
    def topics(self):
        """Return the topics being recorded."""
        return sorted(self._subscriptions_by_topic)

    # -- recording ----------------------------------------------------------------------------

    def _on_message(self, entry, data):
        """
        Record one message, then take what else is queued on the topic (up to a burst).

        Taking directly from the subscription spares the executor's per-message overhead,
        which otherwise caps the recorder at a few thousand messages per second.
        """
        if self.error:
            return
        conn = entry.conn
        clock = entry.clock
        try:
            if clock:
                self._sim_now = _clock_ns(data)
            self._record(conn, data)
        except BagWriteError as err:
            self._write_failed(err)
            return
        sub = entry.sub
        for _ in range(_BURST):
            try:
                with sub.handle:
                    info = sub.handle.take_message(sub.msg_type, True)
            except InvalidHandle:
                return
            if info is None:
                return
            try:
                if clock:
                    self._sim_now = _clock_ns(info[0])
                self._record(conn, info[0])
            except BagWriteError as err:
                self._write_failed(err)
                return

    def _on_clock(self, msg):
        self._sim_now = int(msg.clock.sec) * 1_000_000_000 + int(msg.clock.nanosec)

    def _now(self):
        """Return the log time [ns]: under sim time the last /clock (None before one), else now."""
        if self._use_sim_time:
            return self._sim_now
        return self.get_clock().now().nanoseconds

    def _record(self, conn, data):
        now = self._now()
        if now is None:
            self._pending.append((conn, data))
            return
        if now > self._last_log:  # the wall time over which the log time advances
            wall = time.monotonic()
            if self._wall_first is None:
                self._wall_first = wall
            self._wall_last = wall
            self._last_log = now
        if self._pending:
            self._write_pending(now)
        self._writer.write(conn, now, data)

    def _write_pending(self, stamp):
        pending, self._pending = self._pending, []
        self.get_logger().info(f'first clock at {stamp} ns: writing {len(pending)} messages '
                               'that arrived before it with that stamp')
        for conn, data in pending:
            self._writer.write(conn, stamp, data)

    def _flush_chunk(self):
        if not self._closed and not self.error:
            try:
                self._writer.flush_chunk()
            except BagWriteError as err:
                self._write_failed(err)

    def _write_failed(self, err):
        """Stop recording after a write error (disk full): main() closes what was written."""
        if not self.error:
            self.error = str(err)

    def _status(self):
        now = time.monotonic()
        count = self._writer.message_count
        t0, n0 = self._last_status
        rate = (count - n0) / max(now - t0, 1e-9)
        self._last_status = (now, count)
        waiting = ''
        if self._pending:
            waiting = f', {len(self._pending)} held waiting for /clock'
        elif self._now() is None:
            waiting = ', waiting for /clock'
        per_topic = ', '.join(f'{t} {n}' for t, n in self._writer.counts().items())
        self.get_logger().info(
            f'{count} msgs ({rate:.0f}/s), {self._writer.bytes_written / 1e6:.1f} MB, '
            f'{len(self._subscriptions_by_topic)} topics{waiting}: {per_topic}')

    def counts(self):
        """Return ``{topic: messages written}``."""
        return self._writer.counts()

    # -- shutdown -----------------------------------------------------------------------------

    def drain(self, executor, should_hurry=lambda: False, idle=0.25):
        """
        Take the messages still queued in the DDS readers before closing.

        Spins until nothing arrived for ``idle`` [s] or ``drain_timeout`` [s] passed.

        :param executor: the executor the node is in
        :param should_hurry: callable; True stops draining at once
        :param idle: quiet time that ends the drain [s]
        """
        deadline = time.monotonic() + self.cfg.drain_timeout
        last_count, last_change = self._writer.message_count, time.monotonic()
        while time.monotonic() < deadline and not should_hurry():
            try:
                executor.spin_once(timeout_sec=0.05)
            except ExternalShutdownException:
                break
            now = time.monotonic()
            count = self._writer.message_count + len(self._pending)
            if count != last_count:
                last_count, last_change = count, now
            elif now - last_change >= idle:
                break

    def close(self):
        """
        Stop recording, write the summary and ``metadata.yaml``.

        After a write error (:attr:`error`) it writes what it can and says in
        :attr:`close_problem` what it could not.
        """
        if self._closed:
            return
        self._closed = True
        for entry in self._subscriptions_by_topic.values():
            self.destroy_subscription(entry.sub)
        if self._pending and not self.error:
            stamp = self._now()
            if stamp is None:
                stamp = time.time_ns()
                self.get_logger().warn('no /clock arrived: held messages get the system time')
            try:
                self._write_pending(stamp)
            except BagWriteError as err:
                self._write_failed(err)
        wall = 0.0
        if self._wall_first is not None:
            wall = self._wall_last - self._wall_first
        self._writer.custom_data.update({
            'recorder': 'moto_sim_node.bag.recorder',
            'wall_time_s': f'{wall:.6f}',
            'recording_wall_time_s': f'{time.monotonic() - self._wall_open:.6f}',
            'use_sim_time': str(self._use_sim_time).lower(),
        })
        try:
            self._writer.close()
        except BagWriteError as err:
            self.close_problem = str(err)
        if not self.error:
            counts = self._writer.counts()
            self.get_logger().info(
                f'closed {self.cfg.output}: {sum(counts.values())} msgs on {len(counts)} topics')

    def failure_line(self):
        """Return the one line that reports a recording stopped by a write error."""
        counts = {t: n for t, n in self._writer.counts().items() if n}
        kept = (f'{self.cfg.output} keeps {sum(counts.values())} messages on {len(counts)} '
                'topic(s)')
        closed = self.close_problem or 'summary and metadata.yaml written'
        return f'recording stopped: {self.error}; {kept} ({closed})'


class _StopRequest:
    """SIGINT / SIGTERM flag: the first signal asks to stop, the second to hurry."""

    def __init__(self):
        self.count = 0

    def __call__(self, signum, frame):
        self.count += 1

    @property
    def stop(self):
        return self.count >= 1

    @property
    def hurry(self):
        return self.count >= 2


def _parse_cli(argv):
    parser = ArgumentParser(
        prog='bag_recorder', description='Record topics into a rosbag2 directory (MCAP).',
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog='parameters (--ros-args -p NAME:=VALUE or --params-file FILE; the options above '
               'set some of them):\n'
               + parameter_help(RECORDER_PARAMETERS + EVENT_LOOP_PARAMETERS))
    parser.add_argument('topics', nargs='*', help='topics to record (default: all)')
    parser.add_argument('-o', '--output', help='bag directory to create')
    parser.add_argument('-a', '--all', action='store_true', help='record all topics (default)')
    parser.add_argument('-x', '--exclude', nargs='+', metavar='TOPIC',
                        help='topics not to record')
    parser.add_argument('--use-sim-time', action='store_true', help='stamp with /clock')
    parser.add_argument('--chunk-size', type=int, metavar='BYTES', help='MCAP chunk size')
    parser.add_argument('--chunk-duration', type=float, metavar='S',
                        help='flush the open chunk at least this often')
    parser.add_argument('--compression', choices=('none', 'zstd'), help='chunk compression')
    parser.add_argument('--max-bag-size', type=int, metavar='BYTES', help='split size')
    parser.add_argument('--max-bag-duration', type=float, metavar='S', help='split duration')
    parser.add_argument('--status-period', type=float, metavar='S', help='status line period')
    parser.add_argument('--discovery-period', type=float, metavar='S', help='graph poll period')
    parser.add_argument('--recover', metavar='BAG',
                        help='rewrite the readable chunks of an unclosed bag into -o '
                             '(default BAG_recovered) and exit')
    return parser.parse_args(argv)


def _overrides(opts):
    overrides = []
    mapping = {
        'output': ('output', str), 'chunk_size': ('chunk_size', int),
        'chunk_duration': ('chunk_duration', float), 'compression': ('compression', str),
        'max_bag_size': ('max_bag_size', int), 'max_bag_duration': ('max_bag_duration', float),
        'status_period': ('status_period', float),
        'discovery_period': ('discovery_period', float),
    }
    for attr, (name, cast) in mapping.items():
        value = getattr(opts, attr)
        if value is not None:
            overrides.append(Parameter(name, value=cast(value)))
    if opts.topics:
        overrides.append(Parameter('topics', Parameter.Type.STRING_ARRAY, list(opts.topics)))
    if opts.exclude:
        overrides.append(Parameter('exclude_topics', Parameter.Type.STRING_ARRAY,
                                   list(opts.exclude)))
    if opts.use_sim_time:
        overrides.append(Parameter('use_sim_time', value=True))
    return overrides


def _recover(opts):
    try:
        dst, counts, problems = recover_bag(opts.recover, opts.output)
    except BagError as err:
        print(f'bag_recorder: error: {err}', file=sys.stderr)
        return 2
    for problem in problems:
        print(f'bag_recorder: {problem}', file=sys.stderr)
    print(f'recovered {sum(counts.values())} messages into {dst}: '
          + ', '.join(f'{t} {n}' for t, n in counts.items()))
    return 0


@quiet_broken_pipe
def main(args=None):
    """Record until SIGINT or SIGTERM, then close the bag; return the exit code."""
    own, ros_args = split_ros_args(sys.argv if args is None else args)
    opts = _parse_cli(own[1:])
    if opts.recover:
        return _recover(opts)
    problem = ros_init(ros_args, signal_handler_options=SignalHandlerOptions.NO)
    if problem:
        print(f'bag_recorder: error: {problem}', file=sys.stderr)
        return EXIT_BAD_INPUT
    stop = _StopRequest()
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    node = None
    executor = None
    code = 0
    try:
        node = BagRecorder(parameter_overrides=_overrides(opts))
        executor = make_loop(node)
        executor.min_interval = node.cfg.min_wake_interval   # EventLoop: fewer wake-ups
        while rclpy.ok() and not stop.stop and not node.error:
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (BagError, StartupError, ParameterException) as err:
        print(f'bag_recorder: error: {startup_message(err)}', file=sys.stderr)
        code = EXIT_BAD_INPUT
    finally:
        if node is not None:
            if executor is not None and rclpy.ok() and not node.error:
                node.drain(executor, lambda: stop.hurry)
            node.close()
            node.destroy_node()
            if node.error:      # a write error (disk full): one line, what was kept
                print(f'bag_recorder: error: {node.failure_line()}', file=sys.stderr)
                code = EXIT_WRITE_ERROR
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
