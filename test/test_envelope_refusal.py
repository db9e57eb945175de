"""
References outside a bike's operating envelope are refused at start-up, in one line.

``controller_node`` (a real process) exits 2 after one ``cannot start:`` line naming the
limit, and runs with ``envelope_check:=false``; the demo refuses such a scenario (exit 2, one
line naming ``reference`` and the limit) before it starts any process; every shipped scenario
is inside its controller's envelope. test/conftest.py puts the run on its own DDS domain,
which the subprocesses inherit.
"""

import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from moto_control.envelope import check_envelope, load_envelope
from moto_control.references.spec import build_reference
from moto_sim_node.logic.scenario import (list_scenarios, load_scenario, scenario_path,
                                          ScenarioError)
import pytest
import yaml

pytestmark = pytest.mark.timeout(180)

REPO = Path(__file__).resolve().parent.parent
#: A circle the pocket bike can steer (implied steer 24 deg < the 30 deg lock) but outside its
#: envelope: R_min at 3 m/s is 2.59 m (steering lock x lock_fraction).
OUTSIDE = '{type: circle, radius: 2.0, speed: 3.0}'
OUTSIDE_ARGS = ['params_file:=pocket_bike', 'mode:=tracking', f'reference:="{OUTSIDE}"']


def _env():
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    env['PYTHONPATH'] = os.pathsep.join(
        [str(REPO)] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p])
    return env


def _controller(params, out_file):
    cmd = [sys.executable, '-m', 'moto_sim_node.controller_node', '--ros-args']
    for p in params:
        cmd += ['-p', p]
    return subprocess.Popen(cmd, cwd=REPO, env=_env(), stdout=out_file,
                            stderr=subprocess.STDOUT, text=True)


def _lines(text):
    return [line for line in text.splitlines() if line.strip()]


def test_controller_node_refuses_a_reference_outside_the_envelope(tmp_path):
    """Exit 2 and one line naming the turn-radius limit; envelope_check:=false runs it."""
    refused_log, free_log = tmp_path / 'refused.log', tmp_path / 'free.log'
    with open(refused_log, 'w') as f1, open(free_log, 'w') as f2:
        # in parallel: each start costs a few seconds of imports
        refused = _controller(OUTSIDE_ARGS, f1)
        free = _controller(OUTSIDE_ARGS + ['envelope_check:=false'], f2)
        try:
            refused.wait(timeout=120)
            deadline = time.monotonic() + 120
            while (free.poll() is None and 'waiting for' not in free_log.read_text()
                   and time.monotonic() < deadline):
                time.sleep(0.2)
            free_running = free.poll() is None
        finally:
            for p in (refused, free):
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
    out = refused_log.read_text()
    assert refused.returncode == 2, out
    lines = _lines(out)
    assert len(lines) == 1, out
    assert "cannot start: parameter 'reference'" in lines[0], out
    assert 'turn radius 2.00 m below R_min' in lines[0] and 'pocket_bike' in lines[0], out
    assert 'envelope_check:=false' in lines[0], out
    assert 'Traceback' not in out

    text = free_log.read_text()
    assert free_running, f'exit {free.returncode}: {text}'
    assert 'tracking on circle' in text, text
    assert 'cannot start' not in text and 'envelope' not in text, text
    assert free.returncode == 0, text      # Ctrl-C ends it quietly


def test_demo_refuses_a_scenario_outside_the_envelope_and_starts_nothing(tmp_path):
    """Exit 2, one line naming the file, ``reference`` and the limit; no run directory."""
    sc = tmp_path / 'outside.yaml'
    sc.write_text('plant: {params: pocket_bike}\ncontroller: {mode: tracking}\n'
                  f'reference: {OUTSIDE}\nduration: 5.0\n')
    out = tmp_path / 'run'
    proc = subprocess.run([sys.executable, '-m', 'moto_sim_node.demo', '--scenario', str(sc),
                           '--out', str(out)], cwd=REPO, env=_env(), capture_output=True,
                          text=True, timeout=150)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = _lines(proc.stderr)
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f'demo: {sc}: reference: circle: leaves the envelope of '
                               'pocket_bike'), lines[0]
    assert 'turn radius 2.00 m below R_min' in lines[0], lines[0]
    assert 'envelope_check: false' in lines[0], lines[0]
    assert 'Traceback' not in proc.stderr
    # nothing started: the demo prints its start line and makes the run directory (with the
    # processes' logs) only after the scenario has loaded
    assert proc.stdout.strip() == '', proc.stdout
    assert not out.exists()


def test_scenario_check_names_the_limit_and_can_be_turned_off(tmp_path):
    """load_scenario refuses the circle naming the limit; envelope_check: false loads it."""
    body = f'plant: {{params: pocket_bike}}\nreference: {OUTSIDE}\nduration: 5.0\n'
    sc = tmp_path / 'outside.yaml'
    sc.write_text('controller: {mode: tracking}\n' + body)
    with pytest.raises(ScenarioError, match=r'reference: circle: .*turn radius 2\.00 m below '
                                            r'R_min .*steering lock'):
        load_scenario(sc)
    sc.write_text('controller: {mode: tracking, gains: {envelope_check: false}}\n' + body)
    loaded = load_scenario(sc)
    assert loaded.controller_parameters['envelope_check'] is False


@pytest.mark.parametrize('name', list_scenarios())
def test_shipped_scenarios_are_inside_their_envelopes(name):
    """Each shipped scenario loads with the envelope check on and its reference passes it."""
    sc = load_scenario(name)
    assert sc.controller_parameters.get('envelope_check', True) is True, \
        f'{name} turns the envelope check off'
    data = yaml.safe_load(scenario_path(name).read_text())
    ctl = data.get('controller') or {}
    gains = ctl.get('gains') or {}
    env = load_envelope(sc.controller_parameters['params_file'])
    rep = check_envelope(build_reference(data['reference']), env,
                         'path' if sc.mode == 'path_following' else 'tracking',
                         v_path_max=gains.get('path_v_max') or math.inf)
    assert rep.turn_use <= 1.0 and rep.roll_rate_use <= 1.0, (name, rep)
    assert env.v_min <= rep.v_min and rep.v_max <= env.v_max, (name, rep)
