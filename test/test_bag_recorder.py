"""
bag_recorder as a user runs it (a subprocess), against publishers on real DDS.

- zero loss: N messages per topic published at full rate, N recorded, for every topic;
- the bag reads back, every message decoding, with rosbags AND with mcap-ros2-support from the
  schemas embedded in the file (what Foxglove does);
- metadata.yaml is a Jazzy rosbag2 one (version 9, mcap, cdr, QoS profiles, type hashes that
  match the publishers' RIHS01);
- SIGINT and SIGTERM close the bag; topic selection and topics that appear mid-run;
- sim time: no message is stamped 0 or with the system time;
- SIGKILL: every chunk written before it is read back by mcap's reader without a summary, and
  ``--recover`` rewrites them into a closed bag.
"""

import re
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from helpers.ros import RosNode, run_tool, stamp, start_tool, wait_for
from mcap.exceptions import McapError
from mcap.reader import make_reader, NonSeekingReader
from mcap_ros2.decoder import DecoderFactory
from moto_sim_node.bag.errors import BagError
from moto_sim_node.bag.reader import open_reader
from moto_sim_node.bag.typesys import typestore
from moto_sim_node.runtime.qos import CLOCK_QOS, DIAGNOSTICS_QOS, LATCHED_QOS, SENSOR_QOS
from nav_msgs.msg import Odometry, Path as PathMsg
import pytest
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
import yaml

#: the module's fixtures start the ROS processes its tests talk to
pytestmark = pytest.mark.ros_domain('module')

N = 3000  # messages per sensor topic in the zero-loss run
SENSORS = {'/imu/data': Imu, '/odom': Odometry, '/joint_states': JointState}
MCAP_MAGIC = b'\x89MCAP0\r\n'


def _stop(proc, sig, timeout=20.0):
    proc.send_signal(sig)
    return proc.wait(timeout=timeout)


def _wait_subscribed(pubs, count=1, timeout=20.0):
    ok = wait_for(lambda: all(p.get_subscription_count() >= count for p in pubs), timeout)
    assert ok, 'the recorder did not subscribe in time'


def _wait_written(log, counts=None, held=None, timeout=20.0):
    """
    Wait until the recorder's latest status line shows ``counts`` written, or ``held``.

    The recorder's own count (``--status-period``): every message is in the bag writer, which
    is more than acknowledged by DDS (an acknowledgement waits for the writer's next
    heartbeat, about every 3 s).

    :param counts: ``{topic: messages}``
    :param held: messages held waiting for the first /clock
    """
    def shown():
        text = log.read_text()
        lines = [ln for ln in text[:text.rfind('\n') + 1].splitlines() if ' msgs (' in ln]
        if not lines:
            return False
        last = lines[-1]
        if held is not None and f', {held} held waiting for /clock' not in last:
            return False
        return all(re.search(rf'[:,] {re.escape(t)} {n}(,|$)', last)
                   for t, n in (counts or {}).items())
    assert wait_for(shown, timeout, period=0.02), log.read_text()[-2000:]


def _message(cls, i, k):
    msg = cls()
    msg.header.stamp.sec, msg.header.stamp.nanosec = i, k
    if cls is JointState:
        msg.name = ['steering', 'front_wheel', 'rear_wheel']
        msg.position = [0.1 * i, 0.0, 0.0]
        msg.velocity = [0.0, 16.0, float(i)]
    return msg


@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    """Record a full-rate burst and a latched path, then stop the recorder with SIGINT."""
    root = tmp_path_factory.mktemp('rec')
    bag = root / 'bag'
    proc = start_tool('bag_recorder', '-o', bag, '--status-period', '0.5',
                      '--chunk-duration', '0.2', log=root / 'recorder.log')
    ros = RosNode('zero_loss_publisher')
    try:
        node = ros.node
        pubs = {t: node.create_publisher(cls, t, SENSOR_QOS) for t, cls in SENSORS.items()}
        path_pub = node.create_publisher(PathMsg, '/moto/reference_path', LATCHED_QOS)
        path = PathMsg()
        path.header.frame_id = 'odom'
        path_pub.publish(path)  # before the recorder subscribes: latched
        diag_pub = node.create_publisher(DiagnosticArray, '/diagnostics', DIAGNOSTICS_QOS)
        _wait_subscribed([*pubs.values(), path_pub, diag_pub])
        start = time.perf_counter()
        for i in range(N):
            for k, (topic, pub) in enumerate(pubs.items()):
                pub.publish(_message(SENSORS[topic], i, k))
            if i % 100 == 0:
                diag = DiagnosticArray()
                diag.header.stamp = stamp(i)
                diag.status = [DiagnosticStatus(name='test', message=f'sample {i}')]
                diag_pub.publish(diag)
        publish_time = time.perf_counter() - start
        _wait_written(root / 'recorder.log', {**dict.fromkeys(SENSORS, N),
                                              '/diagnostics': (N + 99) // 100}, timeout=30.0)
        endpoint_hashes = {t: str(node.get_publishers_info_by_topic(t)[0].topic_type_hash)
                           for t in [*SENSORS, '/moto/reference_path', '/diagnostics']}
        returncode = _stop(proc, signal.SIGINT)
    finally:
        ros.close()
        if proc.poll() is None:
            proc.kill()
    log = (root / 'recorder.log').read_text()
    return {'bag': bag, 'returncode': returncode, 'log': log, 'hashes': endpoint_hashes,
            'rate': 3 * N / publish_time, 'diagnostics': (N + 99) // 100}


def test_sigint_closes_cleanly(recording):
    assert recording['returncode'] == 0, recording['log']
    assert (recording['bag'] / 'metadata.yaml').is_file()
    assert 'closed' in recording['log']
    assert ' msgs (' in recording['log'], 'no status line with message counts'


def test_zero_loss_at_full_rate(recording):
    print(f"published {recording['rate']:.0f} msg/s")
    meta = yaml.safe_load((recording['bag'] / 'metadata.yaml').read_text())
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['rosbag2_bagfile_information']['topics_with_message_count']}
    for topic in SENSORS:
        assert counts[topic] == N, (topic, counts)
    assert counts['/diagnostics'] == recording['diagnostics']
    assert counts['/moto/reference_path'] == 1


def test_metadata_is_jazzy_rosbag2(recording):
    bag = recording['bag']
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9
    assert info['storage_identifier'] == 'mcap'
    assert info['ros_distro'] == 'jazzy'
    assert info['compression_mode'] == '' and info['compression_format'] == ''
    assert info['relative_file_paths'] == [f['path'] for f in info['files']]
    for f in info['files']:
        assert (bag / f['path']).is_file()
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert info['message_count'] == sum(t['message_count'] for t in topics.values())
    assert info['duration']['nanoseconds'] > 0
    assert info['starting_time']['nanoseconds_since_epoch'] > 1.6e18  # system time
    assert float(info['custom_data']['wall_time_s']) > 0.0
    expected_types = {'/imu/data': 'sensor_msgs/msg/Imu', '/odom': 'nav_msgs/msg/Odometry',
                      '/joint_states': 'sensor_msgs/msg/JointState',
                      '/moto/reference_path': 'nav_msgs/msg/Path',
                      '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'}
    store = typestore()
    for topic, msgtype in expected_types.items():
        meta = topics[topic]['topic_metadata']
        assert meta['type'] == msgtype
        assert meta['serialization_format'] == 'cdr'
        assert meta['type_description_hash'] == recording['hashes'][topic]
        assert meta['type_description_hash'] == store.hash_rihs01(msgtype)
        profiles = meta['offered_qos_profiles']
        assert isinstance(profiles, list) and len(profiles) == 1
        qos = profiles[0]
        assert set(qos) == {'history', 'depth', 'reliability', 'durability', 'deadline',
                            'lifespan', 'liveliness', 'liveliness_lease_duration',
                            'avoid_ros_namespace_conventions'}
        assert qos['reliability'] == 'reliable'
        want = 'transient_local' if topic == '/moto/reference_path' else 'volatile'
        assert qos['durability'] == want
        assert qos['deadline'] == {'sec': 9223372036, 'nsec': 854775807}


def test_roundtrip_rosbags(recording):
    reader = open_reader(recording['bag'])
    store = typestore()
    seen = {t: [] for t in SENSORS}
    last = 0
    try:
        for conn, log, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            assert log >= last
            last = log
            if conn.topic in seen:
                seen[conn.topic].append((msg.header.stamp.sec, msg.header.stamp.nanosec))
            if conn.topic == '/joint_states':
                assert list(msg.velocity) == [0.0, 16.0, float(msg.header.stamp.sec)]
    finally:
        reader.close()
    for k, topic in enumerate(SENSORS):
        assert seen[topic] == [(i, k) for i in range(N)], topic


def test_roundtrip_mcap_ros2_from_embedded_schemas(recording):
    """Decode every message with mcap-ros2-support, from the schemas in the file only."""
    (path,) = recording['bag'].glob('*.mcap')
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        assert header.profile == 'ros2'
        assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
        names = {s.name for s in summary.schemas.values()}
        assert {'sensor_msgs/msg/Imu', 'nav_msgs/msg/Odometry', 'nav_msgs/msg/Path'} <= names
        for channel in summary.channels.values():
            assert channel.message_encoding == 'cdr'
            assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
            assert 'reliability: reliable' in channel.metadata['offered_qos_profiles']
        counts = {}
        for _, channel, message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic in SENSORS:
                assert decoded.header.stamp.sec == counts[channel.topic] - 1
        assert summary.statistics.message_count == sum(counts.values())
    for topic in SENSORS:
        assert counts[topic] == N


def test_sigterm_topic_selection_and_late_topic(tmp_path):
    bag = tmp_path / 'bag'
    proc = start_tool('bag_recorder', '/imu/data', 'late', '-o', bag, '--status-period', '0.05',
                      '--discovery-period', '0.1', log=tmp_path / 'recorder.log')
    ros = RosNode('selection_publisher')
    try:
        node = ros.node
        imu = node.create_publisher(Imu, '/imu/data', SENSOR_QOS)
        odom = node.create_publisher(Odometry, '/odom', SENSOR_QOS)
        _wait_subscribed([imu])
        for i in range(200):
            imu.publish(_message(Imu, i, 0))
            odom.publish(_message(Odometry, i, 0))
        late = node.create_publisher(JointState, '/late', SENSOR_QOS)  # appears mid-run
        _wait_subscribed([late])
        for i in range(100):
            late.publish(_message(JointState, i, 0))
        _wait_written(tmp_path / 'recorder.log', {'/imu/data': 200, '/late': 100})
        assert odom.get_subscription_count() == 0
        returncode = _stop(proc, signal.SIGTERM)
    finally:
        ros.close()
        if proc.poll() is None:
            proc.kill()
    assert returncode == 0, (tmp_path / 'recorder.log').read_text()
    reader = open_reader(bag)
    try:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts == {'/imu/data': 200, '/late': 100}
    finally:
        reader.close()


def test_sim_time_nothing_stamped_zero(tmp_path):
    """Under use_sim_time, messages before the first /clock get its time; then sim time."""
    t_clock = 100 * 10 ** 9
    bag = tmp_path / 'bag'
    proc = start_tool('bag_recorder', '/imu/data', '-o', bag, '--use-sim-time',
                      '--status-period', '0.05', log=tmp_path / 'recorder.log')
    ros = RosNode('sim_time_publisher')
    try:
        node = ros.node
        imu = node.create_publisher(Imu, '/imu/data', SENSOR_QOS)
        clock = node.create_publisher(Clock, '/clock', CLOCK_QOS)
        _wait_subscribed([imu, clock])
        for i in range(50):
            imu.publish(_message(Imu, i, 0))
        _wait_written(tmp_path / 'recorder.log', held=50)   # no clock yet: all 50 held
        for i in range(100):
            clock.publish(Clock(clock=stamp(t_clock + i * 10_000_000)))
            time.sleep(0.002)
            imu.publish(_message(Imu, 50 + i, 0))
        _wait_written(tmp_path / 'recorder.log', {'/imu/data': 150})
        returncode = _stop(proc, signal.SIGINT)
    finally:
        ros.close()
        if proc.poll() is None:
            proc.kill()
    log = (tmp_path / 'recorder.log').read_text()
    assert returncode == 0, log
    reader = open_reader(bag)
    try:
        logs = [t for _, t, _ in reader.messages()]
    finally:
        reader.close()
    assert len(logs) == 150
    assert logs == sorted(logs)
    held = set(logs[:50])
    assert len(held) == 1, 'held messages get one stamp, the first clock'
    assert t_clock <= min(logs) and max(logs) <= t_clock + 10 ** 9, (min(logs), max(logs))
    assert 'before it' in log and 'no /clock arrived' not in log


def test_sim_time_clock_at_zero(tmp_path):
    """A /clock of 0 s (a sim starting at t = 0, waiting for its first command) is a clock."""
    bag = tmp_path / 'bag'
    proc = start_tool('bag_recorder', '/imu/data', '-o', bag, '--use-sim-time',
                      '--status-period', '0.05', log=tmp_path / 'recorder.log')
    ros = RosNode('clock_zero_publisher')
    try:
        imu = ros.node.create_publisher(Imu, '/imu/data', SENSOR_QOS)
        clock = ros.node.create_publisher(Clock, '/clock', CLOCK_QOS)
        _wait_subscribed([imu])
        _wait_subscribed([clock], count=2)  # the time source's and the recorder's own
        for i in range(30):
            clock.publish(Clock(clock=stamp(0)))
            time.sleep(0.005)
            imu.publish(_message(Imu, i, 0))
        _wait_written(tmp_path / 'recorder.log', {'/imu/data': 30})
        returncode = _stop(proc, signal.SIGINT)
    finally:
        ros.close()
        if proc.poll() is None:
            proc.kill()
    log = (tmp_path / 'recorder.log').read_text()
    assert returncode == 0, log
    assert 'no /clock arrived' not in log
    reader = open_reader(bag)
    try:
        assert [t for _, t, _ in reader.messages()] == [0] * 30
    finally:
        reader.close()


def _decode_unfinished(path):
    """Read an MCAP file without summary with mcap's non-seeking reader; return the messages."""
    decoded = []
    error = None
    with open(path, 'rb') as f:
        reader = NonSeekingReader(f, decoder_factories=[DecoderFactory()])
        try:
            for _, channel, message, msg in reader.iter_decoded_messages(log_time_order=False):
                decoded.append((channel.topic, message.log_time, msg.header.stamp.sec))
        except (McapError, EOFError, ValueError) as err:
            error = err
    return decoded, error


def test_sigkill_keeps_every_written_chunk(tmp_path):
    bag = tmp_path / 'bag'
    chunk_duration = 0.2
    proc = start_tool('bag_recorder', '/imu/data', '-o', bag, '--chunk-size', '4096',
                      '--chunk-duration', chunk_duration, '--status-period', '0',
                      log=tmp_path / 'recorder.log')
    ros = RosNode('sigkill_publisher')
    rate = 1000.0
    try:
        imu = ros.node.create_publisher(Imu, '/imu/data', SENSOR_QOS)
        _wait_subscribed([imu])
        start = time.monotonic()
        published = 0
        while time.monotonic() - start < 1.5:
            imu.publish(_message(Imu, published, 0))
            published += 1
            time.sleep(1.0 / rate)
        achieved = published / (time.monotonic() - start)
        proc.send_signal(signal.SIGKILL)  # while messages still flow
        proc.wait(timeout=10.0)
    finally:
        ros.close()
        if proc.poll() is None:
            proc.kill()
    assert not (bag / 'metadata.yaml').exists()
    (path,) = bag.glob('*.mcap')
    data = path.read_bytes()
    assert not data.endswith(MCAP_MAGIC), 'a killed recorder cannot have written the footer'
    with open(path, 'rb') as f, pytest.raises(Exception):
        make_reader(f).get_summary()

    decoded, _ = _decode_unfinished(path)
    seqs = [sec for _, _, sec in decoded]
    assert seqs == list(range(len(seqs))), 'recovered messages are a gap-free prefix'
    # lost: at most the open chunk, i.e. the last chunk_duration (plus slack for scheduling)
    lost = published - len(seqs)
    print(f'published {published} at {achieved:.0f}/s, {len(seqs)} recovered, {lost} lost')
    assert lost <= achieved * (chunk_duration + 0.5), (published, len(seqs), achieved)
    assert len(seqs) > published / 2

    # an unclosed bag gets a clear error, and --recover makes a closed one
    with pytest.raises(BagError, match='--recover'):
        open_reader(bag)
    result = run_tool('bag_recorder', '--recover', bag, '-o', tmp_path / 'recovered')
    assert result.returncode == 0, result.stderr
    reader = open_reader(tmp_path / 'recovered')
    store = typestore()
    try:
        again = [store.deserialize_cdr(raw, c.msgtype).header.stamp.sec
                 for c, _, raw in reader.messages()]
        assert reader.connections[0].digest == store.hash_rihs01('sensor_msgs/msg/Imu')
    finally:
        reader.close()
    assert again == seqs


def test_bad_output_directory_is_a_clear_error(tmp_path):
    (tmp_path / 'exists').mkdir()
    result = run_tool('bag_recorder', '-o', tmp_path / 'exists', timeout=30)
    assert result.returncode == 2
    assert 'exists already' in result.stderr and 'Traceback' not in result.stderr


def test_recover_nothing_is_a_clear_error(tmp_path):
    result = run_tool('bag_recorder', '--recover', tmp_path)
    assert result.returncode == 2
    assert 'nothing to recover' in result.stderr


def test_bad_parameter_is_a_clear_error(tmp_path):
    result = run_tool('bag_recorder', '-o', tmp_path / 'bag', '--chunk-size', 10, timeout=30)
    assert result.returncode == 2
    assert 'chunk_size' in result.stderr and 'Traceback' not in result.stderr
    assert not (tmp_path / 'bag').exists()


def test_sim_time_recorded_clock_sets_the_log_time(tmp_path):
    """
    Recording /clock under sim time: each /clock is logged at its own time, one reader.

    The recorder's /clock subscription for the log time gives way to the recording one
    (the sim then delivers each /clock to one reader fewer).
    """
    t_clock = 50 * 10 ** 9
    bag = tmp_path / 'bag'
    proc = start_tool('bag_recorder', '/imu/data', '/clock', '-o', bag, '--use-sim-time',
                      '--status-period', '0.05', log=tmp_path / 'recorder.log')
    ros = RosNode('clock_recorded_publisher')
    try:
        imu = ros.node.create_publisher(Imu, '/imu/data', SENSOR_QOS)
        clock = ros.node.create_publisher(Clock, '/clock', CLOCK_QOS)
        _wait_subscribed([imu])
        log = tmp_path / 'recorder.log'
        assert wait_for(lambda: 'subscribed /clock' in log.read_text(), 20.0), log.read_text()
        # the time source's and the recording one; the log-time one was destroyed
        assert wait_for(lambda: clock.get_subscription_count() == 2, 10.0)
        time.sleep(0.5)
        assert clock.get_subscription_count() == 2
        for i in range(40):
            clock.publish(Clock(clock=stamp(t_clock + i * 10_000_000)))
            time.sleep(0.01)
            imu.publish(_message(Imu, i, 0))
        _wait_written(log, {'/imu/data': 40, '/clock': 40})
        returncode = _stop(proc, signal.SIGINT)
    finally:
        ros.close()
        if proc.poll() is None:
            proc.kill()
    log = (tmp_path / 'recorder.log').read_text()
    assert returncode == 0, log
    reader = open_reader(bag)
    try:
        got = [(c.topic, t, raw) for c, t, raw in reader.messages()]
    finally:
        reader.close()
    clocks = [t for topic, t, _ in got if topic == '/clock']
    assert clocks == [t_clock + i * 10_000_000 for i in range(40)]   # each at its own time
    imus = [(t, deserialize_message(raw, Imu).header.stamp.sec) for topic, t, raw in got
            if topic == '/imu/data']
    assert [i for _, i in imus] == list(range(40))
    # logged at the newest /clock at receipt: never before the one published ahead of it
    # (a delivery that came late, repaired by the reliable protocol, gets a later one)
    assert all(t >= t_clock + i * 10_000_000 for t, i in imus), imus[:6]
