"""
Liveness both ways between the plant and the controller.

The bookkeeping behind small hooks in :mod:`moto_sim_node.controller_node` and
:mod:`moto_sim_node.sim_node`; everything here is plain Python except the graph queries,
which take the node as an argument. docs/controller_node.md and docs/sim_node.md ("Faults")
have the tables; test/test_faults.py (cases 2, 3 and 9) exercises them over DDS.

Controller side (:class:`PlantStreams`):

- **A silent plant on any clock**: the node-clock stale check cannot fire when the plant is
  also the clock (``use_sim_time`` with a dead sim: the node clock stands still).
  :meth:`PlantStreams.silent_for` measures the silence on the *steady* clock (a wall-clock
  watchdog timer of the node), so a dead sim is seen after ``plant_timeout`` wall seconds.
- **A new epoch**: a sample stamped more than :data:`EPOCH_JUMP` before the newest one of its
  topic means the plant's time jumped back (a restarted sim, a bag looped): the controller
  forgets its answered stamps and restarts, instead of ignoring every sample until the new
  time passes the old one.
- **Two plants' streams**: samples of one topic from two live publishers. rclpy's
  ``MessageInfo`` gives each sample's ``publication_sequence_number``, which grows by one per
  sample of one writer; two writers interleave, so it goes back again and again. More than
  :data:`MIX_REGRESSIONS` regressions within :data:`MIX_WINDOW` wall seconds while the graph
  lists two or more publishers is two plants, and stays so while the graph lists two. One
  regression is a restarted plant (its new writer starts at 1; a killed one stays listed in
  the graph until its lease ends). Two lockstep plants whose times differ interleave slowly:
  each waits for the answer to its own stamp, so the controller sees the plant time jump back
  again and again, a sample every re-publish timeout. :data:`MIX_EPOCHS` epochs of one topic
  within :data:`MIX_EPOCH_WINDOW` while the graph lists two publishers is two plants as well
  (a restarted plant makes one).

Plant side:

- :func:`command_age_problem`: a realtime command is applied only while its stamp (the
  sample it answers) is neither in the future, nor negative, nor older than
  ``command_max_age``.
- :func:`extra_publishers`: more publishers on the sim's own outputs (``/clock``, the sensor
  topics) than itself, or more than one on the command topic.
"""

import collections

__all__ = ['command_age_problem', 'EPOCH_JUMP', 'extra_publishers', 'MIX_EPOCH_WINDOW',
           'MIX_EPOCHS', 'MIX_REGRESSIONS', 'MIX_WINDOW', 'PlantStreams']

_NS = 1_000_000_000
#: a sample this much older than the newest of its topic starts a new epoch [s]
EPOCH_JUMP = 0.5
#: sequence-number regressions in :data:`MIX_WINDOW` that mean two live writers [1]
MIX_REGRESSIONS = 3
#: the window of the regression count [s wall]
MIX_WINDOW = 1.0
#: new epochs of one topic in :data:`MIX_EPOCH_WINDOW` that mean two live writers [1]
MIX_EPOCHS = 2
#: the window of the epoch count [s wall] (longer than two re-publish timeouts of a sim)
MIX_EPOCH_WINDOW = 10.0


class PlantStreams:
    """Wall-clock silence, epochs and interleaved writers of the plant's sample topics."""

    def __init__(self, topics, plant_timeout: float):
        """
        Track the topics (resolved names, for the messages).

        :param topics: the sample topics, in the node's index order
        :param plant_timeout: wall time without any sample that makes the plant silent [s]
        """
        self.topics = tuple(topics)
        self.plant_timeout = float(plant_timeout)
        n = len(self.topics)
        self.last_wall_ns = None                    # steady time of the last sample, any topic
        self.newest = [None] * n                    # newest stamp of each topic [ns]
        self.last_seq = [None] * n                  # last publication sequence number
        self.regressions = [collections.deque() for _ in range(n)]   # steady times [ns]
        self.jumps = [collections.deque() for _ in range(n)]         # epochs: steady [ns]
        self.epochs = 0
        self.silent = False                         # the watchdog has reported a silence
        self.mixed_topics = set()                   # topics found mixed, still 2 writers

    def sample(self, i: int, stamp_ns: int, wall_ns: int, info=None) -> float:
        """
        Record a sample of topic ``i``; return how far its time jumped back [s] (0: none).

        :param i: topic index
        :param stamp_ns: the sample's header stamp [ns]
        :param wall_ns: steady-clock time of its arrival [ns]
        :param info: rclpy's message info (a mapping with ``publication_sequence_number``),
            or None
        """
        self.last_wall_ns = wall_ns
        seq = None if info is None else info.get('publication_sequence_number')
        if seq is not None:
            last = self.last_seq[i]
            if last is not None and seq <= last:
                self.regressions[i].append(wall_ns)
            self.last_seq[i] = seq
        newest = self.newest[i]
        if newest is not None and stamp_ns < newest - EPOCH_JUMP * _NS:
            self.newest = [None] * len(self.topics)
            self.newest[i] = stamp_ns
            self.epochs += 1
            self.jumps[i].append(wall_ns)
            return (newest - stamp_ns) * 1e-9
        if newest is None or stamp_ns > newest:
            self.newest[i] = stamp_ns
        return 0.0

    def silent_for(self, wall_ns: int) -> float:
        """Return the wall time since the last sample if over ``plant_timeout`` [s], else 0."""
        if self.last_wall_ns is None:
            return 0.0
        gap = (wall_ns - self.last_wall_ns) * 1e-9
        return gap if gap > self.plant_timeout else 0.0

    def mixed(self, wall_ns: int, count_publishers) -> list:
        """
        Return ``[(topic, publishers)]`` of the topics whose samples come from two writers.

        :param wall_ns: steady-clock time now [ns]
        :param count_publishers: ``topic -> number of publishers`` (the node's graph query)
        """
        out = []
        for topic, reg, jumps in zip(self.topics, self.regressions, self.jumps):
            while reg and reg[0] < wall_ns - MIX_WINDOW * _NS:
                reg.popleft()
            while jumps and jumps[0] < wall_ns - MIX_EPOCH_WINDOW * _NS:
                jumps.popleft()
            if len(reg) >= MIX_REGRESSIONS or len(jumps) >= MIX_EPOCHS \
                    or topic in self.mixed_topics:
                n = count_publishers(topic)
                if n >= 2:
                    out.append((topic, n))
        # latched: once two writers interleaved, the topic stays refused while the graph lists
        # two publishers (one of two lockstep plants may pause, and its stream with it)
        self.mixed_topics = {topic for topic, _ in out}
        return out


def command_age_problem(sec: int, nanosec: int, now_ns: int, period_ns: int,
                        max_age_ns: int) -> str:
    """
    Return why a realtime command stamped ``sec.nanosec`` is not applied now ('' if it is).

    The stamp is that of the sample the command answers (the interface contract): it can be
    at most one period ahead of the sim's time (the sample just published) and at most
    ``max_age_ns`` behind it.

    :param sec: header stamp seconds
    :param nanosec: header stamp nanoseconds
    :param now_ns: the sim's time [ns]
    :param period_ns: the sample period [ns]
    :param max_age_ns: the oldest stamp applied, behind ``now_ns`` [ns]
    """
    if sec < 0 or nanosec < 0:
        return f'negative stamp {sec}.{nanosec:09d} s'
    stamp = sec * _NS + nanosec
    if stamp > now_ns + period_ns:
        return (f'stamp {stamp * 1e-9:.9f} s from the future (sim time {now_ns * 1e-9:.9f} s, '
                f'{(stamp - now_ns) * 1e-9:.3g} s ahead)')
    if stamp < now_ns - max_age_ns:
        return (f'late: stamp {stamp * 1e-9:.9f} s is {(now_ns - stamp) * 1e-9:.3g} s behind '
                f'the sim time (command_max_age {max_age_ns * 1e-9:g} s)')
    return ''


def extra_publishers(node, own_topics, command_topic: str) -> list:
    """
    Return ``[(topic, publishers, what)]``: publishers on the sim's topics besides itself.

    :param node: the sim node (for ``count_publishers``)
    :param own_topics: topics the node publishes once each (``/clock``, the sensors)
    :param command_topic: the command topic (one controller expected)
    """
    out = []
    for topic in own_topics:
        n = node.count_publishers(topic)
        if n > 1:
            out.append((topic, n, 'another plant, sim_node or bag player on this domain'))
    n = node.count_publishers(command_topic)
    if n > 1:
        out.append((command_topic, n, 'two controllers'))
    return out
