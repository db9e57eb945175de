"""The demo end to end: three processes, a bag, the report; a fall still writes both."""

import json
import os
from pathlib import Path
import signal
import subprocess
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest

pytestmark = pytest.mark.timeout(240)


def _demo(tmp_path, *args):
    """Run the demo in a process group of its own; kill the whole group if it hangs."""
    out = tmp_path / 'run'
    cmd = [sys.executable, '-m', 'moto_sim_node.demo', '--out', str(out), *args]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    try:
        stdout, stderr = p.communicate(timeout=220)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)     # the demo and the nodes it started
        p.communicate()
        raise
    finally:
        try:
            os.killpg(p.pid, signal.SIGKILL)  # nothing of the run may outlive the test
        except ProcessLookupError:
            pass
    return subprocess.CompletedProcess(cmd, p.returncode, stdout, stderr), out


def test_short_eq68_run_writes_bag_report_and_summary(tmp_path):
    """A 6 s eq. (68) run: exit 0, every sample recorded, plots and summary written."""
    proc, out = _demo(tmp_path, '--scenario', 'figure8_path_following', '--duration', '6')
    assert proc.returncode == 0, proc.stdout + proc.stderr
    s = json.loads((out / 'summary.json').read_text())
    assert s['scenario'] == 'figure8_path_following'
    assert s['fell'] is False
    assert s['sim_time_s'] >= 6.0
    for key in ('cross_track_error_max_m', 'cross_track_error_rms_m', 'max_abs_roll_rad',
                'max_abs_steer_rad', 'max_abs_slip_angle_front_rad', 'wall_time_s'):
        assert key in s, key
    counts = s['message_counts']
    # the sim published samples 0..N; the recorder holds all of them from the first
    n = counts['/ground_truth/odom']
    assert n >= 600
    for topic in ('/imu/data', '/odom', '/joint_states', '/moto/command'):
        assert abs(counts[topic] - n) <= 1, (topic, counts)
    assert counts['/moto/reference_path'] == 1
    assert len(list((out / 'report').glob('*.png'))) >= 6
    mcaps = list((out / 'bag').glob('*.mcap'))
    with open(mcaps[0], 'rb') as f:      # an independent reader sees every channel
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        topics = {c.topic for c in summary.channels.values()}
        per_topic = {summary.channels[i].topic: k
                     for i, k in summary.statistics.channel_message_counts.items()}
        # the TF tree and the robot model, for Foxglove's 3D panel
        frames = next(m.transforms for _, _, _, m in reader.iter_decoded_messages(
            topics=['/tf']))
    assert {'/imu/data', '/moto/command', '/ground_truth/state', '/clock', '/tf',
            '/tf_static', '/robot_description'} <= topics
    assert abs(per_topic['/tf'] - n) <= 1, per_topic
    assert per_topic['/tf_static'] == per_topic['/robot_description'] == 1
    assert [(t.header.frame_id, t.child_frame_id) for t in frames][:2] == [
        ('odom', 'base_footprint'), ('base_footprint', 'base_link')]


def test_a_fall_still_writes_the_bag_and_report_and_exits_1(tmp_path):
    """A bike started at 0.1 m/s with 0.5 rad of roll falls; exit 1, bag and report exist."""
    sc = tmp_path / 'fall.yaml'
    sc.write_text('plant: {params: table1_racing}\nreference: {type: eq68}\n'
                  'start: {x: 0.0, y: 40.0, yaw: 0.0, v: 0.1, roll: 0.5}\nduration: 10.0\n')
    proc, out = _demo(tmp_path, '--scenario', str(sc))
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert 'FELL' in proc.stdout
    s = json.loads((out / 'summary.json').read_text())
    assert s['fell'] is True
    assert (out / 'bag' / 'metadata.yaml').exists()


def test_bad_scenario_is_refused_with_the_field(tmp_path):
    """An invalid scenario file: exit 2 and the field named, nothing started."""
    sc = tmp_path / 'bad.yaml'
    sc.write_text('reference: {type: eq68}\nduration: fast\n')
    proc, _ = _demo(tmp_path, '--scenario', str(sc))
    assert proc.returncode == 2
    assert 'duration' in proc.stderr and str(sc) in proc.stderr


def test_a_checked_scenario_is_kept_until_a_file_it_read_changes(tmp_path, monkeypatch):
    """The demo keeps a checked scenario: the same fields, checked again after an edit."""
    from moto_sim_node import demo
    from moto_sim_node.logic.scenario import load_scenario, ScenarioError
    monkeypatch.setattr(demo, '_cache_dir', lambda: tmp_path / 'cache')
    sc = tmp_path / 'short.yaml'
    sc.write_text((Path(__file__).parents[1] / 'config' / 'scenarios'
                   / 'pocket_figure8.yaml').read_text())
    assert demo._cached_scenario(sc) is None
    checked = demo._load_scenario(sc)
    kept = demo._cached_scenario(sc)
    fresh = load_scenario(sc)
    for name in demo._SCENARIO_FIELDS:
        value = getattr(fresh, name)
        assert getattr(kept, name) == getattr(checked, name) == (
            str(value) if name == 'path' else value), name
    assert list(kept.sim_parameters) == list(fresh.sim_parameters)   # the order of the -p
    # an edit of the same size within the file system's time resolution: its content differs
    stat = sc.stat()
    sc.write_text(sc.read_text().replace('duration: 60.0', 'duration: 42.0'))
    os.utime(sc, ns=(stat.st_atime_ns, stat.st_mtime_ns))
    assert sc.stat().st_size == stat.st_size
    assert demo._cached_scenario(sc) is None
    assert demo._load_scenario(sc).duration == 42.0 == demo._cached_scenario(sc).duration
    # a refused scenario is not kept: it is refused again, with its field
    sc.write_text('reference: {type: eq68}\nduration: fast\n')
    assert demo._cached_scenario(sc) is None
    with pytest.raises(ScenarioError, match='duration'):
        demo._load_scenario(sc)
    assert demo._cached_scenario(sc) is None
