"""
moto_sim_node.bag without DDS: the writer's chunks and splits, types, stamps, QoS helpers.

Every bag written here is read back by rosbags and by mcap (an independent reader).
"""

from helpers.bags import qos, serialize
from helpers.ros import stamp
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from moto_sim_node.bag.errors import BagError
from moto_sim_node.bag.player import publisher_qos
from moto_sim_node.bag.reader import open_reader
from moto_sim_node.bag.recorder import qos_to_rosbags, subscription_qos
from moto_sim_node.bag.typesys import has_header, header_stamp_ns, message_definition, typestore
from moto_sim_node.bag.writer import BagWriter
from moto_sim_node.runtime.cli import split_ros_args
from moto_sim_node.runtime.qos import LATCHED_QOS, SENSOR_QOS
import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu
import yaml

IMU = 'sensor_msgs/msg/Imu'


def _imu_bytes(i):
    msg = Imu()
    msg.header.stamp = stamp(i * 10 ** 9)
    msg.header.frame_id = 'imu_link'
    return serialize(msg)[0]


def _write(path, n, period=10_000_000, **kwargs):
    writer = BagWriter(path, **kwargs)
    writer.create()
    msgdef, rihs01 = message_definition(IMU)
    conn = writer.add_connection('/imu/data', IMU, msgdef=msgdef, rihs01=rihs01,
                                 offered_qos_profiles=[qos()])
    for i in range(n):
        writer.write(conn, 10 ** 9 + i * period, _imu_bytes(i))
    writer.close()
    return writer


def _read_rosbags(path):
    reader = open_reader(path)
    store = typestore()
    try:
        return [store.deserialize_cdr(raw, c.msgtype).header.stamp.sec
                for c, _, raw in reader.messages()]
    finally:
        reader.close()


def test_chunk_size_is_honoured(tmp_path):
    _write(tmp_path / 'bag', 500, chunk_size=4096)
    (path,) = (tmp_path / 'bag').glob('*.mcap')
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        chunks = reader.get_summary().chunk_indexes
        seqs = [m.header.stamp.sec for _, _, _, m in reader.iter_decoded_messages()]
    size = len(_imu_bytes(0)) + 31  # message record overhead
    assert len(chunks) >= 500 * size // (4096 + size)
    assert all(c.uncompressed_size < 4096 + size + 4096 for c in chunks[1:])
    assert seqs == list(range(500))
    assert _read_rosbags(tmp_path / 'bag') == list(range(500))


def test_chunk_size_out_of_range(tmp_path):
    with pytest.raises(BagError, match='chunk_size'):
        BagWriter(tmp_path / 'bag', chunk_size=2 ** 21)


def test_flush_chunk_puts_messages_on_disk(tmp_path):
    writer = BagWriter(tmp_path / 'bag')
    writer.create()
    msgdef, rihs01 = message_definition(IMU)
    conn = writer.add_connection('/imu/data', IMU, msgdef=msgdef, rihs01=rihs01)
    for i in range(10):
        writer.write(conn, 10 ** 9 + i, _imu_bytes(i))
    (path,) = (tmp_path / 'bag').glob('*.mcap')
    before = path.stat().st_size
    assert writer.flush_chunk() == 10
    assert path.stat().st_size > before + 10 * len(_imu_bytes(0))
    assert writer.flush_chunk() == 0
    writer.close()


def test_split_by_size(tmp_path):
    writer = _write(tmp_path / 'bag', 400, chunk_size=4096, max_file_size=30_000)
    meta = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    assert len(info['relative_file_paths']) == len(writer.files) >= 3
    assert info['relative_file_paths'][0] == 'bag_0.mcap'
    assert sum(f['message_count'] for f in info['files']) == info['message_count'] == 400
    for f in info['files'][:-1]:
        assert (tmp_path / 'bag' / f['path']).stat().st_size < 30_000 + 2 * 4096 + 4096
    assert _read_rosbags(tmp_path / 'bag') == list(range(400))
    # every file stands alone for an MCAP reader (schemas and channels repeated)
    total = 0
    for name in info['relative_file_paths']:
        with open(tmp_path / 'bag' / name, 'rb') as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            total += sum(1 for _ in reader.iter_decoded_messages())
    assert total == 400


def test_split_by_duration(tmp_path):
    _write(tmp_path / 'bag', 300, period=10_000_000, max_file_duration=1_000_000_000)
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']
    assert [f['message_count'] for f in info['files']] == [100, 100, 100]
    assert info['duration']['nanoseconds'] == 299 * 10_000_000
    assert _read_rosbags(tmp_path / 'bag') == list(range(300))


def test_zstd_chunks(tmp_path):
    _write(tmp_path / 'bag', 200, compression='zstd')
    (path,) = (tmp_path / 'bag').glob('*.mcap')
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert {c.compression for c in reader.get_summary().chunk_indexes} == {'zstd'}
        assert sum(1 for _ in reader.iter_decoded_messages()) == 200
    assert _read_rosbags(tmp_path / 'bag') == list(range(200))


def test_writer_refuses_an_existing_bag(tmp_path):
    (tmp_path / 'bag').mkdir()
    with pytest.raises(BagError, match='exists already'):
        BagWriter(tmp_path / 'bag').create()


def test_message_definition_from_share_dir(tmp_path, monkeypatch):
    share = tmp_path / 'share' / 'moto_test_msgs' / 'msg'
    share.mkdir(parents=True)
    (share / 'Sample.msg').write_text('std_msgs/Header header\nmoto_test_msgs/Part part\n')
    (share / 'Part.msg').write_text('float64 value # [m]\n')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    msgdef, rihs01 = message_definition('moto_test_msgs/msg/Sample')
    assert 'MSG: moto_test_msgs/Part' in msgdef and 'float64 value' in msgdef
    assert rihs01.startswith('RIHS01_') and len(rihs01) == 7 + 64
    assert has_header('moto_test_msgs/msg/Sample')
    with pytest.raises(BagError, match='unknown message type'):
        message_definition('moto_test_msgs/msg/Missing')


def test_jazzy_type_hashes_match_rosidl():
    # RIHS01 values as rmw reports them for these publishers on Jazzy
    assert message_definition(IMU)[1] == (
        'RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b')
    assert message_definition('nav_msgs/msg/Path')[1] == (
        'RIHS01_1957a5bb3cee5da65c4e52e52b65a93df227efce4c20f8458b36e73066ca334b')


def test_header_stamp_from_cdr():
    assert header_stamp_ns(_imu_bytes(7)) == 7 * 10 ** 9
    assert header_stamp_ns(b'\x00\x01') is None
    assert has_header(IMU) and not has_header('rosgraph_msgs/msg/Clock')


def test_qos_adaptation():
    best_effort = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
    sub = subscription_qos([SENSOR_QOS, best_effort])
    assert sub.reliability == ReliabilityPolicy.BEST_EFFORT  # or it would not match
    assert sub.history == HistoryPolicy.KEEP_ALL
    assert subscription_qos([SENSOR_QOS]).reliability == ReliabilityPolicy.RELIABLE
    assert subscription_qos([LATCHED_QOS]).durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert subscription_qos([LATCHED_QOS, SENSOR_QOS]).durability == DurabilityPolicy.VOLATILE
    stored = qos_to_rosbags(LATCHED_QOS)
    assert stored.durability.name == 'TRANSIENT_LOCAL' and stored.depth == 1
    assert stored.deadline == (0, 0)  # unset here; endpoint infos report infinite
    replay = publisher_qos([stored])
    assert replay.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert replay.reliability == ReliabilityPolicy.RELIABLE
    assert publisher_qos([qos(reliable=False)]).reliability == ReliabilityPolicy.BEST_EFFORT
    assert publisher_qos([]).history == HistoryPolicy.KEEP_ALL


def test_split_ros_args():
    own, ros = split_ros_args(['prog', 'bag', '--remap', '/a:=/b', '--ros-args', '-p', 'x:=1'])
    assert own == ['prog', 'bag', '--remap', '/a:=/b']
    assert ros == ['prog', '--ros-args', '-p', 'x:=1']
