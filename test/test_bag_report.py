"""
bag_report on synthetic bags written with rosbags: known errors, plots, bad inputs.

The circle run (:class:`helpers.bags.CircleRun`) has a cross-track error of exactly 0.5 m
after the first 5 s (2.0 m before), an along-track error of ``R * LEAD`` = 2.0 m, and known
roll, steer and slip maxima.
"""

import json
import math

from helpers.bags import CircleRun, T0_NS, write_bag
from helpers.ros import run_tool, stamp
from moto_sim_node.bag import report as bag_report

from moto_sim_node.bag.errors import BagError
from moto_sim_node.bag.reader import open_reader
import numpy as np
import pytest
from rosgraph_msgs.msg import Clock

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'
#: Chord sagitta of the 2000-vertex reference circle plus float noise [m].
SAGITTA = CircleRun.R * (1 - math.cos(math.pi / 2000)) + 1e-9


@pytest.fixture(scope='module')
def circle_bag(tmp_path_factory):
    run = CircleRun()
    root = tmp_path_factory.mktemp('circle')
    bag = write_bag(root / 'bag', run.messages(), custom={'wall_time_s': 2.5})
    return run, bag


def _pngs(summary):
    return {p.rsplit('/', 1)[-1] for p in summary['plots']}


def test_report_known_errors(circle_bag):
    run, bag = circle_bag
    summary = bag_report.make_report(bag)
    assert summary['path_source'] == 'ground_truth'
    # 2.0 m in the first 5 s is left out: the max after 5 s is the 0.5 m offset
    assert summary['cross_track_error_max_m'] == pytest.approx(0.5, abs=SAGITTA)
    assert summary['cross_track_error_rms_m'] == pytest.approx(0.5, abs=SAGITTA)
    lead = CircleRun.R * CircleRun.LEAD
    assert summary['along_track_error_max_m'] == pytest.approx(lead, abs=1e-3)
    assert summary['along_track_error_rms_m'] == pytest.approx(lead, abs=1e-3)
    # position error: bike on R + 0.5 to the reference point on R, LEAD rad ahead
    R, rb = CircleRun.R, CircleRun.R + 0.5
    pos = np.sqrt(rb * rb + R * R - 2.0 * R * rb * np.cos(CircleRun.LEAD))
    assert summary['position_error_max_m'] == pytest.approx(pos, abs=1e-3)
    assert summary['position_error_rms_m'] == pytest.approx(pos, abs=1e-3)
    assert summary['max_abs_roll_rad'] == pytest.approx(np.max(np.abs(run.roll)), rel=1e-9)
    assert summary['max_abs_steer_rad'] == pytest.approx(np.max(np.abs(run.steer)), rel=1e-9)
    for key, name in (('max_abs_slip_ratio_front', 'slip_ratio_front'),
                      ('max_abs_slip_ratio_rear', 'slip_ratio_rear'),
                      ('max_abs_slip_angle_front_rad', 'slip_angle_front'),
                      ('max_abs_slip_angle_rear_rad', 'slip_angle_rear')):
        assert summary[key] == pytest.approx(np.max(np.abs(run.slip[name])), rel=1e-9), key
    assert summary['fell'] is False and summary['fell_source'] == 'ground_truth'
    assert summary['sim_time_s'] == pytest.approx(CircleRun.DURATION, abs=1e-3)
    assert summary['wall_time_s'] == 2.5
    assert summary['real_time_factor'] == pytest.approx(CircleRun.DURATION / 2.5, rel=1e-3)
    n = len(run.t)
    assert summary['message_counts']['/ground_truth/odom'] == n
    assert summary['message_counts']['/moto/command'] == n

    run_dir = bag.parent
    saved = json.loads((run_dir / 'summary.json').read_text())
    assert saved == json.loads(json.dumps(summary))
    assert _pngs(summary) == {'xy_path.png', 'tracking_error.png', 'roll_steer.png',
                              'speed_tau_dot.png', 'slip.png', 'normal_loads.png',
                              'commands.png'}
    for png in summary['plots']:
        data = open(png, 'rb').read()
        assert data.startswith(PNG_MAGIC) and len(data) > 10_000, png
        assert png.startswith(str(run_dir / 'report'))


@pytest.mark.parametrize('ground_truth', [True, False])
def test_report_reads_controller_quantities(tmp_path, ground_truth):
    """tau_dot and the roll equilibrium come from /moto/controller_state, else diagnostics."""
    run = CircleRun(ground_truth=ground_truth)
    data = bag_report.load_bag(write_bag(tmp_path / 'bag', run.messages()))
    d = bag_report._derive(data)
    t, tau_dot = bag_report.controller_series(data, d, 'tau_dot')
    np.testing.assert_allclose(tau_dot, 0.25 + 0.01 * t, atol=1e-6)
    _, roll_eq = bag_report.controller_series(data, d, 'roll_eq')
    np.testing.assert_allclose(roll_eq, -0.05)
    assert bag_report.controller_series(data, d, 'steer_ref') is None


def test_report_signed_cross_track():
    """The cross-track sign is + left of the path's direction; projections give arc length."""
    line = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    dist, signed, s = bag_report.polyline_errors([[5.0, 1.0], [5.0, -2.0], [11.0, 5.0]], line)
    np.testing.assert_allclose(dist, [1.0, 2.0, 1.0])
    np.testing.assert_allclose(signed, [1.0, -2.0, -1.0])
    np.testing.assert_allclose(s, [5.0, 5.0, 15.0])


def test_report_cli_prints_summary(circle_bag, tmp_path):
    _, bag = circle_bag
    result = run_tool('bag_report', bag, '--out', tmp_path / 'run', '--wall-time', 4.0)
    assert result.returncode == 0, result.stderr
    printed = json.loads(result.stdout)
    assert printed['wall_time_s'] == 4.0
    assert printed['cross_track_error_max_m'] == pytest.approx(0.5, abs=SAGITTA)
    assert (tmp_path / 'run' / 'summary.json').is_file()
    assert len(list((tmp_path / 'run' / 'report').glob('*.png'))) == 7


def test_report_without_ground_truth(tmp_path):
    """A hardware-like bag: path from /odom, roll from the IMU, the fall from diagnostics."""
    run = CircleRun(ground_truth=False, fall_at=8.0)
    bag = write_bag(tmp_path / 'bag', run.messages())
    summary = bag_report.make_report(bag)
    assert summary['path_source'] == 'odom'
    # /odom is offset 1 cm in x from the true path
    assert summary['cross_track_error_max_m'] == pytest.approx(0.5, abs=0.011)
    assert summary['max_abs_roll_rad'] == pytest.approx(np.max(np.abs(run.roll)), rel=1e-6)
    assert summary['max_abs_steer_rad'] == pytest.approx(np.max(np.abs(run.steer)), rel=1e-9)
    assert summary['fell'] is True and summary['fell_source'] == 'diagnostics'
    assert summary['fall_time_s'] == pytest.approx(8.0, abs=0.2)
    for key in ('max_abs_slip_ratio_front', 'max_abs_slip_angle_rear_rad'):
        assert summary[key] is None
    assert any('no ground truth' in w for w in summary['warnings'])
    assert _pngs(summary) == {'xy_path.png', 'tracking_error.png', 'roll_steer.png',
                              'speed_tau_dot.png', 'commands.png'}


def test_report_fall_from_ground_truth(tmp_path):
    run = CircleRun(fall_at=9.0)
    bag = write_bag(tmp_path / 'bag', run.messages())
    summary = bag_report.make_report(bag, plots=False)
    assert summary['fell'] is True
    assert summary['fall_time_s'] == pytest.approx(9.0, abs=1.0 / CircleRun.RATE)
    assert summary['plots'] == []


def test_report_sqlite3_bag(tmp_path):
    run = CircleRun()
    bag = write_bag(tmp_path / 'bag', run.messages(), storage='sqlite3')
    summary = bag_report.make_report(bag, plots=False)
    assert summary['cross_track_error_max_m'] == pytest.approx(0.5, abs=SAGITTA)


def _assert_clean_error(result, *needles):
    assert result.returncode == 2, result.stdout + result.stderr
    assert 'Traceback' not in result.stderr, result.stderr
    assert result.stderr.startswith('bag_report: error:'), result.stderr
    for needle in needles:
        assert needle in result.stderr, result.stderr


def test_report_missing_bag(tmp_path):
    _assert_clean_error(run_tool('bag_report', tmp_path / 'nope'), 'not found',
                        str(tmp_path / 'nope'))


def test_report_not_a_bag(tmp_path):
    (tmp_path / 'empty').mkdir()
    _assert_clean_error(run_tool('bag_report', tmp_path / 'empty'), 'not a rosbag2 directory')


def test_report_truncated_bag(tmp_path, circle_bag):
    _, good = circle_bag
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'metadata.yaml').write_bytes((good / 'metadata.yaml').read_bytes())
    data = (good / 'bag.mcap').read_bytes()
    (bag / 'bag.mcap').write_bytes(data[:len(data) // 2])
    _assert_clean_error(run_tool('bag_report', bag), 'corrupt or truncated')


def test_report_corrupt_metadata(tmp_path, circle_bag):
    _, good = circle_bag
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'bag.mcap').write_bytes((good / 'bag.mcap').read_bytes())
    (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: [not: {valid')
    _assert_clean_error(run_tool('bag_report', bag), 'corrupt or truncated')


def test_report_unclosed_bag(tmp_path):
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'bag_0.mcap').write_bytes(b'\x89MCAP0\r\n')
    _assert_clean_error(run_tool('bag_report', bag), 'no metadata.yaml', '--recover')


def test_report_unknown_message_type(tmp_path):
    bag = write_bag(tmp_path / 'bag', [
        ('/ground_truth/odom', 1, b'\x00\x01\x00\x00\x00\x00\x00\x00', 'moto_msgs/msg/Mystery')])
    _assert_clean_error(run_tool('bag_report', bag), '/ground_truth/odom',
                        'unknown message type', 'moto_msgs/msg/Mystery')


def test_report_nothing_to_report(tmp_path):
    bag = write_bag(tmp_path / 'bag', [
        ('/chatter', 1, b'\x00\x01\x00\x00\x00\x00\x00\x00', 'moto_msgs/msg/Mystery')])
    _assert_clean_error(run_tool('bag_report', bag), 'nothing to report', '/chatter')


def test_report_clock_only_bag_has_no_plant_data(tmp_path):
    """A bag of /clock alone (a run stopped before sample 0): exit 2, no summary of nulls."""
    bag = write_bag(tmp_path / 'bag', [('/clock', T0_NS + k * 10_000_000, Clock(
        clock=stamp(T0_NS + k * 10_000_000))) for k in range(50)])
    _assert_clean_error(run_tool('bag_report', bag), 'no plant data', '/clock (50)',
                        '/ground_truth/odom')
    assert not (tmp_path / 'summary.json').exists()
    with pytest.raises(BagError, match='no plant data'):
        bag_report.make_report(bag, plots=False)


def test_report_undecodable_message(tmp_path):
    bag = write_bag(tmp_path / 'bag', [
        ('/odom', 1, b'\x00\x01\x00\x00\x01', 'nav_msgs/msg/Odometry')])
    _assert_clean_error(run_tool('bag_report', bag), '/odom', 'does not decode')


def test_open_reader_errors_name_the_problem(tmp_path):
    with pytest.raises(BagError, match='not found'):
        open_reader(tmp_path / 'missing')


def _decoded(msgtype, msg):
    """Return what a bag/cdr.py reader returns, from a message rosbags decoded."""
    if msgtype == 'rosgraph_msgs/msg/Clock':
        return msg.clock.sec * 10 ** 9 + msg.clock.nanosec, ()
    stamp_ns = msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec
    if msgtype == 'sensor_msgs/msg/JointState':
        return stamp_ns, (tuple(msg.name), list(msg.position), list(msg.velocity))
    if msgtype == 'geometry_msgs/msg/PointStamped':
        return stamp_ns, (msg.point.x, msg.point.y, msg.point.z)

    def xyz(v):
        return [v.x, v.y, v.z]
    if msgtype == 'sensor_msgs/msg/Imu':
        o = msg.orientation
        return stamp_ns, (o.x, o.y, o.z, o.w, *msg.orientation_covariance,
                          *xyz(msg.angular_velocity), *msg.angular_velocity_covariance,
                          *xyz(msg.linear_acceleration), *msg.linear_acceleration_covariance)
    p, t = msg.pose.pose, msg.twist.twist
    o = p.orientation
    return stamp_ns, (*xyz(p.position), o.x, o.y, o.z, o.w, *msg.pose.covariance,
                      *xyz(t.linear), *xyz(t.angular), *msg.twist.covariance)


def _read_fast(reader, raw):
    stamp_ns, fields = reader(raw)
    if isinstance(fields, tuple) and len(fields) == 3 and isinstance(fields[0], tuple):
        fields = (fields[0], list(fields[1]), list(fields[2]))     # JointState
    return stamp_ns, fields


def test_cdr_readers_read_what_rosbags_decodes_and_refuse_what_it_refuses(circle_bag):
    """bag/cdr.py: the same fields as rosbags; damaged data refused or read as rosbags reads."""
    import random
    import struct
    from moto_sim_node.bag import cdr
    from moto_sim_node.bag.reader import iter_raw
    from moto_sim_node.bag.typesys import typestore
    _, bag = circle_bag
    store = typestore()
    reader = open_reader(bag)
    try:
        samples = {}
        for conn, _, raw in iter_raw(reader, [c for c in reader.connections
                                              if c.msgtype in cdr.READERS]):
            samples.setdefault(conn.msgtype, []).append(bytes(raw))
    finally:
        reader.close()
    assert set(samples) == {'nav_msgs/msg/Odometry', 'sensor_msgs/msg/Imu',
                            'sensor_msgs/msg/JointState', 'rosgraph_msgs/msg/Clock',
                            'geometry_msgs/msg/PointStamped'}
    rng = random.Random(1)
    for msgtype, raws in samples.items():
        read = cdr.make_reader(msgtype)
        for raw in raws[:50]:
            assert _read_fast(read, raw) == _decoded(msgtype, store.deserialize_cdr(raw, msgtype))
        # big endian: left to rosbags
        msg = store.deserialize_cdr(raws[0], msgtype)
        with pytest.raises(ValueError):
            read(store.serialize_cdr(msg, msgtype, little_endian=False))
        damaged = [raws[0][:n] for n in range(len(raws[0]))] + [raws[0] + bytes(8)]
        for _ in range(300):
            raw = bytearray(rng.choice(raws))
            at = rng.randrange(len(raw) - 3)
            if rng.random() < 0.5:
                raw[at] = rng.randrange(256)
            else:
                raw[at:at + 4] = struct.pack('<I', rng.choice([0, 1, 3, 7, 255, 2 ** 31]))
            damaged.append(bytes(raw))
        for raw in damaged:
            try:
                fast = _read_fast(read, raw)
            except (ValueError, struct.error):
                continue            # refused: rosbags decodes it, or names its problem
            assert fast == _decoded(msgtype, store.deserialize_cdr(raw, msgtype))


def test_report_reads_the_same_data_with_or_without_the_cdr_readers(circle_bag, monkeypatch):
    _, bag = circle_bag
    fast = bag_report.load_bag(bag)
    monkeypatch.setattr(bag_report, '_FAST_READERS', False)
    slow = bag_report.load_bag(bag)
    assert fast.message_counts == slow.message_counts
    assert fast.series.keys() == slow.series.keys()
    for key, series in slow.series.items():
        other = fast.series[key]
        assert series.stamp == other.stamp and series.log == other.log, key
        assert list(series.values) == list(other.values), key
        for name in series.values:
            np.testing.assert_array_equal(series.column(name), other.column(name))
