"""The operating envelope (moto_control.envelope): steady turns, limits, refusals."""

import math

from moto_control.eic import F_phi, v_star
from moto_control.envelope import (bike_envelope, capsize_rate, check_envelope, envelope_use,
                                   EnvelopeConfig, load_envelope, steady_roll, steady_roll_array,
                                   steady_steer)
from moto_control.errors import EnvelopeError
from moto_control.references.spec import build_reference
from moto_dynamics.params import config_dir, load_params
import numpy as np
import pytest

DEG = math.pi / 180.0


@pytest.mark.parametrize('bike', ['pocket_bike', 'table1_racing'])
def test_steady_roll_is_the_root_of_eq55(bike):
    """The steady-turn roll zeroes F_phi (55) with sigma = l kappa, psi' = v kappa."""
    p = load_params(bike)
    pa = p.to_array().tolist()
    for v, kappa in ((3.0, 0.2), (8.0, -0.05), (1.5, 0.3), (15.0, 0.02)):
        phi = steady_roll(p, v, kappa)
        assert abs(F_phi(phi, p.l * kappa, v, v * kappa, 0.0, pa)) < 1e-9
        # above v* the bike leans into the turn (SAE: kappa > 0 right, phi > 0)
        assert math.copysign(1.0, phi) == math.copysign(1.0, kappa) or v < v_star(pa)
    vs = np.array([3.0, 8.0, 1.5])
    ks = np.array([0.2, -0.05, 0.3])
    np.testing.assert_allclose(steady_roll_array(p, vs, ks),
                               [steady_roll(p, a, b) for a, b in zip(vs, ks)], atol=1e-12)


def test_no_lean_at_v_star_and_capsize_rate():
    """At v* trail and centrifugal terms cancel: no steady lean; capsize rate of Table 1."""
    p = load_params('table1_racing')
    vs = v_star(p.to_array().tolist())
    assert abs(steady_roll(p, vs, 0.1)) < 1e-12
    lam = math.sqrt(p.m * p.g * p.h / (p.m * p.h ** 2 + p.I_x))
    assert capsize_rate(p) == pytest.approx(lam)
    assert capsize_rate(p) == pytest.approx(3.65, abs=0.01)


@pytest.mark.parametrize('bike', ['pocket_bike', 'table1_racing'])
def test_turn_limit_is_the_lock_share_or_the_lean_cap(bike):
    """At kappa_max the steady steer is lock_fraction of the stop, or the lean is the cap."""
    env = load_envelope(bike)
    p = env.params
    for v in np.linspace(env.v_min, env.v_max, 7):
        k = env.kappa_max(v)
        steer = steady_steer(p, v, k)
        phi = abs(steady_roll(p, v, k))
        at_lock = abs(steer - env.config.lock_fraction * p.steer_max) < 1e-6
        at_cap = abs(phi - env.phi_cap) < 1e-6
        assert at_lock or at_cap, (v, steer, phi)
        assert steer <= env.config.lock_fraction * p.steer_max + 1e-9
        assert phi <= env.phi_cap + 1e-9
        assert env.R_min(v) == pytest.approx(1.0 / k)
        assert env.a_lat_limit(v) == pytest.approx(v * v * k)
        np.testing.assert_allclose(env.kappa_max_array(np.array([v])), [k], rtol=2e-3)


def test_the_issue_minimum_envelopes():
    """The envelope is not drawn around the controller: the issue's minimum figures."""
    pb = load_envelope('pocket_bike')
    assert pb.v_min <= 1.5 and pb.v_max >= 5.0
    assert pb.R_min(3.0) <= 3.0
    assert max(pb.phi_limit(v) for v in np.linspace(pb.v_min, pb.v_max, 30)) >= 25 * DEG
    t1 = load_envelope('table1_racing')
    assert t1.v_max >= 20.0
    assert t1.R_min(5.0) <= 8.0
    assert max(t1.phi_limit(v) for v in np.linspace(t1.v_min, t1.v_max, 30)) >= 35 * DEG
    # table1 from 2 m/s (docs/errata.md, "Low speed"): v_min = 1.5 v* = 1.97 m/s
    assert t1.v_min == pytest.approx(1.5 * t1.v_star)
    assert t1.v_min <= 2.0


def test_a_circle_inside_and_one_outside():
    """A 5 m circle at 3 m/s fits the pocket bike; a 1.5 m one is refused naming the limit."""
    env = load_envelope('pocket_bike')
    rep = check_envelope(build_reference({'type': 'circle', 'radius': 5.0, 'speed': 3.0}), env)
    assert 0.0 < rep.turn_use < 1.0
    assert rep.phi_max == pytest.approx(abs(steady_roll(env.params, 3.0, 0.2)), rel=1e-6)
    with pytest.raises(EnvelopeError, match=r'at t = .* turn radius 1.50 m below R_min'):
        check_envelope(build_reference({'type': 'circle', 'radius': 1.5, 'speed': 3.0}), env)
    with pytest.raises(EnvelopeError, match='speed below v_min'):
        check_envelope(build_reference({'type': 'circle', 'radius': 50.0, 'speed': 1.0}), env)
    with pytest.raises(EnvelopeError, match='above v_max'):
        check_envelope(build_reference({'type': 'circle', 'radius': 50.0, 'speed': 9.0}), env)


def test_a_quick_lane_change_is_refused_for_its_roll_rate():
    """Lean changes faster than the steering can make them are refused (the roll-rate limit)."""
    env = load_envelope('table1_racing')
    spec = {'type': 'straights_arcs', 'speed': 12.0, 'closed': False, 'transition': 2.0,
            'items': [{'line': 20.0}, {'arc': {'radius': 25.0, 'angle': 0.3}},
                      {'arc': {'radius': 25.0, 'angle': -0.3}}, {'line': 30.0}]}
    traj = build_reference(spec)
    assert envelope_use(traj, env).roll_rate_use > 1.0
    with pytest.raises(EnvelopeError, match='roll rate'):
        check_envelope(traj, env)


def test_path_mode_uses_the_capped_path_speed():
    """Path following at a capped field speed is checked at the speed the field drives."""
    env = load_envelope('pocket_bike')
    traj = build_reference({'type': 'circle', 'radius': 6.0, 'speed': 9.0})
    with pytest.raises(EnvelopeError, match='above v_max'):
        check_envelope(traj, env, 'path')
    rep = check_envelope(traj, env, 'path', v_path_max=4.0)
    assert rep.v_max == pytest.approx(4.0)


def test_bad_envelope_block_names_the_file_and_key(tmp_path):
    """An unknown key of a set's _envelope block is refused naming it."""
    text = (config_dir() / 'params' / 'pocket_bike.yaml').read_text()
    f = tmp_path / 'bike.yaml'
    f.write_text(text.replace('  v_max: 8.0', '  v_mx: 8.0'))
    with pytest.raises(EnvelopeError, match=r'bike.yaml: _envelope.v_mx: unknown field'):
        load_envelope(str(f))
    with pytest.raises(EnvelopeError, match='lock_fraction'):
        bike_envelope(load_params('pocket_bike'), EnvelopeConfig(lock_fraction=1.5))


def _envelope_cli(*args, env=None, cwd=None):
    import os
    import subprocess
    import sys
    env = {**os.environ, 'PYTHONPATH': str(config_dir().parent), **(env or {})}
    return subprocess.run([sys.executable, '-m', 'moto_control.envelope', *args],
                          capture_output=True, text=True, timeout=300, cwd=cwd, env=env)


def test_the_envelope_of_ones_own_file_by_path(tmp_path):
    """``python -m moto_control.envelope ~/bikes/my.yaml``: the same table as the shipped set."""
    (tmp_path / 'bikes').mkdir()
    text = (config_dir() / 'params' / 'pocket_bike.yaml').read_text()
    (tmp_path / 'bikes' / 'my.yaml').write_text(text)
    mine = _envelope_cli('~/bikes/my.yaml', env={'HOME': str(tmp_path)})
    shipped = _envelope_cli('pocket_bike')
    assert mine.returncode == 0 and shipped.returncode == 0, mine.stderr
    assert mine.stdout == shipped.stdout and mine.stderr == ''


def test_the_envelope_cli_refuses_a_missing_or_partial_file_in_one_line(tmp_path):
    """A missing file and a set without its geometry: one line, exit 2, no traceback."""
    res = _envelope_cli('~/none.yaml', env={'HOME': str(tmp_path)})
    assert res.returncode == 2
    assert res.stderr.strip() == f'envelope: {tmp_path}/none.yaml: parameter file not found'
    (tmp_path / 'part.yaml').write_text('m: 50.0\nl: 0.95\n')
    res = _envelope_cli('part.yaml', cwd=tmp_path)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    assert 'missing b, h, r' in res.stderr and 'Traceback' not in res.stderr


def test_a_partial_file_gets_the_pocket_bikes_values_and_one_warning(tmp_path):
    """m, l, b, h, r only: the envelope prints, after one warning naming the keys taken."""
    (tmp_path / 'mine.yaml').write_text('m: 50.0\nl: 0.95\nb: 0.45\nh: 0.35\nr: 0.141\n')
    res = _envelope_cli('mine.yaml', cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    warning, = res.stderr.strip().splitlines()
    assert 'mine.yaml: incomplete parameter set' in warning and 'steer_max' in warning
    assert res.stdout.startswith('envelope of mine: v* = ')
