"""
bag_player on real DDS: rate, /clock, filter, remap, offset, loop, sqlite3, CLI and lockstep.

The timed tests check timing times a rate factor, /clock from bag time, topic filter, remap,
start offset, loop, an sqlite3 bag and the command line.

The lockstep test records a run (player in lockstep as the plant, echo node as the
controller, bag_recorder recording sensors and commands), replays that bag in lockstep
against the same echo node and checks the answers are bit-identical to the recorded
commands; then against a changed echo node, and checks every difference is caught.

The realtime tests write bags as a realtime or hardware run leaves them (the sim's diagnostics
say ``mode realtime``, the recorder lost samples, the controller skipped or repeated samples,
no ``/clock`` and unsynchronised sensors) and check that lockstep refuses each at once with one
line, and that timed replay plays them without the recorded ``/rosout``, ``/parameter_events``
and hidden topics unless ``topics`` names them.
"""

import json
import signal
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from helpers.bags import serialize, T0_NS, write_bag
from helpers.ros import RosNode, run_tool, stamp, start_tool, wait_for
from moto_sim_node.bag.player import BagPlayer
from moto_sim_node.bag.reader import open_reader
from moto_sim_node.bag.typesys import header_stamp_ns, typestore
from moto_sim_node.runtime.qos import COMMAND_QOS, SENSOR_QOS
from nav_msgs.msg import Odometry
import pytest
from rcl_interfaces.msg import Log, ParameterEvent
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

N = 11            # messages per topic in the timed bag, one every PERIOD
PERIOD = 100_000_000  # [ns]
SAMPLES = 100     # sensor samples in the lockstep bag


def _imu(i, ns=None):
    msg = Imu()
    msg.header.stamp = stamp(ns if ns is not None else i * 10 ** 9)
    msg.angular_velocity.x = 0.01 * i
    return msg


def _odom(i, ns=None):
    msg = Odometry()
    msg.header.stamp = stamp(ns if ns is not None else i * 10 ** 9)
    msg.pose.pose.position.x = float(i)
    return msg


def _joints(ns, steer):
    msg = JointState()
    msg.header.stamp = stamp(ns)
    msg.name = ['steering', 'front_wheel', 'rear_wheel']
    msg.position = [steer, 0.0, 0.0]
    msg.velocity = [0.0, 16.0, 16.0]
    return msg


@pytest.fixture(scope='module')
def timed_bag(tmp_path_factory):
    """Write /a (Imu) and /c (Odometry) every 0.1 s over 1 s, and a /clock to be ignored."""
    messages = []
    for i in range(N):
        t = T0_NS + i * PERIOD
        messages += [('/a', t, _imu(i)), ('/c', t + 1000, _odom(i)),
                     ('/clock', t, Clock(clock=stamp(5 * 10 ** 9)))]
    root = tmp_path_factory.mktemp('timed')
    return {'mcap': write_bag(root / 'mcap', messages),
            'sqlite3': write_bag(root / 'sqlite3', messages, storage='sqlite3')}


class Collector:
    """Subscribe topics in a node of its own; keep (wall time, message) per topic."""

    def __init__(self, topics):
        """Subscribe ``{topic: msg_class}``."""
        self.ros = RosNode('collector')
        self.got = {t: [] for t in topics}
        self.lock = threading.RLock()
        for topic, cls in topics.items():
            qos = SENSOR_QOS
            if topic in ('/clock', '/rosout', '/parameter_events'):
                qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
            self.ros.node.create_subscription(
                cls, topic, lambda msg, topic=topic: self._add(topic, msg), qos)

    def _add(self, topic, msg):
        with self.lock:
            self.got[topic].append((time.monotonic(), msg))

    def count(self, topic):
        with self.lock:
            return len(self.got[topic])

    def close(self):
        self.ros.close()


def _play(bag, **params):
    overrides = [Parameter('bag', value=str(bag))]
    for name, value in params.items():
        if isinstance(value, (list, tuple)):
            overrides.append(Parameter(name, Parameter.Type.STRING_ARRAY, list(value)))
        else:
            overrides.append(Parameter(name, value=value))
    return RosNode('bag_player', BagPlayer, parameter_overrides=overrides)


def _run(player, timeout=30.0):
    player.node.start()
    assert player.node.wait(timeout), 'playback did not end'
    player.node.stop()
    player.close()
    return player.node


def test_rate_and_clock(timed_bag):
    sub = Collector({'/a': Imu, '/c': Odometry, '/clock': Clock})
    try:
        node = _run(_play(timed_bag['mcap'], rate=2.0, clock_rate=50.0, wait_for_subscribers=1,
                          start_delay=0.3))
        assert node.exit_code == 0
        assert wait_for(lambda: sub.count('/a') == N and sub.count('/c') == N, 5.0)
        time.sleep(0.1)
        with sub.lock:
            a = list(sub.got['/a'])
            clocks = [m.clock.sec * 10 ** 9 + m.clock.nanosec for _, m in sub.got['/clock']]
    finally:
        sub.close()
    assert [m.header.stamp.sec for _, m in a] == list(range(N))
    # 1.0 s of bag at x2: 0.5 s, 0.05 s apart. The median gap and the one-sided margin on the
    # span keep this robust to late deliveries on a loaded machine (x1 would give 1.0 s).
    span = a[-1][0] - a[0][0]
    assert 0.4 <= span <= 0.75, span
    gaps = sorted(b[0] - x[0] for x, b in zip(a, a[1:]))
    assert gaps[len(gaps) // 2] == pytest.approx(0.05, abs=0.015)
    # /clock: bag time, 50 per wall second, never the recorded /clock (5 s)
    assert clocks == sorted(clocks)
    assert T0_NS <= clocks[0] and clocks[-1] <= T0_NS + (N - 1) * PERIOD
    assert 5 * 10 ** 9 not in clocks
    assert 20 <= len(clocks) <= 30
    assert node.published == {'/a': N, '/c': N}


def test_filter_remap_and_start_offset(timed_bag):
    sub = Collector({'/a': Imu, '/b': Imu, '/c': Odometry})
    try:
        node = _run(_play(timed_bag['mcap'], rate=10.0, topics=['/a'], remap=['/a:=/b'],
                          start_offset=0.45, publish_clock=False, wait_for_subscribers=1,
                          start_delay=0.3))
        assert node.exit_code == 0
        assert wait_for(lambda: sub.count('/b') == 6, 5.0)
        time.sleep(0.2)
        with sub.lock:
            b = [m.header.stamp.sec for _, m in sub.got['/b']]
            assert sub.count('/a') == 0 and sub.count('/c') == 0
    finally:
        sub.close()
    assert b == [5, 6, 7, 8, 9, 10]  # t >= 0.45 s


def test_loop(timed_bag):
    sub = Collector({'/a': Imu})
    player = _play(timed_bag['mcap'], rate=10.0, loop=True, topics=['/a'],
                   wait_for_subscribers=1, start_delay=0.3)
    try:
        player.node.start()
        assert wait_for(lambda: sub.count('/a') >= 3 * N, 10.0)
        assert not player.node.finished
    finally:
        player.node.stop()
        player.close()
        sub.close()
    seqs = [m.header.stamp.sec for _, m in sub.got['/a']][:3 * N]
    assert seqs == list(range(N)) * 3


def test_sqlite3_bag(timed_bag):
    sub = Collector({'/a': Imu})
    try:
        node = _run(_play(timed_bag['sqlite3'], rate=10.0, topics=['/a'],
                          wait_for_subscribers=1, start_delay=0.3))
        assert node.exit_code == 0
        assert wait_for(lambda: sub.count('/a') == N, 5.0)
    finally:
        sub.close()


def test_cli_rate_remap(timed_bag):
    sub = Collector({'/b': Imu})
    try:
        result = run_tool('bag_player', timed_bag['mcap'], '--rate', 5, '--topics', '/a',
                          '--remap', '/a:=/b', '--wait-for-subscribers', 1, '--start-delay', 0.3)
        assert result.returncode == 0, result.stderr
        assert wait_for(lambda: sub.count('/b') == N, 5.0)
    finally:
        sub.close()


def test_cli_bad_bag(tmp_path):
    result = run_tool('bag_player', tmp_path / 'missing')
    assert result.returncode == 2
    assert 'not found' in result.stderr and 'Traceback' not in result.stderr


def test_cli_lockstep_without_controller(timed_bag):
    result = run_tool('bag_player', timed_bag['mcap'], '--lockstep', '--ros-args', '-p',
                      'lockstep_topics:=[/a]', '-p', 'lockstep_trigger:=/a', '-p',
                      'wait_timeout:=1.0')
    assert result.returncode == 2, result.stderr
    assert 'no controller' in result.stderr and 'Traceback' not in result.stderr


# -- lockstep ---------------------------------------------------------------------------------

class Echo:
    """
    A minimal lockstep controller: answers each sample once its IMU and joint state are in.

    Like ``lean_steer_node``, it waits for ``/imu/data`` and ``/joint_states`` with one stamp
    and publishes ``/moto/command`` with that stamp; the steering rate is
    ``gain * angular_velocity.x - steer``.
    """

    def __init__(self, gain=1.0):
        """Wire the node."""
        self.gain = gain
        self.ros = RosNode('echo_controller')
        self.answered = []
        self._imu = {}
        self._steer = {}
        node = self.ros.node
        self.pub = node.create_publisher(JointState, '/moto/command', COMMAND_QOS)
        node.create_subscription(Imu, '/imu/data', self._on_imu, SENSOR_QOS)
        node.create_subscription(JointState, '/joint_states', self._on_joints, SENSOR_QOS)

    @staticmethod
    def _key(msg):
        return msg.header.stamp.sec, msg.header.stamp.nanosec

    def _on_imu(self, msg):
        self._imu[self._key(msg)] = msg
        self._answer(self._key(msg))

    def _on_joints(self, msg):
        self._steer[self._key(msg)] = msg.position[0]
        self._answer(self._key(msg))

    def _answer(self, key):
        if key not in self._imu or key not in self._steer:
            return
        imu = self._imu.pop(key)
        cmd = JointState()
        cmd.header.stamp = imu.header.stamp
        cmd.name = ['steering', 'front_wheel', 'rear_wheel']
        cmd.velocity = [self.gain * imu.angular_velocity.x - self._steer.pop(key), 16.0, 16.0]
        self.pub.publish(cmd)
        self.answered.append(key)

    def close(self):
        self.ros.close()


@pytest.fixture(scope='module')
def lockstep_run(tmp_path_factory):
    """Record a lockstep run: player (as the plant) + echo (controller) + bag_recorder."""
    root = tmp_path_factory.mktemp('lockstep')
    messages = []
    for k in range(SAMPLES):
        ns = T0_NS + k * 10_000_000
        # /joint_states of sample k logged after /imu/data of sample k+1, as a loaded recorder
        # can interleave them: the player must still hand out whole samples
        messages += [('/imu/data', ns, _imu(k, ns)), ('/odom', ns + 1, _odom(k, ns)),
                     ('/joint_states', ns + 10_000_002, _joints(ns, 0.001 * k))]
    sensors = write_bag(root / 'sensors', messages)
    run_bag = root / 'run'
    recorder = start_tool('bag_recorder', '/imu/data', '/odom', '/joint_states', '/moto/command',
                          '-o', run_bag, '--status-period', '0', '--discovery-period', '0.1',
                          log=root / 'recorder.log')
    echo = Echo()
    player = _play(sensors, lockstep=True, start_delay=0.2)
    try:
        # everything matched before the run starts: echo and recorder on the sensors (the
        # recorder alone on /odom), player and recorder on the commands
        wanted = {'/imu/data': 2, '/joint_states': 2, '/odom': 1}
        pubs = {key[0]: pub for key, pub in player.node._pubs.items()}
        assert wait_for(lambda: all(pubs[t].get_subscription_count() >= n
                                    for t, n in wanted.items())
                        and echo.pub.get_subscription_count() >= 2, 20.0), 'no recorder'
        node = _run(player)
        assert node.exit_code == 0
        tally = node.lockstep_result
        recorder.send_signal(signal.SIGINT)
        assert recorder.wait(timeout=20) == 0, (root / 'recorder.log').read_text()
    finally:
        if player.context.ok():
            player.node.stop()
            player.close()
        echo.close()
        if recorder.poll() is None:
            recorder.kill()
    assert echo.answered == [((T0_NS + k * 10_000_000) // 10 ** 9,
                              (T0_NS + k * 10_000_000) % 10 ** 9) for k in range(SAMPLES)]
    return {'tally': tally, 'bag': run_bag, 'root': root}


def test_lockstep_records_a_run(lockstep_run):
    tally = lockstep_run['tally']
    assert tally['samples'] == SAMPLES and tally['answered'] == SAMPLES
    assert tally['missing'] == 0 and tally['recorded_commands'] == 0
    assert tally['late_skipped'] == 0


def test_lockstep_replay_is_bit_identical(lockstep_run):
    report = lockstep_run['root'] / 'replay.json'
    echo = Echo()
    try:
        node = _run(_play(lockstep_run['bag'], lockstep=True, start_delay=0.2,
                          lockstep_report=str(report)))
    finally:
        echo.close()
    tally = node.lockstep_result
    assert tally['recorded_commands'] == SAMPLES
    assert tally['samples'] == SAMPLES and tally['identical'] == SAMPLES
    assert tally['different'] == 0 and tally['missing'] == 0
    assert node.exit_code == 0
    assert json.loads(report.read_text())['identical'] == SAMPLES
    # only the sensor topics were replayed, never the recorded commands
    assert set(node.published) == {'/imu/data', '/odom', '/joint_states'}


def test_lockstep_replay_detects_a_changed_controller(lockstep_run):
    echo = Echo(gain=1.0 + 1e-12)
    try:
        node = _run(_play(lockstep_run['bag'], lockstep=True, start_delay=0.2))
    finally:
        echo.close()
    tally = node.lockstep_result
    assert tally['answered'] == SAMPLES
    # sample 0 has angular_velocity.x = 0, so its command is unchanged
    assert tally['identical'] == 1 and tally['different'] == SAMPLES - 1
    assert tally['first_difference_stamp_ns'] == T0_NS + 10_000_000
    assert node.exit_code == 1


def test_lockstep_bag_from_a_late_recorder(lockstep_run, tmp_path):
    """Samples the recorder missed in part (no joint state, no command) do not fail the replay."""
    reader = open_reader(lockstep_run['bag'])
    try:
        first = T0_NS + 3 * 10_000_000
        kept = [(c.topic, t, bytes(raw), c.msgtype) for c, t, raw in reader.messages()
                if c.topic == '/imu/data' or header_stamp_ns(raw) >= first]
    finally:
        reader.close()
    bag = write_bag(tmp_path / 'late', kept)
    echo = Echo()
    try:
        start = time.monotonic()
        node = _run(_play(bag, lockstep=True, start_delay=0.2))
        elapsed = time.monotonic() - start
    finally:
        echo.close()
    tally = node.lockstep_result
    assert tally['samples'] == SAMPLES and tally['unanswered_unrecorded'] == 3
    assert tally['identical'] == SAMPLES - 3 and tally['missing'] == 0
    assert node.exit_code == 0
    assert elapsed < 10.0  # three short waits, not three lockstep timeouts


def test_cli_bad_parameter(timed_bag):
    result = run_tool('bag_player', timed_bag['mcap'], '--rate', 0)
    assert result.returncode == 2
    assert 'rate' in result.stderr and 'Traceback' not in result.stderr


# -- realtime and hardware bags ---------------------------------------------------------------

RT_SAMPLES = 100               # sensor samples in a realtime bag, one every RT_PERIOD
RT_PERIOD = 10_000_000         # [ns]
RECORDED_LOG = 'recorded by the realtime run: sample 42'
RECORDED_NODE = '/recorded_sim_node'


def _internal(topic, ns, **fields):
    """Return ``(topic, log_ns, raw, msgtype)`` of a ROS-internal message (rosbags' CDR)."""
    store = typestore()
    msgtype = {'/rosout': 'rcl_interfaces/msg/Log',
               '/parameter_events': 'rcl_interfaces/msg/ParameterEvent'}[topic]
    t = store.types['builtin_interfaces/msg/Time'](sec=ns // 10 ** 9, nanosec=ns % 10 ** 9)
    if topic == '/rosout':
        msg = store.types[msgtype](stamp=t, level=20, file='', function='', line=0, **fields)
    else:
        msg = store.types[msgtype](stamp=t, new_parameters=[], changed_parameters=[],
                                   deleted_parameters=[], **fields)
    return topic, ns, bytes(store.serialize_cdr(msg, msgtype)), msgtype


def _diagnostics(ns, name, **values):
    diag = DiagnosticArray()
    diag.header.stamp = stamp(ns)
    diag.status.append(DiagnosticStatus(name=name, level=DiagnosticStatus.OK, message='ok',
                                        values=[KeyValue(key=k, value=v)
                                                for k, v in values.items()]))
    return diag


def _realtime_run(kind):
    """
    Return the messages of a bag as a realtime or hardware run leaves it.

    ``declared``: complete and one command per sample, but the sim's diagnostics say
    ``mode realtime`` (and carry the recorded /rosout, /parameter_events and a hidden topic);
    ``sync_latest``: the same, the controller's diagnostics say ``sync latest``; ``lossy``:
    the recorder started after the controller (commands of samples it lacks) and lost one
    odometry later; ``skipped``: the controller did not answer three samples; ``twice``: one
    sample answered twice; ``hardware``: no /clock, odometry at 20 Hz with its own stamps.
    """
    out = []
    for k in range(RT_SAMPLES):
        ns = T0_NS + k * RT_PERIOD
        if kind != 'hardware':
            out.append(('/clock', ns, Clock(clock=stamp(ns))))
        if not (kind == 'lossy' and k < 5):
            out += [('/imu/data', ns + 1000, _imu(k, ns)),
                    ('/joint_states', ns + 2000, _joints(ns, 0.001 * k))]
            if kind == 'hardware':
                if k % 5 == 0:
                    out.append(('/odom', ns + 3_000_000, _odom(k, ns + 3_000_000)))
            elif not (kind == 'lossy' and k == 50):
                out.append(('/odom', ns + 1500, _odom(k, ns)))
        if not (kind == 'skipped' and k in (30, 31, 60)):
            cmd = _joints(ns, 0.0)
            out.append(('/moto/command', ns + 5_000_000, cmd))
            if kind == 'twice' and k == 40:
                out.append(('/moto/command', ns + 6_000_000, cmd))
        if k % 10 == 0 and kind in ('declared', 'sync_latest'):
            out.append(('/diagnostics', ns + 10, _diagnostics(
                ns, 'sim_node: plant', mode='realtime' if kind == 'declared' else 'lockstep')))
            out.append(('/diagnostics', ns + 20, _diagnostics(
                ns, 'controller_node: control',
                sync='latest' if kind == 'sync_latest' else 'exact')))
    if kind == 'declared':
        for k in (0, 42, 99):
            ns = T0_NS + k * RT_PERIOD + 100
            out.append(_internal('/rosout', ns, name=RECORDED_NODE.lstrip('/'),
                                 msg=RECORDED_LOG if k == 42 else f'recorded: sample {k}'))
            out.append(_internal('/parameter_events', ns, node=RECORDED_NODE))
            raw, msgtype = serialize(_imu(k, ns))
            out.append(('/_hidden/imu', ns, raw, msgtype))
    return out


@pytest.fixture(scope='module')
def realtime_bags(tmp_path_factory):
    """Write one bag of each :func:`_realtime_run` kind."""
    root = tmp_path_factory.mktemp('realtime')
    return {kind: write_bag(root / kind, _realtime_run(kind), latched=('/rosout',))
            for kind in ('declared', 'sync_latest', 'lossy', 'skipped', 'twice', 'hardware')}


@pytest.mark.parametrize('kind, reason', [
    ('declared', 'sim_node ran in mode realtime'),
    ('sync_latest', 'controller_node ran with sync latest'),
    ('lossy', '6 of 100 recorded /moto/command answer sensor samples the bag does not hold'),
    ('skipped', '3 sensor samples between the first and the last recorded command got none'),
    ('twice', '1 sensor samples were answered more than once'),
    ('hardware', 'the bag has no /clock'),
])
def test_cli_lockstep_refuses_a_realtime_bag_at_once(realtime_bags, kind, reason):
    start = time.monotonic()
    # waits far longer than any start-up: a refusal after a wait could not pass, however
    # loaded the machine is
    result = run_tool('bag_player', realtime_bags[kind], '--lockstep', '--ros-args', '-p',
                      'wait_timeout:=120.0', '-p', 'lockstep_timeout:=120.0', timeout=200)
    elapsed = time.monotonic() - start
    assert result.returncode == 2, result.stderr
    lines = [line for line in (result.stdout + result.stderr).splitlines() if line.strip()]
    assert len(lines) == 1, lines
    assert lines[0].startswith('bag_player: error: ') and 'cannot be replayed in lockstep' \
        in lines[0] and 'replay it timed' in lines[0], lines[0]
    assert reason in lines[0], lines[0]
    # refused before any wait: neither the lockstep timeout nor the wait for a controller
    assert elapsed < 60.0, elapsed


def test_cli_lockstep_check_can_be_skipped(realtime_bags):
    """``--no-lockstep-check`` replays anyway: here it gets as far as waiting for a controller."""
    result = run_tool('bag_player', realtime_bags['skipped'], '--lockstep', '--no-lockstep-check',
                      '--ros-args', '-p', 'wait_timeout:=0.5')
    assert result.returncode == 2, result.stderr
    assert 'no controller' in result.stderr and 'cannot be replayed' not in result.stderr


def _recorded_rosout(sub):
    with sub.lock:
        return [m.msg for _, m in sub.got['/rosout'] if m.name == RECORDED_NODE.lstrip('/')]


def test_timed_replay_of_a_realtime_bag_skips_ros_internal_topics(realtime_bags):
    topics = {'/imu/data': Imu, '/odom': Odometry, '/joint_states': JointState,
              '/moto/command': JointState, '/diagnostics': DiagnosticArray, '/rosout': Log,
              '/parameter_events': ParameterEvent, '/_hidden/imu': Imu}
    sub = Collector(topics)
    try:
        node = _run(_play(realtime_bags['declared'], rate=5.0, wait_for_subscribers=1,
                          start_delay=0.3))
        assert node.exit_code == 0
        assert wait_for(lambda: sub.count('/imu/data') == RT_SAMPLES
                        and sub.count('/moto/command') == RT_SAMPLES, 5.0)
        time.sleep(0.3)
        with sub.lock:
            events = [m.node for _, m in sub.got['/parameter_events']]
        assert sub.count('/diagnostics') == 20 and sub.count('/_hidden/imu') == 0
    finally:
        sub.close()
    # real nodes (the player among them) publish /rosout and /parameter_events: none of the
    # recorded content arrives
    assert _recorded_rosout(sub) == [] and RECORDED_NODE not in events
    assert set(node.published) == {'/imu/data', '/odom', '/joint_states', '/moto/command',
                                   '/diagnostics'}


def test_timed_replay_of_internal_topics_when_named(realtime_bags):
    sub = Collector({'/imu/data': Imu, '/rosout': Log})
    try:
        node = _run(_play(realtime_bags['declared'], rate=5.0, topics=['/imu/data', '/rosout'],
                          wait_for_subscribers=1, start_delay=0.3))
        assert node.exit_code == 0
        assert wait_for(lambda: len(_recorded_rosout(sub)) == 3, 5.0), _recorded_rosout(sub)
    finally:
        sub.close()
    assert RECORDED_LOG in _recorded_rosout(sub)
    assert node.published == {'/imu/data': RT_SAMPLES, '/rosout': 3}
