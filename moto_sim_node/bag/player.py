"""
Replay a rosbag2 directory (MCAP or sqlite3, read with rosbags), raw, with ``/clock``.

Usage::

    bag_player BAG [--rate R] [--topics T ...] [--remap FROM:=TO ...] [--loop]
               [--start-offset S] [--no-clock] [--lockstep] ...
    python -m moto_sim_node.bag.player BAG ...   (same thing)

docs/replay.md walks through recording, timed and lockstep replay and comparing runs.

Timed playback (the default, whatever the bag) republishes every selected message, still
serialized, at its recorded log time divided by ``rate`` (2.0 plays twice as fast), from
``start_offset`` [s] of bag time on, and over again with ``loop``. ``/clock`` carries the bag's
time, ``clock_rate`` times per wall second (0: once before every message); the bag's own
``/clock`` topic is then not replayed. Publishers use the recorded QoS: reliable unless every
recorded publisher was best effort, transient local when every one was; KEEP_ALL history, so
nothing is dropped. ROS-internal topics are not replayed unless ``topics`` names them: the
recorded nodes' ``/rosout`` and ``/parameter_events`` (a replay would show old log lines and
parameter changes as live ones) and hidden topics (a name part starting with ``_``). Everything
else is run data and is replayed, ``/diagnostics``, ``/tf`` and ``/robot_description``
included.

**Lockstep** (``--lockstep``): for regression of a controller against a recorded run. Only the
sensor topics (``lockstep_topics``) are replayed, as fast as the controller answers: the player
publishes every message of one sensor sample (the messages with one ``header.stamp``, gathered
across topics even where the recorder interleaved samples), then waits for the
``/moto/command`` whose ``header.stamp`` equals it, exactly as ``sim_node`` does in lockstep
mode. ``/clock`` is set to the sample's log time first. Each answer's CDR bytes are
compared with the command recorded for that stamp; the player logs how many are bit-identical,
writes the tally to ``lockstep_report`` (JSON) if set, and exits non-zero if any answer is
missing or differs. Samples whose command the bag lacks (a recorder that joined the run late)
are waited for briefly and not held against the controller.

Before it waits for anything, lockstep checks that the recorded commands can be reproduced
sample by sample (``lockstep_check``; a bag without recorded commands is only driven, never
checked). It refuses, with one line and exit status 2, a bag

- whose recorded ``/diagnostics`` say it was not a lockstep run: ``sim_node`` in a mode other
  than ``lockstep``, ``controller_node`` with ``sync: latest``, or ``driver_emulator``;
- or whose commands are not one per recorded sensor sample: a command whose sample the bag
  does not hold on every lockstep topic (the recording lost controller input: a realtime run
  or a recorder that started late), two commands for one sample, or a sample between the
  first and the last command that got none (the plant did not wait for the controller).

Exit status: 0 done; 1 lockstep answers missing or different; 2 bad input (bag, parameter, a
bag that cannot be replayed in lockstep).
"""

import argparse
from collections import Counter
from dataclasses import dataclass
import json
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
from rosbags.interfaces import QosDurability, QosReliability
from rosgraph_msgs.msg import Clock

from .errors import BagError
from .metadata import normalise_topic, qos_list
from .reader import iter_raw, open_reader
from .typesys import has_header, header_stamp_ns, import_msg_class, register_bag_types
from .typesys import typestore
from ..errors import StartupError
from ..runtime.cli import (ArgumentParser, EXIT_BAD_INPUT, parameter_help, quiet_broken_pipe,
                           split_ros_args)
from ..runtime.declare import declare_table
from ..runtime.event_loop import make_loop
from ..runtime.parameters import EVENT_LOOP_PARAMETERS, PLAYER_LOCKSTEP_TOPICS, PLAYER_PARAMETERS
from ..runtime.publish_guard import PublishGuard
from ..runtime.qos import CLOCK_QOS, COMMAND_QOS, DIAGNOSTICS_QOS, SENSOR_QOS
from ..runtime.start import refuse_undeclared, ros_init, startup_message

__all__ = ['BagPlayer', 'INTERNAL_TOPICS', 'is_internal', 'PlayerConfig', 'main',
           'publisher_qos']

#: Default sensor topics replayed in lockstep (the controller's inputs, docs/interface.md).
LOCKSTEP_TOPICS = PLAYER_LOCKSTEP_TOPICS
#: Samples held back while waiting for the late topics of an earlier one [samples].
REORDER_WINDOW = 1000
#: Longest wait for the answer to a sample whose command the bag lacks [s].
UNRECORDED_WAIT = 0.25
#: ROS-internal topics replayed only when ``topics`` names them (hidden topics neither).
INTERNAL_TOPICS = ('/rosout', '/parameter_events')
_DIAGNOSTICS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'


def is_internal(topic):
    """
    Return True for a topic the player replays only when named: ROS-internal, not run data.

    :param topic: absolute topic name
    """
    return topic in INTERNAL_TOPICS or topic_or_service_is_hidden(topic)


@dataclass
class _Sample:
    """One lockstep sensor sample: its stamp, its messages, and whether it needs an answer."""

    stamp: int
    messages: list
    triggered: bool


@dataclass(frozen=True)
class PlayerConfig:
    """Player settings, copied once from the node parameters."""

    bag: str                    #: bag directory or storage file
    rate: float                 #: playback speed factor [1]
    topics: tuple               #: topics to replay; empty for all
    exclude_topics: tuple       #: topics never replayed
    remap: tuple                #: ``(from, to)`` topic pairs
    loop: bool                  #: start over at the end
    start_offset: float         #: skip this much bag time at the start [s]
    publish_clock: bool         #: publish ``/clock`` from the bag's time
    clock_rate: float           #: ``/clock`` messages per wall second [Hz]; 0 per message
    start_delay: float          #: wait after creating the publishers [s]
    wait_for_subscribers: int   #: wait until every topic has this many subscribers
    wait_timeout: float         #: longest wait for subscribers or a controller [s]
    lockstep: bool              #: replay sample by sample, waiting for the answers
    lockstep_topics: tuple      #: sensor topics replayed in lockstep
    lockstep_trigger: str       #: the topic whose sample a command answers
    command_topic: str          #: the answer topic
    lockstep_timeout: float     #: longest wait for one answer [s]
    lockstep_report: str        #: JSON file for the lockstep tally; empty for none
    lockstep_check: bool        #: refuse a bag whose commands cannot be reproduced in lockstep


def publisher_qos(offered, depth=1):
    """
    Return the QoS to replay a topic recorded with the rosbags ``Qos`` list ``offered``.

    :param offered: the recorded publishers' QoS profiles
    :param depth: history depth for transient-local topics [messages]
    """
    if offered and all(q.reliability == QosReliability.BEST_EFFORT for q in offered):
        reliability = ReliabilityPolicy.BEST_EFFORT
    else:
        reliability = ReliabilityPolicy.RELIABLE
    if offered and all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered):
        depth = max([depth] + [q.depth for q in offered])
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return QoSProfile(history=SENSOR_QOS.history, depth=SENSOR_QOS.depth,
                      reliability=reliability, durability=DurabilityPolicy.VOLATILE)


def _parse_remap(rules):
    pairs = []
    for rule in rules:
        if ':=' not in rule:
            raise StartupError('remap', f'{rule!r} is not FROM:=TO')
        src, dst = rule.split(':=', 1)
        if not src.strip() or not dst.strip():
            raise StartupError('remap', f'{rule!r} is not FROM:=TO')
        pairs.append((normalise_topic(src), normalise_topic(dst)))
    return tuple(pairs)


class BagPlayer(Node):
    """Replay a bag raw, timed or in lockstep with a controller."""

    #: the parameters it declares (``declare_table``; ``--help`` lists them)
    PARAMETERS = PLAYER_PARAMETERS

    def __init__(self, **kwargs):
        """Declare parameters, open the bag, create the publishers; ``kwargs`` go to Node."""
        super().__init__('bag_player', **kwargs)
        v = declare_table(self, self.PARAMETERS)

        def topics(names):
            return tuple(normalise_topic(t) for t in names if t.strip())

        cfg = PlayerConfig(
            topics=topics(v['topics']), exclude_topics=topics(v['exclude_topics']),
            remap=_parse_remap(v['remap']),
            lockstep_topics=topics(v['lockstep_topics']) or LOCKSTEP_TOPICS,
            lockstep_trigger=normalise_topic(v['lockstep_trigger']),
            command_topic=normalise_topic(v['command_topic']),
            **{f: v[f] for f in ('bag', 'rate', 'loop', 'start_offset', 'publish_clock',
                                 'clock_rate', 'start_delay', 'wait_for_subscribers',
                                 'wait_timeout', 'lockstep', 'lockstep_timeout',
                                 'lockstep_report', 'lockstep_check')})
        refuse_undeclared(self)
        if not cfg.bag:
            raise StartupError('bag', 'no bag given')
        if cfg.lockstep and cfg.loop:
            raise StartupError('loop', 'lockstep replays a run once; loop is not allowed')
        self.cfg = cfg
        self.exit_code = 0
        self.published = {}
        self.lockstep_result = None
        self._stop = threading.Event()
        self._finished = threading.Event()
        self._thread = None
        self._answers = {}
        self._answer_cv = threading.Condition()
        self._recorded_commands = {}

        self._reader = open_reader(cfg.bag)
        try:
            self._setup()
        except BaseException:
            self._reader.close()
            raise

    def _setup(self):
        cfg = self.cfg
        unknown = register_bag_types(self._reader.connections)
        remap = dict(cfg.remap)
        self._pubs = {}
        self._connections = []
        self._stamped = set()
        for conn in self._reader.connections:
            if not self._selected(conn.topic):
                continue
            try:
                msg_class = import_msg_class(conn.msgtype)
            except (ImportError, ValueError) as err:
                reason = unknown.get(conn.msgtype, f'cannot import it: {err}')
                self.get_logger().warn(
                    f'not replaying {conn.topic}: unknown message type {conn.msgtype} ({reason})')
                continue
            key = (conn.topic, conn.msgtype)
            if key not in self._pubs:
                out = remap.get(conn.topic, conn.topic)
                self._pubs[key] = self.create_publisher(
                    msg_class, out, publisher_qos(qos_list(conn)))
                self.published[out] = 0
            self._connections.append(conn)
            if has_header(conn.msgtype):
                self._stamped.add(conn.id)
        if not self._connections:
            raise BagError(f'{cfg.bag}: none of its topics is selected for replay')
        self._guard = PublishGuard(self)
        self._diag_pub = self.create_publisher(DiagnosticArray, 'diagnostics', DIAGNOSTICS_QOS)
        self._clock_pub = None
        if cfg.publish_clock:
            self._clock_pub = self.create_publisher(Clock, '/clock', CLOCK_QOS)

        if cfg.lockstep:
            self._setup_lockstep()
        else:
            skipped = sorted({c.topic for c in self._reader.connections
                              if is_internal(c.topic) and not cfg.topics
                              and c.topic not in cfg.exclude_topics})
            if skipped:
                self.get_logger().info(
                    f"not replaying {', '.join(skipped)}: ROS-internal, not run data (name "
                    'them in --topics to replay them)')
        names = sorted({remap.get(c.topic, c.topic) for c in self._connections})
        self.get_logger().info(
            f"{'lockstep' if cfg.lockstep else f'x{cfg.rate:g}'} replay of {cfg.bag}: "
            f"{', '.join(names)}")

    def _selected(self, topic):
        cfg = self.cfg
        if topic in cfg.exclude_topics:
            return False
        if cfg.publish_clock and topic == '/clock':
            return False
        if cfg.lockstep:
            return topic in (cfg.topics or cfg.lockstep_topics) and topic != cfg.command_topic
        if cfg.topics:
            return topic in cfg.topics
        return not is_internal(topic)

    # -- lockstep -----------------------------------------------------------------------------

    def _setup_lockstep(self):
        cfg = self.cfg
        if cfg.lockstep_trigger not in {c.topic for c in self._connections}:
            raise BagError(
                f'{cfg.bag}: the lockstep trigger topic {cfg.lockstep_trigger} is not in the '
                'bag (or not selected)')
        commands = [c for c in self._reader.connections if c.topic == cfg.command_topic]
        stamps = []
        if commands:
            for _, _, data in iter_raw(self._reader, commands):
                stamp = header_stamp_ns(data)
                if stamp is not None:
                    stamps.append(stamp)
                    self._recorded_commands.setdefault(stamp, bytes(data))
        if stamps and cfg.lockstep_check:
            problem = self._declared_not_lockstep() or self._not_one_per_sample(stamps)
            if problem:
                raise BagError(f'{cfg.bag} cannot be replayed in lockstep: {problem}; replay '
                               'it timed (without --lockstep)')
            self.get_logger().info(
                f'lockstep: {len(stamps)} recorded {cfg.command_topic}, one per recorded '
                'sensor sample')
        cmd_type = commands[0].msgtype if commands else 'sensor_msgs/msg/JointState'
        self._command_sub = self.create_subscription(
            import_msg_class(cmd_type), cfg.command_topic, self._on_answer, COMMAND_QOS,
            raw=True)

    def _declared_not_lockstep(self):
        """
        Return why the recorded ``/diagnostics`` say the run was not in lockstep, or ''.

        ``sim_node: plant`` carries the sim's ``mode``, ``controller_node: control`` its
        ``sync``; ``driver_emulator`` (the hardware's stand-in) runs on the wall clock.
        """
        conns = [c for c in self._reader.connections
                 if c.msgtype == _DIAGNOSTICS_TYPE and c.topic.rsplit('/', 1)[-1] == 'diagnostics']
        store = typestore()
        seen = set()
        for _, _, data in iter_raw(self._reader, conns):
            try:
                msg = store.deserialize_cdr(bytes(data), _DIAGNOSTICS_TYPE)
            except Exception:  # noqa: B902 - an undecodable status declares nothing
                continue
            for status in msg.status:
                node = status.name.partition(':')[0].strip().rsplit('/', 1)[-1]
                values = {kv.key: kv.value for kv in status.values}
                if node == 'driver_emulator':
                    return 'it was recorded from driver_emulator (wall clock, sensors not ' \
                           'in sample sets)'
                if node == 'sim_node' and 'mode' in values:
                    if values['mode'] != 'lockstep':
                        return (f"sim_node ran in mode {values['mode']} (its recorded "
                                '/diagnostics say so), not waiting for the controller')
                    seen.add(node)
                if node == 'controller_node' and 'sync' in values:
                    if values['sync'] == 'latest':
                        return ('controller_node ran with sync latest (its recorded '
                                '/diagnostics say so): it stepped on its timer, not on each '
                                'sensor sample')
                    seen.add(node)
            if seen >= {'sim_node', 'controller_node'}:
                break
        return ''

    def _not_one_per_sample(self, commands):
        """
        Return how the recorded commands are not one per recorded sensor sample, or ''.

        In a lockstep run recorded losslessly, every command answers a sample the bag holds
        on every lockstep topic, no sample is answered twice, and the plant waited for each
        answer: no sample between the first and the last command went unanswered.

        :param commands: ``header.stamp`` [ns] of every recorded command, in bag order
        """
        cfg = self.cfg
        sensors = [c for c in self._connections if c.id in self._stamped]
        expected = {c.topic for c in sensors}
        topics = {}
        for conn, _, data in iter_raw(self._reader, sensors):
            stamp = header_stamp_ns(data)
            if stamp is not None:
                topics.setdefault(stamp, set()).add(conn.topic)
        complete = {s for s, got in topics.items() if got >= expected}
        counts = Counter(commands)
        no_clock = not any(c.topic == '/clock' and c.msgcount for c in self._reader.connections)
        hint = (' (the bag has no /clock: a wall-clock run, hardware or driver_emulator)'
                if no_clock else '')
        lacking = sorted(s for s in counts if s not in complete)
        if lacking:
            return (f'{len(lacking)} of {len(counts)} recorded {cfg.command_topic} answer '
                    'sensor samples the bag does not hold on every one of '
                    f"{', '.join(sorted(expected))} (first stamped {lacking[0] * 1e-9:.3f} s): "
                    f'the recording lost controller input, as a realtime run does{hint}')
        twice = sorted(s for s, n in counts.items() if n > 1)
        if twice:
            return (f'{len(twice)} sensor samples were answered more than once (first stamped '
                    f'{twice[0] * 1e-9:.3f} s): a second controller, or one stepping on a '
                    f'timer{hint}')
        first, last = min(counts), max(counts)
        skipped = sorted(s for s in complete if first < s < last and s not in counts)
        if skipped:
            return (f'{len(skipped)} sensor samples between the first and the last recorded '
                    f'command got none (first stamped {skipped[0] * 1e-9:.3f} s): the plant did '
                    f'not wait for the controller, as in a realtime run{hint}')
        return ''

    def _on_answer(self, data):
        stamp = header_stamp_ns(data)
        if stamp is None:
            return
        with self._answer_cv:
            self._answers.setdefault(stamp, bytes(data))
            self._answer_cv.notify_all()

    def _await_answer(self, stamp, tally):
        """
        Wait for the command answering the sample ``stamp`` and compare it with the recorded one.

        A sample for which the bag holds commands of other samples but none of its own (the
        recorder joined late or left early) is waited for :data:`UNRECORDED_WAIT` [s] at most,
        and no answer to it is not a failure.
        """
        recorded = self._recorded_commands.get(stamp)
        expected = recorded is not None or not self._recorded_commands
        timeout = self.cfg.lockstep_timeout if expected else min(self.cfg.lockstep_timeout,
                                                                 UNRECORDED_WAIT)
        deadline = time.monotonic() + timeout
        with self._answer_cv:
            while stamp not in self._answers and not self._stop.is_set():
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    break
                self._answer_cv.wait(min(remaining, 0.1))
            answer = self._answers.pop(stamp, None)
            for old in [s for s in self._answers if s < stamp]:
                del self._answers[old]  # late answers to earlier samples
        tally['samples'] += 1
        if answer is None:
            if not expected:
                tally['unanswered_unrecorded'] += 1
                return
            tally['missing'] += 1
            if tally['missing'] <= 5:
                self.get_logger().error(
                    f'lockstep: no {self.cfg.command_topic} answered the sample stamped '
                    f'{stamp} ns within {timeout:g} s')
            return
        tally['answered'] += 1
        if recorded is None:
            tally['not_recorded'] += 1
        elif recorded == answer:
            tally['identical'] += 1
        else:
            tally['different'] += 1
            if tally['first_difference_stamp_ns'] is None:
                tally['first_difference_stamp_ns'] = stamp

    def _wait_for_controller(self):
        cfg = self.cfg
        trigger = next(pub for key, pub in self._pubs.items()
                       if key[0] == cfg.lockstep_trigger)
        deadline = time.monotonic() + cfg.wait_timeout
        while not self._stop.is_set():
            if (trigger.get_subscription_count() >= 1
                    and self._command_sub.get_publisher_count() >= 1):
                return True
            if time.monotonic() > deadline:
                return False
            self._stop.wait(0.01)
        return False

    def _sample_groups(self, messages, tally):
        """
        Yield the sensor samples of a bag in stamp order, each one :class:`_Sample`.

        A recorder takes each topic from its own reader, so a run's messages are in the bag in
        receipt order, which can interleave samples across topics (``/imu/data`` of sample
        k+1 before ``/joint_states`` of sample k). The messages are therefore grouped by
        ``header.stamp``; a sample is released once it holds every lockstep topic, or once
        :data:`REORDER_WINDOW` later samples are waiting (topics at different rates). A message
        whose sample was already released (a republished sample) is skipped and counted.

        :param messages: ``(connection, log_ns, raw)`` in log-time order
        :param tally: lockstep tally; ``late_skipped`` is counted in it
        """
        expected = {c.topic for c in self._connections if c.id in self._stamped}
        pending = {}
        released = None
        for conn, t, data in messages:
            stamp = header_stamp_ns(data) if conn.id in self._stamped else None
            if stamp is None:
                if pending:
                    pending[max(pending)].messages.append((conn, t, data))
                else:
                    yield _Sample(released, [(conn, t, data)], False)
                continue
            if released is not None and stamp <= released:
                tally['late_skipped'] += 1
                continue
            sample = pending.setdefault(stamp, _Sample(stamp, [], False))
            sample.messages.append((conn, t, data))
            sample.triggered |= conn.topic == self.cfg.lockstep_trigger
            while pending:
                first = min(pending)
                topics = {c.topic for c, _, _ in pending[first].messages}
                if not (topics >= expected or len(pending) > REORDER_WINDOW):
                    break
                released = first
                yield pending.pop(first)
        for stamp in sorted(pending):
            yield pending[stamp]

    def _play_lockstep(self):
        cfg = self.cfg
        if not self._wait_for_controller():
            if not self._stop.is_set():
                raise BagError(
                    f'lockstep: no controller found within {cfg.wait_timeout:g} s (nothing '
                    f'subscribes {cfg.lockstep_trigger} and publishes {cfg.command_topic})')
            return
        self._stop.wait(cfg.start_delay)
        tally = {'samples': 0, 'answered': 0, 'missing': 0, 'identical': 0, 'different': 0,
                 'not_recorded': 0, 'unanswered_unrecorded': 0, 'late_skipped': 0,
                 'first_difference_stamp_ns': None,
                 'recorded_commands': len(self._recorded_commands)}
        self._last_clock = -1
        start = self._reader.start_time + int(round(cfg.start_offset * 1e9))
        wall0 = time.monotonic()
        for group in self._sample_groups(iter_raw(self._reader, self._connections,
                                                  start=start), tally):
            if self._stop.is_set():
                break
            log = max(t for _, t, _ in group.messages)
            if self._clock_pub is not None and log > self._last_clock:
                self._publish_clock(log)
                self._last_clock = log
            for conn, _, data in group.messages:
                self._publish(conn, data)
            if group.triggered:
                self._await_answer(group.stamp, tally)
        wall = time.monotonic() - wall0
        tally['wall_time_s'] = wall
        tally['samples_per_s'] = tally['samples'] / wall if wall > 0 else 0.0
        self.lockstep_result = tally
        ok = tally['missing'] == 0 and tally['different'] == 0
        if tally['recorded_commands'] == 0:
            summary = 'no recorded commands to compare with'
        else:
            summary = (f"{tally['identical']} bit-identical to the recorded "
                       f"{cfg.command_topic}, {tally['different']} differ; "
                       f"{tally['not_recorded'] + tally['unanswered_unrecorded']} samples "
                       'without a recorded command')
        log = self.get_logger().info if ok else self.get_logger().error
        log(f"lockstep: {tally['samples']} samples, {tally['answered']} answered, "
            f"{tally['missing']} missing; {summary} ({tally['samples_per_s']:.0f} samples/s)")
        if cfg.lockstep_report:
            with open(cfg.lockstep_report, 'w', encoding='utf-8') as f:
                json.dump(tally, f, indent=2)
        if not ok:
            self.exit_code = 1

    # -- timed playback -----------------------------------------------------------------------

    def _publish(self, conn, data):
        pub = self._pubs[(conn.topic, conn.msgtype)]
        if self._guard.publish(pub, bytes(data)):
            self.published[pub.topic_name] = self.published.get(pub.topic_name, 0) + 1
        else:
            self._report()

    def _report(self):
        """Report failed publications (a reader that does not take) in diagnostics."""
        self._guard.report(self._diag_pub, 'bag_player: publish', time.monotonic_ns(),
                           1_000_000_000)

    def _publish_clock(self, t):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(t), 1_000_000_000)
        if not self._guard.publish(self._clock_pub, msg):
            self._report()

    def _sleep_until(self, wall):
        delay = wall - time.monotonic()
        if delay > 0.0:
            self._stop.wait(delay)

    def _play_timed(self):
        cfg = self.cfg
        start = self._reader.start_time + int(round(cfg.start_offset * 1e9))
        step = int(cfg.rate / cfg.clock_rate * 1e9) if cfg.clock_rate > 0 else 0
        wall0 = time.monotonic()
        next_clock = start
        scale = 1.0 / (cfg.rate * 1e9)
        for conn, t, data in iter_raw(self._reader, self._connections, start=start):
            if self._stop.is_set():
                return
            if self._clock_pub is not None:
                if step:
                    while next_clock <= t and not self._stop.is_set():
                        self._sleep_until(wall0 + (next_clock - start) * scale)
                        self._publish_clock(next_clock)
                        next_clock += step
                else:
                    self._sleep_until(wall0 + (t - start) * scale)
                    self._publish_clock(t)
            self._sleep_until(wall0 + (t - start) * scale)
            if self._stop.is_set():
                return
            self._publish(conn, data)

    def _wait_for_subscribers(self):
        cfg = self.cfg
        if cfg.wait_for_subscribers <= 0:
            return
        deadline = time.monotonic() + cfg.wait_timeout
        while not self._stop.is_set():
            short = [p.topic_name for p in self._pubs.values()
                     if p.get_subscription_count() < cfg.wait_for_subscribers]
            if not short:
                return
            if time.monotonic() > deadline:
                self.get_logger().warn(
                    f'playing although {", ".join(short)} have fewer than '
                    f'{cfg.wait_for_subscribers} subscribers after {cfg.wait_timeout:g} s')
                return
            self._stop.wait(0.01)

    # -- life cycle ---------------------------------------------------------------------------

    def _run(self):
        try:
            if self.cfg.lockstep:
                self._play_lockstep()
            else:
                self._wait_for_subscribers()
                self._stop.wait(self.cfg.start_delay)
                while not self._stop.is_set():
                    self._play_timed()
                    if not self.cfg.loop:
                        break
            for pub in self._pubs.values():
                if self._stop.is_set():
                    break
                pub.wait_for_all_acked(Duration(seconds=2.0))
        except BagError as err:
            self.get_logger().error(str(err))
            self.exit_code = 2
        except Exception as err:  # noqa: B902 - reported, then the node ends
            self.get_logger().error(f'playback failed: {type(err).__name__}: {err}')
            self.exit_code = 2
        finally:
            self._finished.set()

    def start(self):
        """Start playback in a background thread (the node's executor keeps spinning)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name='bag_player', daemon=True)
            self._thread.start()

    @property
    def finished(self):
        """Return True once playback has ended."""
        return self._finished.is_set()

    def wait(self, timeout=None):
        """
        Wait until playback has ended.

        :param timeout: longest wait [s]; None forever
        :returns: True if it ended
        """
        return self._finished.wait(timeout)

    def stop(self):
        """Stop playback and close the bag."""
        self._stop.set()
        with self._answer_cv:
            self._answer_cv.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self._reader.close()


def _parse_cli(argv):
    parser = ArgumentParser(
        prog='bag_player', description='Replay a rosbag2 bag.',
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog='parameters (--ros-args -p NAME:=VALUE or --params-file FILE; the options above '
               'set some of them):\n'
               + parameter_help(PLAYER_PARAMETERS + EVENT_LOOP_PARAMETERS))
    parser.add_argument('bag', nargs='?', help='bag directory, or .mcap / .db3 file')
    parser.add_argument('-r', '--rate', type=float, help='playback speed factor')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC', help='topics to replay')
    parser.add_argument('-x', '--exclude', nargs='+', metavar='TOPIC', help='topics to skip')
    parser.add_argument('--remap', nargs='+', metavar='FROM:=TO', help='topic remappings')
    parser.add_argument('-l', '--loop', action='store_true', help='start over at the end')
    parser.add_argument('--start-offset', type=float, metavar='S', help='skip bag time')
    parser.add_argument('--no-clock', action='store_true', help='do not publish /clock')
    parser.add_argument('--clock-rate', type=float, metavar='HZ', help='/clock rate')
    parser.add_argument('--start-delay', type=float, metavar='S', help='wait before playing')
    parser.add_argument('--wait-for-subscribers', type=int, metavar='N',
                        help='wait until every topic has N subscribers')
    parser.add_argument('--lockstep', action='store_true',
                        help='replay sensor samples one by one, waiting for each command')
    parser.add_argument('--lockstep-report', metavar='JSON', help='write the lockstep tally')
    parser.add_argument('--lockstep-timeout', type=float, metavar='S',
                        help='longest wait for one answer')
    parser.add_argument('--no-lockstep-check', action='store_true',
                        help='replay in lockstep even a bag whose commands were not recorded '
                             'one per sensor sample (a realtime or hardware run)')
    return parser.parse_args(argv)


def _overrides(opts):
    overrides = []
    scalars = {'bag': str, 'rate': float, 'start_offset': float, 'clock_rate': float,
               'start_delay': float, 'wait_for_subscribers': int, 'lockstep_report': str,
               'lockstep_timeout': float}
    for name, cast in scalars.items():
        value = getattr(opts, name)
        if value is not None:
            overrides.append(Parameter(name, value=cast(value)))
    arrays = {'topics': opts.topics, 'exclude_topics': opts.exclude, 'remap': opts.remap}
    for name, value in arrays.items():
        if value:
            overrides.append(Parameter(name, Parameter.Type.STRING_ARRAY, list(value)))
    if opts.loop:
        overrides.append(Parameter('loop', value=True))
    if opts.no_clock:
        overrides.append(Parameter('publish_clock', value=False))
    if opts.lockstep:
        overrides.append(Parameter('lockstep', value=True))
    if opts.no_lockstep_check:
        overrides.append(Parameter('lockstep_check', value=False))
    return overrides


@quiet_broken_pipe
def main(args=None):
    """Replay a bag until it ends (or forever with loop); return the exit code."""
    own, ros_args = split_ros_args(sys.argv if args is None else args)
    opts = _parse_cli(own[1:])
    problem = ros_init(ros_args)
    if problem:
        print(f'bag_player: error: {problem}', file=sys.stderr)
        return EXIT_BAD_INPUT
    node = None
    executor = None
    code = 0
    try:
        node = BagPlayer(parameter_overrides=_overrides(opts))
        executor = make_loop(node)
        node.start()
        while rclpy.ok() and not node.finished:
            executor.spin_once(timeout_sec=0.1)
        code = node.exit_code
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (BagError, StartupError, ParameterException) as err:
        print(f'bag_player: error: {startup_message(err)}', file=sys.stderr)
        code = EXIT_BAD_INPUT
    finally:
        try:
            if executor is not None:
                executor.shutdown()
            if node is not None:
                node.stop()
                node.destroy_node()
            rclpy.try_shutdown()
        except KeyboardInterrupt:   # a second Ctrl-C during the clean-up: leave at once
            pass
    return code


if __name__ == '__main__':
    sys.exit(main())
