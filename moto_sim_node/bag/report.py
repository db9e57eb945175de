"""
Turn a bag into PNG plots and ``summary.json``, and print the summary.

Usage::

    bag_report BAG [--out DIR] [--report-dir DIR] [--summary FILE] [--wall-time S] [--no-plots]
               [--namespace NS]
    python -m moto_sim_node.bag.report BAG ...   (same thing)

Layout (docs/interface.md): for a run directory ``DIR`` holding ``bag/``, the plots go to
``DIR/report/*.png`` and the summary to ``DIR/summary.json``. ``DIR`` is the bag's parent
directory unless ``--out`` names another one. No rclpy is needed: the bag is read with
rosbags, the messages decoded with its Jazzy type store (plus the definitions embedded in the
bag); the per-step topics with :mod:`moto_sim_node.bag.cdr`'s readers, which read the same
fields with the same checks several times faster. The bag is read once; on a machine of two
cores or more a forked process draws half of the plots meanwhile.

Topics read, each optional ("plot what exists"):

==============================  ==============================  ==============================
topic                           type                            used for
==============================  ==============================  ==============================
``/ground_truth/odom``          nav_msgs/Odometry               true path, roll, speed
``/ground_truth/state``         sensor_msgs/JointState          steer, slips, loads, fallen
                                (names ``"<state> [<unit>]"``)
``/odom``                       nav_msgs/Odometry               path and speed without truth
``/imu/data``                   sensor_msgs/Imu                 roll without truth
``/joint_states``               sensor_msgs/JointState          steer without truth
``/moto/command``               sensor_msgs/JointState          command history
``/moto/reference_path``        nav_msgs/Path                   reference polyline
``/moto/reference*``            PointStamped / PoseStamped /    the current reference point
                                Odometry                        (along-track error)
``/moto/controller_state``      sensor_msgs/JointState          controller quantities:
                                (names ``"<q> [<unit>]"``)      ``tau_dot``, ``phi_e`` (roll
                                                                equilibrium), references
``/diagnostics``                diagnostic_msgs/DiagnosticArray fall events; the same
                                                                quantities as keys when the
                                                                controller state is absent
==============================  ==============================  ==============================

The names are those of a bike in the root namespace. A bike run under a namespace
(``-r __ns:=/bike1``) has ``/bike1/odom`` and so on (``/clock`` stays global): ``--namespace
/bike1`` reads those; without it the namespace is found from the bag (the root one if it has
plant topics, else the one namespace that has them; a bag of several bikes needs
``--namespace``).

Time axes are ``header.stamp`` (sim time in a simulated run), relative to the first sample.

Errors are measured against the true path (``/ground_truth/odom``); a bag without ground truth
(a hardware run) uses ``/odom`` and says so in ``path_source``. The cross-track error is the
distance from the position to the reference polyline (signed in the plot: positive left of
the path's direction). The along-track error is the arc length of the current reference
point minus that of the bike's projection onto the path (positive: the bike lags); it needs
a reference-point topic.

``summary.json`` (null where the bag does not allow it):

- ``cross_track_error_max_m``, ``cross_track_error_rms_m``: over samples at least
  ``error_window_start_s`` (5 s) after the first; ``path_source``: ``ground_truth``,
  ``odom`` or null.
- ``along_track_error_max_m``, ``along_track_error_rms_m``: same window (wrapped to half the
  length on a closed path). On a self-crossing path (the figure-eights) the nearest-point
  projection can jump branch at the crossing, so these can be meaningless there; use the
  position error.
- ``position_error_max_m``, ``position_error_rms_m``: distance from the bike to the reference
  point at the same time (the tracking error of Yi and Zhang, Figs. 7b and 10b); same window. In
  path following the reference point is the path at tau, so this includes the pacing.
- ``fell`` (bool), ``fall_time_s``, ``fell_source``: from the ground-truth ``fallen [1]`` flag,
  else an ERROR diagnostic that reports a fall, else ``|roll|`` beyond 70 deg (the plant's
  roll limit).
- ``max_abs_roll_rad``, ``max_abs_steer_rad``.
- ``max_abs_slip_ratio_front``, ``max_abs_slip_ratio_rear``, ``max_abs_slip_angle_front_rad``,
  ``max_abs_slip_angle_rear_rad``.
- ``sim_time_s``: stamped time covered; ``wall_time_s``: ``--wall-time``, else the recorder's
  ``custom_data.wall_time_s``; ``real_time_factor`` (their ratio; ``demo`` replaces it by the
  running part's and adds ``startup_wall_time_s``, ``run_wall_time_s``,
  ``real_time_factor_with_startup`` and ``cpu_ms_per_step``).
- ``deadlines``: per node (``sim_node``, ``controller_node``), the run's step latency (or
  realtime pacing lateness) from its last ``<node>: deadline`` diagnostic: ``steps``,
  ``median_ms``, ``p99_ms``, ``max_ms``, ``overruns`` past ``budget_ms``, ``max_behind_ms``,
  ``behind_limit_ms``, ``last_level`` (:mod:`moto_sim_node.runtime.deadlines`).
- ``message_counts`` per topic, ``plots`` written, ``warnings``.

Exit status: 0 done; 2 bad input (missing bag, corrupt or truncated file, a topic of an
unknown or unexpected message type, nothing to report, no plant data: none of the truth or
sensor topics has a message, e.g. a bag of ``/clock`` only), with one line naming the
problem; 130 Ctrl-C.
"""

from dataclasses import dataclass, field
import json
import math
import os
from pathlib import Path
import signal
import struct
import sys

from moto_control.offline import ERROR_WINDOW_START, finite_max_abs as _finite_max_abs
from moto_control.offline import polyline_errors, rms as _rms
from moto_dynamics import frames
import numpy as np

from .cdr import make_reader
from .errors import BagError
from .reader import iter_raw, open_reader
from .typesys import register_bag_types, typestore
from ..runtime.cli import ArgumentParser, EXIT_INTERRUPTED, quiet_broken_pipe

__all__ = ['BagData', 'controller_series', 'ERROR_WINDOW_START', 'FALL_ROLL', 'find_namespace',
           'in_namespace', 'load_bag', 'main', 'make_report', 'polyline_errors', 'summarise']

#: ``|roll|`` taken as a fall when no ground truth or diagnostic says so (70 deg) [rad].
FALL_ROLL = math.radians(70.0)

#: Topics read, and the type each must have.
TOPICS = {
    'gt_odom': ('/ground_truth/odom', 'nav_msgs/msg/Odometry'),
    'gt_state': ('/ground_truth/state', 'sensor_msgs/msg/JointState'),
    'odom': ('/odom', 'nav_msgs/msg/Odometry'),
    'imu': ('/imu/data', 'sensor_msgs/msg/Imu'),
    'joints': ('/joint_states', 'sensor_msgs/msg/JointState'),
    'command': ('/moto/command', 'sensor_msgs/msg/JointState'),
    'path': ('/moto/reference_path', 'nav_msgs/msg/Path'),
    'diagnostics': ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray'),
    'clock': ('/clock', 'rosgraph_msgs/msg/Clock'),
    'controller_state': ('/moto/controller_state', 'sensor_msgs/msg/JointState'),
}
#: Series that describe the bike (truth or sensors); a bag with none of them has no report.
PLANT_KEYS = ('gt_odom', 'gt_state', 'odom', 'imu', 'joints')
#: Controller quantities plotted against the plant's, by the names they may have in
#: ``/moto/controller_state`` (``"<quantity> [<unit>]"``; first choice) or, as keys, in
#: ``/diagnostics`` (key ``"<quantity> [<unit>]"`` or ``"<quantity>"``).
CONTROLLER_QUANTITIES = {
    'tau_dot': ('tau_dot',),
    'speed_ref': ('v_ref', 'speed_ref', 'v_rx_ref'),
    'roll_eq': ('phi_e', 'roll_equilibrium', 'roll_eq'),
    'roll_ref': ('phi_ref', 'roll_ref'),
    'steer_ref': ('steer_ref', 'delta_ref'),
}
#: Types accepted for the current reference point (``/moto/reference*`` other than the path).
REFERENCE_POINT_TYPES = ('geometry_msgs/msg/PointStamped', 'geometry_msgs/msg/PoseStamped',
                         'nav_msgs/msg/Odometry')
#: Joint names on ``/joint_states`` and ``/moto/command`` (docs/interface.md).
JOINTS = ('steering', 'front_wheel', 'rear_wheel')
#: read the bulk topics with :mod:`.cdr` (False: rosbags decodes every message; the same data)
_FAST_READERS = True


class _Series:
    """
    Samples of one topic: stamps [ns] and named values, appended message by message.

    A sample's values are kept as given (its names and values, one tuple each) and turned
    into columns once, when :attr:`values` is first read: a name a sample lacks is NaN there.
    """

    def __init__(self):
        self.stamp = []
        self.log = []
        self._names = []        # per sample: the names of its values (a tuple)
        self._rows = []         # per sample: its values, in the order of its names
        self._columns = None    # {name: float array of every sample}, built on demand
        self._known = {}        # names tuples seen: equal ones become the same object

    def add(self, stamp, log, **values):
        self.add_row(stamp, log, tuple(values), tuple(values.values()))

    def add_row(self, stamp, log, names, values):
        """Append one sample: ``values[i]`` is the value of ``names[i]`` (names unique)."""
        self.stamp.append(stamp)
        self.log.append(log)
        self._names.append(self._known.setdefault(names, names))
        self._rows.append(values)
        self._columns = None

    @property
    def values(self):
        """Return ``{name: column}`` in the order the names first appeared (NaN: missing)."""
        if self._columns is None:
            self._columns = self._build_columns()
        return self._columns

    def _build_columns(self):
        n = len(self.stamp)
        columns = {}
        i = 0
        while i < n:        # runs of samples with the same names become one 2-D block
            names = self._names[i]
            j = i + 1
            while j < n and (self._names[j] is names or self._names[j] == names):
                j += 1
            if names:
                block = np.array(self._rows[i:j], dtype=float).reshape(j - i, len(names))
                for k, name in enumerate(names):
                    column = columns.get(name)
                    if column is None:
                        column = columns[name] = np.full(n, math.nan)
                    column[i:j] = block[:, k]
            i = j
        return columns

    def __len__(self):
        return len(self.stamp)

    def times(self):
        """Return the stamps [ns]; the log times if the topic never set its stamps."""
        stamps = np.asarray(self.stamp, dtype=np.int64)
        if len(stamps) and not stamps.any():
            return np.asarray(self.log, dtype=np.int64)
        return stamps

    def column(self, key):
        column = self.values.get(key)
        if column is None:
            return np.full(len(self), math.nan)
        return column.copy()


@dataclass
class BagData:
    """What :func:`load_bag` read from a bag; series are keyed as in :data:`TOPICS`."""

    path: str
    series: dict = field(default_factory=dict)
    reference_path: np.ndarray = None        #: (M, 2) reference polyline in ``odom`` [m]
    reference_topic: str = None              #: topic of the reference point series
    fall_events: list = field(default_factory=list)  #: stamps of fall diagnostics [ns]
    message_counts: dict = field(default_factory=dict)
    #: the last ``<node>: deadline`` status of each node: ``{node: {key: text}}``
    deadlines: dict = field(default_factory=dict)
    custom_data: dict = field(default_factory=dict)
    start_ns: int = 0                        #: bag start (log time) [ns]
    warnings: list = field(default_factory=list)
    namespace: str = '/'                     #: the bike's namespace the topics were read in

    def has(self, key):
        """Return True if the series ``key`` has samples."""
        return key in self.series and len(self.series[key]) > 0


def _stamp(header):
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _roll_yaw(q):
    """Return ``(roll, yaw)`` of the quaternion ``(x, y, z, w)``; NaN if it has no rotation."""
    try:
        return frames.quaternion_to_roll_yaw(q)
    except ValueError:
        return math.nan, math.nan


def _by_name(names, values):
    return {n: float(v) for n, v in zip(names, values)}


_ODOMETRY_NAMES = ('x', 'y', 'roll', 'yaw', 'v_x', 'v_y', 'yaw_rate')
_IMU_NAMES = ('roll', 'yaw', 'roll_rate')
_POINT_NAMES = ('x', 'y')


def _odometry_row(x, y, q, v_x, v_y, yaw_rate):
    roll, yaw = _roll_yaw(q)
    return x, y, roll, yaw, v_x, v_y, yaw_rate


def _joint_rates(names, position, velocity):
    """Return ``(names, values)`` of ``/joint_states``: steer, steer rate, wheel speeds."""
    pos = _by_name(names, position)
    vel = _by_name(names, velocity)
    values = {}
    if 'steering' in pos:
        values['steer'] = pos['steering']
    if 'steering' in vel:
        values['steer_rate'] = vel['steering']
    for wheel in ('front_wheel', 'rear_wheel'):
        if wheel in vel:
            values[wheel] = vel[wheel]
    return tuple(values), tuple(values.values())


def _joints(names, values):
    """Return ``(names, values)`` of the :data:`JOINTS` among ``names`` (a command)."""
    by_name = _by_name(names, values)
    return (tuple(k for k in JOINTS if k in by_name),
            tuple(by_name[k] for k in JOINTS if k in by_name))


#: names tuples of JointState messages that hold no name twice
_UNIQUE_NAMES = {}


def _named(names, values):
    """Return ``(names, values)`` paired as :func:`_by_name` pairs them (repeated: the last)."""
    names = tuple(names)
    unique = _UNIQUE_NAMES.get(names)
    if unique is None:
        unique = _UNIQUE_NAMES[names] = len(set(names)) == len(names)
    if unique and len(values) == len(names):
        return names, values
    by_name = _by_name(names, values)
    return tuple(by_name), tuple(by_name.values())


def _state(names, position, velocity):
    """Return ``(names, values)`` of a ``"<quantity> [<unit>]"`` JointState (truth, controller)."""
    return _named(names, position if len(position) == len(names) else velocity)


def _add_message(series, key, msgtype, msg, log):
    """Add a message rosbags decoded to the series of ``key`` (see :data:`_FAST_ADD`)."""
    if key == 'clock':
        series.add_row(int(msg.clock.sec) * 1_000_000_000 + int(msg.clock.nanosec), log, (), ())
        return
    stamp = _stamp(msg.header)
    if key in ('gt_odom', 'odom'):
        p, q, tw = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
        series.add_row(stamp, log, _ODOMETRY_NAMES, _odometry_row(
            p.x, p.y, (q.x, q.y, q.z, q.w), tw.linear.x, tw.linear.y, tw.angular.z))
    elif key == 'imu':
        q = msg.orientation
        roll, yaw = _roll_yaw((q.x, q.y, q.z, q.w))
        series.add_row(stamp, log, _IMU_NAMES, (roll, yaw, msg.angular_velocity.x))
    elif key == 'joints':
        series.add_row(stamp, log, *_joint_rates(msg.name, msg.position, msg.velocity))
    elif key == 'command':
        series.add_row(stamp, log, *_joints(msg.name, msg.velocity))
    elif key in ('gt_state', 'controller_state'):
        series.add_row(stamp, log, *_state(msg.name, msg.position, msg.velocity))
    elif key == 'reference':
        if msgtype == 'geometry_msgs/msg/PointStamped':
            p = msg.point
        elif msgtype == 'geometry_msgs/msg/PoseStamped':
            p = msg.pose.position
        else:
            p = msg.pose.pose.position
        series.add_row(stamp, log, _POINT_NAMES, (p.x, p.y))


def _fast_clock(series, stamp, fields, log):
    series.add_row(stamp, log, (), ())


def _fast_odometry(series, stamp, f, log):
    series.add_row(stamp, log, _ODOMETRY_NAMES,
                   _odometry_row(f[0], f[1], f[3:7], f[43], f[44], f[48]))


def _fast_point(series, stamp, f, log):
    series.add_row(stamp, log, _POINT_NAMES, f[:2])   # PointStamped's point, Odometry's pose


def _fast_imu(series, stamp, f, log):
    roll, yaw = _roll_yaw(f[:4])
    series.add_row(stamp, log, _IMU_NAMES, (roll, yaw, f[13]))


def _fast_joints(series, stamp, f, log):
    series.add_row(stamp, log, *_joint_rates(*f))


def _fast_command(series, stamp, f, log):
    series.add_row(stamp, log, *_joints(f[0], f[2]))


def _fast_state(series, stamp, f, log):
    series.add_row(stamp, log, *_state(*f))


#: how what a :mod:`.cdr` reader read is added, by series key (as :func:`_add_message` adds
#: the message rosbags decoded)
_FAST_ADD = {'clock': _fast_clock, 'gt_odom': _fast_odometry, 'odom': _fast_odometry,
             'reference': _fast_point, 'imu': _fast_imu, 'joints': _fast_joints,
             'command': _fast_command, 'gt_state': _fast_state, 'controller_state': _fast_state}


def _diag_key(key):
    quantity = key.split(' [')[0].strip().lower()
    for name, candidates in CONTROLLER_QUANTITIES.items():
        if quantity in candidates:
            return name
    return None


_DEADLINE_SUFFIX = ': deadline'
#: summary.json's ``deadlines`` figures: (summary key, diagnostic key)
_DEADLINE_KEYS = (('steps', 'run steps'), ('median_ms', 'run median [ms]'),
                  ('p99_ms', 'run p99 [ms]'), ('max_ms', 'run max [ms]'),
                  ('overruns', 'run overruns'), ('budget_ms', 'budget [ms]'),
                  ('max_behind_ms', 'max behind [ms]'), ('behind_limit_ms', 'behind limit [ms]'))


def deadline_summary(deadlines):
    """Return ``{node: {steps, median_ms, p99_ms, max_ms, overruns, ...}}`` (numbers)."""
    out = {}
    for node, values in sorted(deadlines.items()):
        row = {}
        for key, diag_key in _DEADLINE_KEYS:
            try:
                number = float(values[diag_key])
            except (KeyError, ValueError):
                continue
            row[key] = int(number) if key in ('steps', 'overruns') else number
        row['last_level'] = ('OK', 'WARN', 'ERROR', 'STALE')[min(int(values['level']), 3)]
        out[node] = row
    return out


def _add_diagnostics(data, msg, log):
    stamp = _stamp(msg.header) or log
    series = data.series.setdefault('diag_values', _Series())
    values = {}
    for status in msg.status:
        level = int(status.level[0]) if isinstance(status.level, (bytes, bytearray)) \
            else int(status.level)
        if level == 2 and 'fall' in status.message.lower():
            data.fall_events.append(stamp)
        if status.name.endswith(_DEADLINE_SUFFIX):
            data.deadlines[status.name[:-len(_DEADLINE_SUFFIX)]] = dict(
                {kv.key: kv.value for kv in status.values}, level=level,
                message=status.message)
        for kv in status.values:
            name = _diag_key(kv.key)
            if name is None:
                continue
            try:
                values[name] = float(kv.value)
            except ValueError:
                continue
    if values:
        series.add(stamp, log, **values)


def in_namespace(topic, namespace):
    """Return the root-namespace ``topic`` of :data:`TOPICS` as a bike in ``namespace`` has it."""
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    return topic if topic == TOPICS['clock'][0] else ns + topic


def find_namespace(topics):
    """
    Return the namespace of the bike whose plant topics are among ``topics``.

    The root namespace if it has any of the plant topics (:data:`PLANT_KEYS`), else the one
    namespace that has them.

    :param topics: the bag's topic names
    :raises BagError: several namespaces have plant topics (``--namespace`` chooses)
    """
    topics = set(topics)
    plant = [TOPICS[k][0] for k in PLANT_KEYS]
    if any(t in topics for t in plant):
        return '/'
    found = {t[:-len(p)] for t in topics for p in plant if t.endswith(p) and len(t) > len(p)}
    # /bike1/ground_truth/odom also ends in /odom: drop what lies inside another candidate
    found = sorted(f for f in found if not any(f.startswith(g + '/') for g in found))
    if len(found) > 1:
        raise BagError(f'the bag holds the plant topics of several namespaces '
                       f'({", ".join(found)}); choose one with --namespace')
    return found[0] if found else '/'


def load_bag(path, namespace=None):
    """
    Read the topics of :data:`TOPICS` (and a reference-point topic) from a bag.

    :param path: bag directory or storage file
    :param namespace: the bike's namespace (``/bike1``); None: :func:`find_namespace`
    :raises BagError: the bag is missing, corrupt or truncated, a topic has an unknown or
        unexpected type, or nothing in it can be reported
    """
    reader = open_reader(path)
    try:
        return _read(reader, str(path), namespace)
    finally:
        reader.close()


def _read(reader, path, namespace=None):
    data = BagData(path=path, start_ns=int(reader.start_time) if reader.message_count else 0)
    if namespace is None:
        namespace = find_namespace(c.topic for c in reader.connections)
    data.namespace = '/' + namespace.strip('/')
    topics = {k: (in_namespace(t, namespace), m) for k, (t, m) in TOPICS.items()}
    storage_meta = getattr(reader.storage, 'metadata', None)
    data.custom_data = dict(getattr(storage_meta, 'custom', None) or {})
    unknown = register_bag_types(reader.connections)
    wanted = {}
    for key, (topic, expected) in topics.items():
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            continue
        conn = conns[0]
        if conn.msgtype != expected:
            why = ('an unknown message type' if conn.msgtype in unknown
                   else 'an unexpected message type')
            raise BagError(f'topic {topic} in {path} has {why} {conn.msgtype!r}; '
                           f'bag_report reads it as {expected}')
        wanted[conn.id] = (key, conn.msgtype)
    for conn in reader.connections:
        if (conn.topic.startswith(in_namespace('/moto/reference', namespace))
                and conn.topic != topics['path'][0]
                and conn.msgtype in REFERENCE_POINT_TYPES and data.reference_topic is None):
            wanted[conn.id] = ('reference', conn.msgtype)
            data.reference_topic = conn.topic
    if not wanted:
        found = ', '.join(f'{c.topic} [{c.msgtype}]' for c in reader.connections) or 'none'
        raise BagError(f'{path}: nothing to report: none of the topics bag_report reads '
                       f'is in the bag (topics: {found})')
    store = typestore()
    conns = [c for c in reader.connections if c.id in wanted]
    # the bulk topics are read by .cdr's readers; rosbags decodes the rest, and whatever
    # those readers refuse (it then decodes the message or names its problem)
    fast = {c.id: make_reader(wanted[c.id][1]) if _FAST_READERS else None for c in conns}
    adders = {c.id: _FAST_ADD.get(wanted[c.id][0]) for c in conns}
    paths = []
    counts = data.message_counts
    all_series = data.series
    for conn, log, raw in iter_raw(reader, conns):
        key, msgtype = wanted[conn.id]
        topic = conn.topic
        counts[topic] = counts.get(topic, 0) + 1
        series = all_series.get(key)
        if series is None and key != 'diagnostics':
            series = all_series[key] = _Series()
        read = fast[conn.id]
        if read is not None:
            try:
                stamp, fields = read(raw)
            except (ValueError, struct.error):
                pass
            else:
                adders[conn.id](series, stamp, fields, log)
                continue
        try:
            msg = store.deserialize_cdr(raw, msgtype)
        except Exception as err:  # noqa: B902 - any decoder failure means corrupt data
            raise BagError(f'a message on {topic} (log time {log} ns) in {path} does '
                           f'not decode as {msgtype}: corrupt ({err})') from None
        if key == 'diagnostics':
            _add_diagnostics(data, msg, log)
        elif key == 'path':
            paths.append(np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses],
                                  dtype=float).reshape(-1, 2))
        else:
            _add_message(series, key, msgtype, msg, log)
    if not any(data.has(k) for k in PLANT_KEYS):
        found = ', '.join(f'{t} ({n})' for t, n in sorted(data.message_counts.items()))
        raise BagError(f'{path}: no plant data: none of '
                       + ', '.join(topics[k][0] for k in PLANT_KEYS)
                       + f' has a message (messages: {found or "none"})')
    if paths:
        data.reference_path = paths[-1]
        if len(paths) > 1 and any(len(p) != len(paths[-1]) or not np.array_equal(p, paths[-1])
                                  for p in paths[:-1]):
            data.warnings.append(f'{topics["path"][0]} changed during the run; the last one '
                                 'is used')
    return data


# -- metrics ----------------------------------------------------------------------------------

def _find(names, *candidates):
    """Return the first ground-truth name whose quantity is one of ``candidates``."""
    quantities = {n.split(' [')[0].strip(): n for n in names}
    for c in candidates:
        if c in quantities:
            return quantities[c]
    return None


@dataclass
class _Derived:
    """Time series derived from a bag, relative times in seconds."""

    t0: int = 0
    path_source: str = None
    path_t: np.ndarray = None
    path_xy: np.ndarray = None
    cross: np.ndarray = None
    along: np.ndarray = None
    position: np.ndarray = None
    ref_xy: np.ndarray = None


def _rel(data, t0, ns):
    return (np.asarray(ns, dtype=np.int64) - t0) / 1e9


def _derive(data):
    return _derive_errors(data, _derive_path(data))


def _derive_path(data):
    """Return the time origin and the path (:func:`_derive_errors` adds the errors)."""
    stamped = [data.series[k].times().min() for k in
               ('gt_odom', 'gt_state', 'odom', 'imu', 'joints', 'command') if data.has(k)]
    d = _Derived(t0=min(stamped) if stamped else data.start_ns)
    src = 'gt_odom' if data.has('gt_odom') else 'odom' if data.has('odom') else None
    if src:
        series = data.series[src]
        d.path_source = 'ground_truth' if src == 'gt_odom' else 'odom'
        d.path_t = _rel(data, d.t0, series.times())
        d.path_xy = np.column_stack([series.column('x'), series.column('y')])
    return d


def _derive_errors(data, d):
    """Add the tracking errors against the reference path to ``d``; return it."""
    if d.path_xy is not None and data.reference_path is not None and len(data.reference_path) > 1:
        _, d.cross, s_bike = polyline_errors(d.path_xy, data.reference_path)
        if data.has('reference'):
            ref = data.series['reference']
            ref_xy = np.column_stack([ref.column('x'), ref.column('y')])
            _, _, s_ref = polyline_errors(ref_xy, data.reference_path)
            t_ref = _rel(data, d.t0, ref.times())
            order = np.argsort(t_ref, kind='stable')
            d.along = np.interp(d.path_t, t_ref[order], s_ref[order],
                                left=math.nan, right=math.nan) - s_bike
            poly = np.asarray(data.reference_path, dtype=float)
            length = float(np.sum(np.hypot(*np.diff(poly, axis=0).T)))
            if np.hypot(*(poly[-1] - poly[0])) < 1e-3 * max(length, 1.0):
                # a closed path: arc lengths wrap at the start point
                d.along = (d.along + 0.5 * length) % length - 0.5 * length
            # position error: bike to the reference point at the same time (Fig. 7b, 10b)
            ref_now = np.column_stack([
                np.interp(d.path_t, t_ref[order], ref_xy[order, k], left=math.nan,
                          right=math.nan) for k in (0, 1)])
            d.position = np.hypot(*(d.path_xy - ref_now).T)
            d.ref_xy = ref_xy
    return d


def _roll_series(data, d):
    """Return ``(t, roll, label)`` of the best roll source, or None."""
    if data.has('gt_state'):
        st = data.series['gt_state']
        name = _find(st.values, 'roll')
        if name:
            return _rel(data, d.t0, st.times()), st.column(name), 'true roll'
    if data.has('gt_odom'):
        s = data.series['gt_odom']
        return _rel(data, d.t0, s.times()), s.column('roll'), 'true roll'
    if data.has('imu'):
        s = data.series['imu']
        return _rel(data, d.t0, s.times()), s.column('roll'), 'roll (IMU)'
    return None


def _steer_series(data, d):
    """Return ``(t, steer, label)`` of the best steer source, or None."""
    if data.has('gt_state'):
        st = data.series['gt_state']
        name = _find(st.values, 'steer')
        if name:
            return _rel(data, d.t0, st.times()), st.column(name), 'true steer'
    if data.has('joints') and 'steer' in data.series['joints'].values:
        s = data.series['joints']
        return _rel(data, d.t0, s.times()), s.column('steer'), 'steer (encoder)'
    return None


def _speed_series(data, d):
    for key, label in (('gt_odom', 'true speed v_rx'), ('odom', 'speed v_rx (odom)')):
        if data.has(key):
            s = data.series[key]
            return _rel(data, d.t0, s.times()), s.column('v_x'), label
    return None


def controller_series(data, d, quantity):
    """
    Return ``(t, values)`` of a controller quantity of :data:`CONTROLLER_QUANTITIES`, or None.

    :param data: from :func:`load_bag`
    :param d: derived series (for the time origin)
    :param quantity: a key of :data:`CONTROLLER_QUANTITIES`
    """
    if data.has('controller_state'):
        st = data.series['controller_state']
        name = _find(st.values, *CONTROLLER_QUANTITIES[quantity])
        if name:
            return _rel(data, d.t0, st.times()), st.column(name)
    if data.has('diag_values') and quantity in data.series['diag_values'].values:
        diag = data.series['diag_values']
        return _rel(data, d.t0, diag.times()), diag.column(quantity)
    return None


def _window(t, values, start):
    if t is None or values is None:
        return None
    mask = t >= (t[0] + start) if len(t) else np.zeros(0, dtype=bool)
    return np.asarray(values)[mask]


def summarise(data, d=None, wall_time=None):
    """
    Return the summary dictionary (see the module docstring) of a loaded bag.

    :param data: from :func:`load_bag`
    :param d: derived series (computed if None)
    :param wall_time: wall time the run took [s]; None to use the bag's custom data
    """
    d = d or _derive(data)
    warnings = list(data.warnings)
    out = {'bag': data.path, 'path_source': d.path_source,
           'error_window_start_s': ERROR_WINDOW_START}

    cross = _window(d.path_t, d.cross, ERROR_WINDOW_START)
    out['cross_track_error_max_m'] = _finite_max_abs(cross) if cross is not None else None
    out['cross_track_error_rms_m'] = _rms(cross) if cross is not None else None
    along = _window(d.path_t, d.along, ERROR_WINDOW_START)
    out['along_track_error_max_m'] = _finite_max_abs(along) if along is not None else None
    out['along_track_error_rms_m'] = _rms(along) if along is not None else None
    pos = _window(d.path_t, d.position, ERROR_WINDOW_START)
    out['position_error_max_m'] = _finite_max_abs(pos) if pos is not None else None
    out['position_error_rms_m'] = _rms(pos) if pos is not None else None
    if d.cross is None:
        if data.reference_path is None:
            warnings.append('no /moto/reference_path: no tracking errors')
        elif d.path_xy is None:
            warnings.append('no /ground_truth/odom or /odom: no tracking errors')
    elif cross is not None and not len(cross):
        warnings.append(f'the run is shorter than {ERROR_WINDOW_START:g} s: no error statistics')
    if d.path_source == 'odom':
        warnings.append('no ground truth: errors are against the /odom estimate')

    roll = _roll_series(data, d)
    steer = _steer_series(data, d)
    out['max_abs_roll_rad'] = _finite_max_abs(roll[1]) if roll else None
    out['max_abs_steer_rad'] = _finite_max_abs(steer[1]) if steer else None

    out['fell'], out['fall_time_s'], out['fell_source'] = False, None, None
    st = data.series.get('gt_state') if data.has('gt_state') else None
    fallen_name = _find(st.values, 'fallen') if st is not None else None
    if fallen_name:
        flags = st.column(fallen_name) > 0.5
        out['fell_source'] = 'ground_truth'
        if flags.any():
            out['fell'] = True
            out['fall_time_s'] = float(_rel(data, d.t0, st.times())[np.argmax(flags)])
    elif data.fall_events:
        out['fell'], out['fell_source'] = True, 'diagnostics'
        out['fall_time_s'] = float(_rel(data, d.t0, [min(data.fall_events)])[0])
    elif roll is not None:
        out['fell_source'] = 'roll'
        beyond = np.abs(np.nan_to_num(roll[1])) > FALL_ROLL
        if beyond.any():
            out['fell'] = True
            out['fall_time_s'] = float(roll[0][np.argmax(beyond)])

    for field_name, quantity in (
            ('max_abs_slip_ratio_front', 'slip_ratio_front'),
            ('max_abs_slip_ratio_rear', 'slip_ratio_rear'),
            ('max_abs_slip_angle_front_rad', 'slip_angle_front'),
            ('max_abs_slip_angle_rear_rad', 'slip_angle_rear')):
        name = _find(st.values, quantity) if st is not None else None
        out[field_name] = _finite_max_abs(st.column(name)) if name else None

    spans = []
    for key, series in data.series.items():
        if key != 'diag_values' and len(series):
            t = series.times()
            spans.append((int(t.min()), int(t.max())))
    out['sim_time_s'] = ((max(b for _, b in spans) - min(a for a, _ in spans)) / 1e9
                         if spans else 0.0)
    if wall_time is None and 'wall_time_s' in data.custom_data:
        try:
            wall_time = float(data.custom_data['wall_time_s'])
        except ValueError:
            warnings.append('custom_data wall_time_s is not a number')
    out['wall_time_s'] = float(wall_time) if wall_time is not None else None
    out['real_time_factor'] = (out['sim_time_s'] / out['wall_time_s']
                               if out['wall_time_s'] else None)
    out['message_counts'] = dict(sorted(data.message_counts.items()))
    #: run-wide step latency / pacing of sim and controller (moto_sim_node.runtime.deadlines)
    out['deadlines'] = deadline_summary(data.deadlines)
    out['warnings'] = warnings
    return out


# -- plots ------------------------------------------------------------------------------------

#: the dpi of the PNGs; the figures are made at it, so that tight_layout measures the text
#: with the renderer savefig then draws with (one text layout per figure, not two)
_DPI = 110
#: zlib level of the PNGs: 1 writes them several times faster than the default 6, same pixels
_PNG = {'compress_level': 1}


def _pyplot():
    """Return matplotlib's pyplot on the Agg backend (imported on first use)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _save(plt, fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI, pil_kwargs=_PNG)
    plt.close(fig)


def _time_axes(plt, n, title):
    fig, axes = plt.subplots(n, 1, figsize=(9, 2.6 * n + 0.6), sharex=True, squeeze=False,
                             dpi=_DPI)
    axes = axes[:, 0]
    axes[0].set_title(title)
    axes[-1].set_xlabel('time [s]')
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return fig, axes


def _plot_xy_path(plt, data, d, path):
    """Plot the XY path against the reference; return False if there is neither."""
    if d.path_xy is None and data.reference_path is None:
        return False
    fig, ax = plt.subplots(figsize=(7.5, 7), dpi=_DPI)
    if data.reference_path is not None:
        ax.plot(data.reference_path[:, 0], data.reference_path[:, 1], 'k--', lw=1.2,
                label='reference path')
    if d.path_xy is not None:
        label = 'true path' if d.path_source == 'ground_truth' else 'path (odom)'
        ax.plot(d.path_xy[:, 0], d.path_xy[:, 1], 'C0', lw=1.4, label=label)
        ax.plot(d.path_xy[:1, 0], d.path_xy[:1, 1], 'C0o', label='start')
    if d.path_source == 'ground_truth' and data.has('odom'):
        o = data.series['odom']
        ax.plot(o.column('x'), o.column('y'), 'C1', lw=0.6, alpha=0.6, label='odom')
    ax.set_xlabel('x (east) [m]')
    ax.set_ylabel('y (north) [m]')
    ax.set_aspect('equal', adjustable='datalim')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best')
    ax.set_title('XY path (odom frame, ENU)')
    _save(plt, fig, path)
    return True


def _plot_tracking_error(plt, data, d, path):
    """Plot the cross- and along-track error; return False without them."""
    if d.cross is None:
        return False
    rows = 2 if d.along is not None else 1
    fig, axes = _time_axes(plt, rows, f'Tracking error ({d.path_source} vs reference path)')
    axes[0].plot(d.path_t, d.cross, 'C0')
    axes[0].axvline(d.path_t[0] + ERROR_WINDOW_START, color='0.5', ls=':', lw=1)
    axes[0].set_ylabel('cross-track error [m]\n(+ left of path)')
    if d.along is not None:
        axes[1].plot(d.path_t, d.along, 'C1')
        axes[1].set_ylabel('along-track error [m]\n(+ bike behind)')
    _save(plt, fig, path)
    return True


def _plot_roll_steer(plt, data, d, path):
    """Plot roll and steer angle with the controller's references; False without them."""
    roll, steer = _roll_series(data, d), _steer_series(data, d)
    if not (roll or steer):
        return False
    fig, axes = _time_axes(plt, 2, 'Roll and steer angle')
    if roll:
        axes[0].plot(roll[0], np.degrees(roll[1]), 'C0', label=roll[2])
        for key, label, style in (('roll_eq', 'roll equilibrium', 'C3--'),
                                  ('roll_ref', 'roll reference', 'C2--')):
            s = controller_series(data, d, key)
            if s is not None:
                axes[0].plot(s[0], np.degrees(s[1]), style, label=label)
        axes[0].legend(loc='best')
    axes[0].set_ylabel('roll [deg]\n(+ right side down)')
    if steer:
        axes[1].plot(steer[0], np.degrees(steer[1]), 'C0', label=steer[2])
        s = controller_series(data, d, 'steer_ref')
        if s is not None:
            axes[1].plot(s[0], np.degrees(s[1]), 'C2--', label='steer reference')
        axes[1].legend(loc='best')
    axes[1].set_ylabel('steer angle [deg]\n(+ left)')
    _save(plt, fig, path)
    return True


def _plot_speed_tau_dot(plt, data, d, path):
    """Plot the speed and the path-following rate; return False without them."""
    speed, speed_ref = _speed_series(data, d), controller_series(data, d, 'speed_ref')
    tau_dot = controller_series(data, d, 'tau_dot')
    if not (speed or speed_ref or tau_dot):
        return False
    rows = 2 if tau_dot is not None else 1
    fig, axes = _time_axes(plt, rows, 'Speed' + (' and path-following rate' if tau_dot else ''))
    if speed:
        axes[0].plot(speed[0], speed[1], 'C0', label=speed[2])
    if speed_ref is not None:
        axes[0].plot(speed_ref[0], speed_ref[1], 'C2--', label='speed reference')
    axes[0].set_ylabel('speed [m/s]')
    axes[0].legend(loc='best')
    if tau_dot is not None:
        axes[1].plot(tau_dot[0], tau_dot[1], 'C1')
        axes[1].set_ylabel('tau_dot [1]\n(path parameter rate)')
    _save(plt, fig, path)
    return True


def _ground_truth_state(data, d):
    """Return ``(series, relative times)`` of ``/ground_truth/state``, or None."""
    if not data.has('gt_state'):
        return None
    st = data.series['gt_state']
    return st, _rel(data, d.t0, st.times())


def _plot_slip(plt, data, d, path):
    """Plot the tyre slip ratios and angles (ground truth); return False without them."""
    gt = _ground_truth_state(data, d)
    if gt is None:
        return False
    st, t = gt
    panels = [('slip ratio [1]', ('slip_ratio_front', 'slip_ratio_rear'), 1.0),
              ('slip angle [deg]', ('slip_angle_front', 'slip_angle_rear'), 180 / math.pi)]
    panels = [(label, [_find(st.values, q) for q in qs], k) for label, qs, k in panels]
    panels = [(label, names, k) for label, names, k in panels if any(names)]
    if not panels:
        return False
    fig, axes = _time_axes(plt, len(panels), 'Tyre slip (ground truth)')
    for ax, (label, names, k) in zip(axes, panels):
        for name, wheel, color in zip(names, ('front', 'rear'), ('C0', 'C1')):
            if name:
                ax.plot(t, st.column(name) * k, color, label=wheel)
        ax.set_ylabel(label)
        ax.legend(loc='best')
    _save(plt, fig, path)
    return True


def _plot_normal_loads(plt, data, d, path):
    """Plot the normal loads (ground truth); return False without them."""
    gt = _ground_truth_state(data, d)
    if gt is None:
        return False
    st, t = gt
    loads = [(_find(st.values, q), w)
             for q, w in (('normal_load_front', 'front'), ('normal_load_rear', 'rear'))]
    if not any(n for n, _ in loads):
        return False
    fig, axes = _time_axes(plt, 1, 'Normal loads (ground truth)')
    for (name, wheel), color in zip(loads, ('C0', 'C1')):
        if name:
            axes[0].plot(t, st.column(name), color, label=wheel)
    axes[0].set_ylabel('normal load [N]')
    axes[0].legend(loc='best')
    _save(plt, fig, path)
    return True


def _plot_commands(plt, data, d, path):
    """Plot the command history; return False without commands."""
    if not data.has('command'):
        return False
    c = data.series['command']
    t = _rel(data, d.t0, c.times())
    fig, axes = _time_axes(plt, 2, 'Command history (/moto/command)')
    if 'steering' in c.values:
        axes[0].plot(t, c.column('steering'), 'C0', drawstyle='steps-post')
    axes[0].set_ylabel('steering-rate command\n[rad/s]')
    for wheel, color in (('front_wheel', 'C0'), ('rear_wheel', 'C1')):
        if wheel in c.values:
            axes[1].plot(t, c.column(wheel), color, drawstyle='steps-post',
                         label=wheel.replace('_', ' '))
    axes[1].set_ylabel('wheel-speed command\n[rad/s]')
    axes[1].legend(loc='best')
    _save(plt, fig, path)
    return True


#: the PNGs in the order summary.json lists them: (file, function, needs the tracking errors)
PLOTS = (
    ('xy_path.png', _plot_xy_path, False),
    ('tracking_error.png', _plot_tracking_error, True),
    ('roll_steer.png', _plot_roll_steer, False),
    ('speed_tau_dot.png', _plot_speed_tau_dot, False),
    ('slip.png', _plot_slip, False),
    ('normal_loads.png', _plot_normal_loads, False),
    ('commands.png', _plot_commands, False),
)
#: the plots a second process draws while this one computes the tracking errors and draws
#: the others (about half of the drawing each)
_FORKED = ('roll_steer.png', 'speed_tau_dot.png', 'slip.png')


def _draw(names, data, d, report_dir):
    """Draw the plots ``names`` of :data:`PLOTS`; return the names of those written."""
    plt = _pyplot()
    report_dir.mkdir(parents=True, exist_ok=True)
    return [name for name, plot, _ in PLOTS
            if name in names and plot(plt, data, d, report_dir / name)]


def _plots(data, d, report_dir):
    """Draw every plot the data allows (``d`` with its errors); return their paths."""
    return [str(report_dir / n) for n in _draw({n for n, _, _ in PLOTS}, data, d, report_dir)]


class _PlotWorker:
    """
    A forked child that draws some plots while the parent goes on (2 cores: ~2x faster).

    The child inherits the data (no copy), writes its PNGs and sends back the names it
    wrote, or its error; it runs nothing but matplotlib and leaves by ``os._exit``.
    """

    def __init__(self, names, data, d, report_dir):
        _pyplot()
        import matplotlib.backends.backend_agg  # noqa: F401 - imported before the fork
        import PIL.PngImagePlugin  # noqa: F401 - (an import in the child could meet a lock)
        report_dir.mkdir(parents=True, exist_ok=True)
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:        # the child
            code = 1
            try:
                os.close(read)
                try:
                    answer = {'written': _draw(names, data, d, report_dir)}
                except Exception as exc:  # noqa: B902 - told to the parent, which raises it
                    answer = {'error': f'{type(exc).__name__}: {exc}'}
                with os.fdopen(write, 'w') as pipe:
                    json.dump(answer, pipe)
                code = 0
            finally:
                os._exit(code)
        os.close(write)
        self._pid, self._read = pid, read

    def result(self):
        """Wait for the child; return the names it wrote (raise its error)."""
        try:
            with os.fdopen(self._read) as pipe:
                text = pipe.read()
            self._read = None
            _, status = os.waitpid(self._pid, 0)
            self._pid = None
        finally:
            self.stop()
        answer = json.loads(text) if text else {'error': f'the plot process died ({status})'}
        if 'error' in answer:
            raise RuntimeError(f'bag_report: a plot failed: {answer["error"]}')
        return answer['written']

    def stop(self):
        """Kill the child if it still runs (Ctrl-C, an error here)."""
        if self._read is not None:
            os.close(self._read)
            self._read = None
        if self._pid is not None:
            try:
                os.kill(self._pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.waitpid(self._pid, 0)
            self._pid = None


def _parallel():
    """Return True if a forked plot process can draw beside this one."""
    return hasattr(os, 'fork') and (os.cpu_count() or 1) > 1


def make_report(bag, report_dir=None, summary_path=None, *, wall_time=None, plots=True,
                namespace=None):
    """
    Write the plots and ``summary.json`` of a bag; return the summary.

    :param bag: bag directory or storage file
    :param report_dir: directory of the PNGs; default ``<bag parent>/report``
    :param summary_path: summary file; default ``<bag parent>/summary.json``
    :param wall_time: wall time the run took [s]; None to use the bag's custom data
    :param plots: write the PNGs
    :param namespace: the bike's namespace in the bag; None: found (:func:`load_bag`)
    :raises BagError: bad input (see :func:`load_bag`)
    """
    bag = Path(bag)
    run_dir = bag.resolve().parent
    report_dir = Path(report_dir) if report_dir else run_dir / 'report'
    summary_path = Path(summary_path) if summary_path else run_dir / 'summary.json'
    data = load_bag(bag, namespace)
    d = _derive_path(data)
    worker = None
    try:
        if plots and _parallel():
            worker = _PlotWorker(_FORKED, data, d, report_dir)
        _derive_errors(data, d)
        summary = summarise(data, d, wall_time)
        written = []
        if plots:
            mine = {n for n, _, _ in PLOTS if worker is None or n not in _FORKED}
            written = _draw(mine, data, d, report_dir)
            if worker is not None:
                written += worker.result()
        summary['plots'] = [str(report_dir / n) for n, _, _ in PLOTS if n in written]
    finally:
        if worker is not None:
            worker.stop()
    summary_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = summary_path.with_suffix('.json.tmp')
    tmp.write_text(json.dumps(summary, indent=2) + '\n', encoding='utf-8')
    os.replace(tmp, summary_path)
    return summary


def _parse_cli(argv):
    parser = ArgumentParser(
        prog='bag_report', description='Turn a bag into PNG plots and summary.json.')
    parser.add_argument('bag', help='bag directory, or .mcap / .db3 file')
    parser.add_argument('--out', metavar='DIR',
                        help='run directory: DIR/report/*.png and DIR/summary.json '
                             "(default: the bag's parent directory)")
    parser.add_argument('--report-dir', metavar='DIR', help='directory of the PNGs')
    parser.add_argument('--summary', metavar='FILE', help='summary file')
    parser.add_argument('--wall-time', type=float, metavar='S', help='wall time of the run [s]')
    parser.add_argument('--no-plots', action='store_true', help='write the summary only')
    parser.add_argument('--namespace', metavar='NS',
                        help="the bike's namespace in the bag, e.g. /bike1 (default: found)")
    return parser.parse_args(argv)


def preload():
    """Import what a report needs (rosbags' type store, matplotlib) ahead of :func:`run`."""
    typestore()
    _pyplot()
    import matplotlib.backends.backend_agg  # noqa: F401
    import PIL.PngImagePlugin  # noqa: F401
    import scipy.spatial  # noqa: F401 - polyline_errors' k-d tree


def run(args):
    """
    Write the report of a bag and print its summary; return the exit code.

    :func:`main` without its Ctrl-C handling: a ``KeyboardInterrupt`` reaches the caller
    (``demo`` runs the report in its own process).
    """
    opts = _parse_cli(args)
    report_dir, summary = opts.report_dir, opts.summary
    if opts.out:
        report_dir = report_dir or str(Path(opts.out) / 'report')
        summary = summary or str(Path(opts.out) / 'summary.json')
    try:
        result = make_report(opts.bag, report_dir, summary, wall_time=opts.wall_time,
                             plots=not opts.no_plots, namespace=opts.namespace)
    except BagError as err:
        print(f'bag_report: error: {err}', file=sys.stderr)
        return 2
    except OSError as err:
        print(f'bag_report: error: {err.filename or ""}: {err.strerror or err}',
              file=sys.stderr)
        return 2
    print(json.dumps(result, indent=2))
    return 0


@quiet_broken_pipe
def main(args=None):
    """Write the report of a bag and print its summary; return the exit code."""
    try:
        return run(sys.argv[1:] if args is None else args)
    except KeyboardInterrupt:
        print('bag_report: interrupted', file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == '__main__':
    sys.exit(main())
