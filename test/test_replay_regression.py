"""Replay regression: a recorded demo's sensors, replayed in lockstep, get the same commands."""

import json
import signal
import subprocess
import sys

from moto_sim_node.logic.scenario import load_scenario
import pytest

pytestmark = pytest.mark.timeout(240)


def _ros_value(v):
    if isinstance(v, bool):
        return 'true' if v else 'false'
    return repr(v) if isinstance(v, float) else str(v)


def test_lockstep_replay_of_a_demo_run_is_bit_identical(tmp_path):
    """Record 4 s of eq. (68) path following, replay its sensors to a fresh controller_node."""
    out = tmp_path / 'run'
    demo = subprocess.run([sys.executable, '-m', 'moto_sim_node.demo', '--scenario',
                           'figure8_path_following', '--duration', '4', '--out', str(out)],
                          capture_output=True, text=True, timeout=200)
    assert demo.returncode == 0, demo.stdout + demo.stderr
    recorded = json.loads((out / 'summary.json').read_text())['message_counts']
    params = load_scenario('figure8_path_following').controller_parameters
    args = [sys.executable, '-m', 'moto_sim_node.controller_node', '--ros-args']
    for k, v in params.items():
        args += ['-p', f'{k}:={_ros_value(v)}']
    ctl = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    report = tmp_path / 'replay.json'
    try:
        play = subprocess.run([sys.executable, '-m', 'moto_sim_node.bag.player',
                               str(out / 'bag'), '--lockstep', '--lockstep-report',
                               str(report), '--wait-for-subscribers', '1'],
                              capture_output=True, text=True, timeout=150)
    finally:
        ctl.send_signal(signal.SIGINT)
        try:
            ctl.wait(timeout=10)
        except subprocess.TimeoutExpired:
            ctl.kill()
    assert play.returncode == 0, play.stdout + play.stderr
    tally = json.loads(report.read_text())
    n = recorded['/moto/command']
    assert n >= 350, recorded
    assert tally['recorded_commands'] == n, (tally, recorded)
    assert tally['identical'] >= n - 1, tally        # the last sample may have no answer
    assert tally['different'] == 0, tally
