"""
``identify`` and the online model check through the ROS processes (real DDS, lockstep demo).

Two short excitation rides (the shipped scenario cut to 35 s) by sim_node, controller_node
and bag_recorder:

- the plant is the controller's own set: the model check stays below its WARN level;
- the plant is a bike 25-40 % off the controller's set (h, I_x, trail, tyres, servo): the
  controller's diagnostics say 'the bike responds N % differently from params_file: identify
  it' (WARN), and ``identify`` on the bag, reading only what a bike records, finds the drawn
  bike's pendulum length within 3 % and writes a set that loads by path;
- a bag without odometry is refused in one line with exit 2.
"""

import dataclasses
import os
import signal
import subprocess
import sys

from helpers.ros import REPO, ros_env, run_tool
from moto_control.identification.fit import pendulum_length
from moto_dynamics.params import load_params, read_param_file
import pytest
from rosbags.highlevel import AnyReader
import yaml

pytestmark = [pytest.mark.timeout(420), pytest.mark.ros_domain('module')]

OFF = {'h': 1.25, 'I_x': 0.6, 'l_t': 1.3, 'k_gamma': 0.7, 'k_phi': 1.3, 'tau_steer': 1.4}


def _demo(tmp_path, name, plant_params):
    sc = yaml.safe_load((REPO / 'config/scenarios/pocket_identification.yaml').read_text())
    sc['plant'] = {'model': 'lagrangian', 'params': str(plant_params)}
    sc['controller']['params'] = 'pocket_bike'
    sc['duration'] = 35.0
    f = tmp_path / f'{name}.yaml'
    f.write_text(yaml.safe_dump(sc))
    out = tmp_path / name
    cmd = [sys.executable, '-m', 'moto_sim_node.demo', '--scenario', str(f), '--out', str(out)]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True, env=ros_env(), cwd=REPO)
    try:
        stdout, stderr = p.communicate(timeout=300)
    finally:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert p.returncode == 0, stdout[-2000:] + stderr[-2000:]
    return out / 'bag'


def _mismatch(bag):
    """Return the controller's last 'model mismatch [%]' and the WARN messages about it."""
    last, warned = None, []
    with AnyReader([bag]) as r:
        conns = [c for c in r.connections if c.topic == '/diagnostics']
        for c, _t, raw in r.messages(connections=conns):
            msg = r.deserialize(raw, c.msgtype)
            for st in msg.status:
                if not st.name.startswith('controller_node: control'):
                    continue
                for kv in st.values:
                    if kv.key == 'model mismatch [%]':
                        last = float(kv.value)
                if 'differently from params_file' in st.message:
                    warned.append((st.level, st.message))
    return last, warned


def test_the_model_check_is_quiet_on_the_true_set(tmp_path):
    bag = _demo(tmp_path, 'true', 'pocket_bike')
    last, warned = _mismatch(bag)
    assert last is not None and last < 5.0, last
    assert not warned


@pytest.fixture(scope='module')
def off_bike_ride(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('off')
    nominal = load_params('pocket_bike')
    true = dataclasses.replace(nominal, **{k: getattr(nominal, k) * f for k, f in OFF.items()})
    _, mapping = read_param_file('pocket_bike')
    data = dict(mapping, name='off_bike', **{k: float(getattr(true, k)) for k in OFF})
    f = tmp / 'off_bike.yaml'
    f.write_text(yaml.safe_dump(data, sort_keys=False))
    return tmp, true, _demo(tmp, 'off', f)


def test_the_model_check_warns_on_a_bike_off_its_set(off_bike_ride):
    _, _, bag = off_bike_ride
    last, warned = _mismatch(bag)
    assert last is not None and last >= 10.0, last
    assert warned and warned[-1][0] == 1        # WARN
    assert 'identify it' in warned[-1][1]


def test_identify_finds_the_bike_from_its_bag(off_bike_ride):
    tmp, true, bag = off_bike_ride
    out = tmp / 'identified.yaml'
    res = run_tool('identify', bag, '--initial', 'pocket_bike', '--out', out, '--quiet',
                   timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    assert 'held-out fit' in res.stdout
    got = load_params(str(out))
    assert pendulum_length(got) == pytest.approx(pendulum_length(true), rel=0.03)
    assert got.tau_steer == pytest.approx(true.tau_steer, rel=0.1)
    block = yaml.safe_load(out.read_text())['_identification']
    assert block['L']['determined'] is True
    assert out.with_suffix('.png').is_file()


def test_a_bag_without_odometry_is_one_line_and_exit_2(off_bike_ride, tmp_path):
    _, _, bag = off_bike_ride
    from rosbags.rosbag2 import Reader, Writer
    dst = tmp_path / 'no_odom'
    with Reader(bag) as r, Writer(dst, version=9) as w:
        conns = {}
        for c in r.connections:
            if c.topic != '/odom':
                conns[c.id] = w.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data,
                                               rihs01=c.digest, serialization_format='cdr')
        for c, t, raw in r.messages():
            if c.id in conns:
                w.write(conns[c.id], t, raw)
    res = run_tool('identify', dst, '--initial', 'pocket_bike', '--out', tmp_path / 'x.yaml',
                   timeout=120)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and 'no /odom' in lines[0], res.stderr
