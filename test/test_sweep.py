"""
Random references and the dask sweep (references.random_refs, offline.sweep).

The envelope is a stand-in with the interface of ``moto_control.envelope`` (name, v_min,
v_max, phi_limit(v), a_lat_limit(v), R_min(v), wheelbase), its limits depending on the
speed so that the per-speed checks matter. Every generated case must be inside it with the
80 % margin, checked here independently of the generator's own check; the suite must be a
function of its seed; and a case run through a two-worker LocalCluster must give the same
row as run locally (all but the wall times); the suite drawn case by case on the workers
(``run_suite``) must be the suite drawn here, and the pruned polyline projection must give
the numbers of projecting onto every segment, bit for bit.
"""

import json
import math

from moto_control.offline import cross_track, plant_params
from moto_control.offline import metrics
from moto_control.offline.sweep import case_cost, run_case, run_suite, run_sweep, scenario_for
from moto_control.offline.sweep import WALL_FIELDS
from moto_control.references import build_reference, Circle
from moto_control.references.random_refs import (ALL_KINDS, EXTRA_KINDS, KINDS, MARGIN,
                                                 random_case, random_reference, random_suite)
import numpy as np
import pytest
import yaml

G = 9.80665


class StandInEnvelope:
    """Pocket-bike-like envelope: lean limit falls and the smallest radius grows with speed."""

    name = 'pocket_bike'
    v_min = 2.0
    v_max = 7.0
    wheelbase = 0.95

    def phi_limit(self, v):
        """Return the lean limit at ``v`` [rad]."""
        return math.radians(40.0 - 2.0 * (v - 2.0))

    def a_lat_limit(self, v):
        """Return the lateral acceleration limit at ``v`` [m/s^2]."""
        return 0.9 * G * math.tan(self.phi_limit(v))

    def R_min(self, v):
        """Return the smallest radius at ``v`` [m]."""
        return 2.0 + 0.2 * v


ENV = StandInEnvelope()


def _samples(spec, n=3000):
    traj = build_reference(spec)
    D = traj.evaluate_many(np.linspace(0.0, traj.span, n + 1))
    v = np.hypot(D[:, 1, 0], D[:, 1, 1])
    kappa = np.abs(D[:, 1, 0] * D[:, 2, 1] - D[:, 1, 1] * D[:, 2, 0]) / v ** 3
    return traj, D, v, kappa


def test_suite_is_seeded_and_inside_the_envelope():
    """Same seed, same suite; every case inside the stand-in envelope with the margin."""
    cases = random_suite(ENV, 12, seed=7)
    again = random_suite(ENV, 12, seed=7)
    assert json.dumps(cases, sort_keys=True) == json.dumps(again, sort_keys=True)
    other = random_suite(ENV, 12, seed=8)
    assert json.dumps(cases, sort_keys=True) != json.dumps(other, sort_keys=True)
    assert [c['kind'] for c in cases] == list(KINDS) * 2
    assert {c['mode'] for c in cases[:6]} == {'tracking'}
    assert {c['mode'] for c in cases[6:]} == {'path_following'}
    assert len({c['seed'] for c in cases}) == 12
    for c in cases:
        _check_inside(c, MARGIN)


def _check_inside(c, margin):
    """Check a case against the stand-in envelope with ``margin``, without the generator."""
    # plain, YAML-able mappings (the demo runs them as scenario references)
    assert yaml.safe_load(yaml.safe_dump(c['spec'])) == c['spec']
    traj, D, v, kappa = _samples(c['spec'])
    lean = np.arctan(v * v * kappa / G)
    phi = np.array([ENV.phi_limit(x) for x in v])
    assert v.min() >= ENV.v_min - 1e-6 and v.max() <= ENV.v_max + 1e-6, c
    assert np.all(lean <= margin * phi * 1.002), c
    assert np.all(v * v * kappa <= margin * np.array([ENV.a_lat_limit(x) for x in v])
                  * 1.002), c
    assert np.all(kappa <= margin / np.array([ENV.R_min(x) for x in v]) * 1.002), c
    if c['kind'] in ('lane_change', 'double_lane_change', 'slalom', 'course'):
        assert c['entry'] == 'straight'
        # a straight lead-in of at least 2 s, and long enough for the run
        t = np.linspace(0.0, traj.span, len(v))
        assert np.all(kappa[t < 2.0] < 1e-6)
        assert traj.t_end >= c['duration']
    else:
        assert math.isfinite(traj.period)
        assert c['entry'] in ('straight', 'steady')


def test_extra_kinds_up_to_the_edge_of_the_envelope():
    """The extra kinds (other Lissajous ratios, courses, speed profiles) at margin 1."""
    cases = random_suite(ENV, 9, seed=3, kinds=EXTRA_KINDS, margin=1.0)
    assert [c['kind'] for c in cases] == list(EXTRA_KINDS) * 3
    for c in cases:
        _check_inside(c, 1.0)
    speeds = [_samples(c['spec'])[2] for c in cases if c['kind'] == 'speed_profile']
    assert all(v.max() > 1.05 * v.min() for v in speeds)     # the speed changes along it
    for c in cases:
        if c['kind'] == 'lissajous_ratio':     # a Lissajous, or its shape at one speed
            assert (c['spec']['type'] == 'lissajous'
                    or (c['spec']['type'] == 'waypoints' and c['spec']['closed']))
    assert set(ALL_KINDS) == set(KINDS) | set(EXTRA_KINDS)
    with pytest.raises(ValueError, match='margin'):
        random_suite(ENV, 2, seed=0, margin=1.5)


def test_random_reference_kinds_and_errors():
    """Each kind can be drawn alone; an unknown kind or mode is refused."""
    rng = np.random.default_rng(0)
    spec = random_reference(ENV, rng, kind='slalom')
    assert spec['type'] == 'slalom'
    assert random_reference(ENV, rng, kind='spline')['type'] == 'waypoints'
    with pytest.raises(ValueError, match='kind'):
        random_reference(ENV, rng, kind='zigzag')
    with pytest.raises(ValueError, match='mode'):
        random_reference(ENV, rng, mode='racing')


def test_cross_track_is_distance_to_the_path():
    """A point on the path but behind the reference point has no cross-track error."""
    circ = Circle(10.0, 2.0)
    ang = np.linspace(0.0, 2.0 * np.pi, 37)
    on = np.column_stack([10.0 * np.cos(ang), 10.0 * np.sin(ang)])
    np.testing.assert_allclose(cross_track(circ, on), 0.0, atol=2e-4)
    out = np.column_stack([10.5 * np.cos(ang), 10.5 * np.sin(ang)])
    # outside a counter-clockwise circle is to the right of the path: negative
    np.testing.assert_allclose(cross_track(circ, out), -0.5, atol=2e-4)


def test_plant_perturbation():
    """Perturbation factors scale the plant's parameters only; unknown names are refused."""
    plant, nominal = plant_params({'bike': 'pocket_bike', 'perturb': {'m': 1.2, 'h': 0.9}})
    assert plant.m == pytest.approx(1.2 * nominal.m)
    assert plant.h == pytest.approx(0.9 * nominal.h)
    assert plant.l == nominal.l
    with pytest.raises(ValueError, match='perturb'):
        plant_params({'bike': 'pocket_bike', 'perturb': {'wheelbase': 2.0}})


def _same(a, b):
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def test_cluster_rows_equal_local_rows():
    """Two-worker LocalCluster: rows in case order, identical to run_case but wall times."""
    suite = random_suite(ENV, 6, seed=3, duration=2.0)
    cases = [dict(suite[i], transient=0.5) for i in (0, 1, 5)]    # circle, lane change, spline
    cases[0]['perturb'] = {'m': 1.1}
    df = run_sweep(cases, n_workers=2, progress=False)
    assert list(df['index']) == [c['index'] for c in cases]
    assert 'error' not in df or df['error'].isna().all()
    local = run_case(cases[1])
    remote = df.iloc[1].to_dict()
    for k, v in local.items():
        if k in WALL_FIELDS:
            continue
        r = remote[k]
        r = r.item() if hasattr(r, 'item') else r
        assert _same(v, r), (k, v, r)
    for _, row in df.iterrows():
        assert row['T_run'] == pytest.approx(2.0, abs=0.06)
        assert row['wall_time'] > 0.0
        if row['entry'] == 'steady':
            # no steady-turn module yet: started upright, and the row says so
            assert row['entry_used'] in ('steady', 'straight')
            assert row['steady_fallback'] == (row['entry_used'] != 'steady')
    assert df.iloc[0]['perturb_m'] == pytest.approx(1.1)


def test_cli_writes_table_and_plots(tmp_path):
    """The CLI on the pocket bike's envelope: table, cases, summary, two plots, scenarios."""
    import pandas as pd

    from moto_control.offline import sweep
    out = tmp_path / 'sweep'
    assert sweep.main(['--bike', 'pocket_bike', '--n', '2', '--seed', '1', '--out', str(out),
                       '--workers', '1', '--duration', '1.5', '--no-progress']) == 0
    for name in ('table.csv', 'cases.yaml', 'summary.json', 'envelope_map.png',
                 'error_hist.png'):
        assert (out / name).is_file(), name
    df = pd.read_csv(out / 'table.csv')
    assert list(df['kind']) == ['circle', 'lane_change']
    assert set(json.loads((out / 'summary.json').read_text())) == {'pocket_bike'}
    # each case is also a demo scenario that the scenario loader accepts as it is
    from moto_sim_node.logic.scenario import load_scenario
    files = sorted((out / 'scenarios').glob('*.yaml'))
    assert len(files) == 2
    for f, seed in zip(files, df['seed']):
        sc = load_scenario(f)
        assert sc.plant_params == 'pocket_bike'
        assert sc.seed == seed


def test_run_case_runs_the_enu_reference_in_sae_axes():
    """
    The case's spec is ENU (a scenario's); run_case runs its SAE image, as controller_node.

    A left circle in ENU (``direction`` +1, turning from +X to +Y) is a right turn in SAE:
    the SAE reference mirrors Y in every derivative, and the bike (started on it, in SAE)
    ends on the SAE circle, not on the ENU numbers read as SAE.
    """
    from moto_control.references.spec import SaeReference
    spec = {'type': 'circle', 'radius': 8.0, 'speed': 3.0, 'direction': 1}
    enu = build_reference(spec)
    sae = SaeReference(enu)
    for t in (0.0, 1.3, 4.0):
        D, E = sae.evaluate(t), enu.evaluate(t)
        np.testing.assert_array_equal(D[:, 0], E[:, 0])
        np.testing.assert_array_equal(D[:, 1], -E[:, 1])
    np.testing.assert_array_equal(sae.evaluate_many([0.5, 2.0])[:, :, 1],
                                  -enu.evaluate_many([0.5, 2.0])[:, :, 1])
    assert sae.period == enu.period
    case = {'bike': 'pocket_bike', 'kind': 'circle', 'mode': 'tracking', 'entry': 'straight',
            'seed': 3, 'duration': 2.0, 'spec': spec, 'transient': 0.0}
    row = run_case(case)
    assert not row['fallen'] and row['cross_track_max'] < 0.3


def test_scenario_for_starts_as_the_case_enters():
    """A straight entry on a curve is an explicit upright start; steady is from_reference."""
    circle = {'index': 0, 'bike': 'pocket_bike', 'kind': 'circle', 'mode': 'tracking',
              'seed': 3, 'duration': 10.0,
              'spec': {'type': 'circle', 'radius': 8.0, 'speed': 3.0}}
    up = scenario_for(dict(circle, entry='straight'))['start']
    assert isinstance(up, dict) and up['roll'] == 0.0 and up['v'] == pytest.approx(3.0)
    traj = build_reference(circle['spec'])
    D = traj.evaluate(0.0)
    assert (up['x'], up['y']) == pytest.approx((D[0, 0], D[0, 1]))
    assert up['yaw'] == pytest.approx(math.atan2(D[1, 1], D[1, 0]))
    assert scenario_for(dict(circle, entry='steady'))['start'] == 'from_reference'
    assert scenario_for(dict(circle, entry='steady'), entry='straight')['start'] == up
    lane = random_reference(ENV, np.random.default_rng(1), kind='lane_change')
    assert scenario_for(dict(circle, spec=lane, entry='straight'))['start'] == 'from_reference'


def test_cli_on_ones_own_bike_file(tmp_path, monkeypatch):
    """``--bike ~/bikes/my_bike.yaml``: case and scenario names use the stem; scenarios load."""
    from moto_control.offline import sweep
    from moto_dynamics.params import config_dir
    from moto_sim_node.logic.scenario import load_scenario
    monkeypatch.setenv('HOME', str(tmp_path))
    (tmp_path / 'bikes').mkdir()
    bike = tmp_path / 'bikes' / 'my_bike.yaml'
    bike.write_text((config_dir() / 'params' / 'pocket_bike.yaml').read_text()
                    .replace('m: 50.0', 'm: 53.0'))
    out = tmp_path / 'sweep'
    assert sweep.main(['--bike', '~/bikes/my_bike.yaml', '--n', '1', '--seed', '1',
                       '--out', '~/sweep', '--workers', '1', '--duration', '1.0',
                       '--no-progress']) == 0
    cases = yaml.safe_load((out / 'cases.yaml').read_text())
    assert [c['bike'] for c in cases] == [str(bike)]
    files = sorted((out / 'scenarios').glob('*.yaml'))
    assert [f.name for f in files] == ['sweep_my_bike_000_circle.yaml']
    monkeypatch.chdir(tmp_path / 'sweep')
    sc = load_scenario(files[0])
    assert sc.name == 'sweep_my_bike_000_circle' and sc.plant_params == str(bike)
    assert set(json.loads((out / 'summary.json').read_text())) == {'my_bike'}


def test_cli_refuses_a_missing_bike_file_in_one_line(tmp_path, capsys):
    """A missing --bike file: one line naming the path tried, exit 2, nothing written."""
    from moto_control.offline import sweep
    out = tmp_path / 'sweep'
    assert sweep.main(['--bike', str(tmp_path / 'none.yaml'), '--out', str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f'{tmp_path}/none.yaml: parameter file not found' in err[0]
    assert not out.exists()


def test_random_case_is_the_suites_case():
    """Case i drawn alone is case i of the suite, whatever the suite's length."""
    suite = random_suite(ENV, 8, seed=5, duration=12.0, kinds=ALL_KINDS, margin=0.9)
    for i in (0, 3, 7, 11):
        case = random_case(ENV, i, 5, duration=12.0, kinds=ALL_KINDS, margin=0.9)
        if i < len(suite):
            assert json.dumps(case, sort_keys=True) == json.dumps(suite[i], sort_keys=True)
        else:
            assert case == random_suite(ENV, i + 1, 5, duration=12.0, kinds=ALL_KINDS,
                                        margin=0.9)[i]
    with pytest.raises(ValueError, match='margin'):
        random_case(ENV, 0, 5, margin=0.0)


def test_run_suite_draws_on_the_workers_the_suite_drawn_here():
    """run_suite: the cases of random_suite, the rows of run_case on each (but wall times)."""
    import pandas as pd

    from moto_control.envelope import load_envelope
    env = load_envelope('pocket_bike')
    kw = {'duration': 1.5, 'bike': 'pocket_bike'}
    cases, df = run_suite(env, 4, 2, n_workers=2, progress=False, **kw)
    assert cases == random_suite(env, 4, 2, **kw)
    assert list(df['index']) == [0, 1, 2, 3]
    local = pd.DataFrame([run_case(c) for c in cases])
    assert list(local.columns) == list(df.columns)
    for k in local.columns:
        if k not in WALL_FIELDS:
            assert all(_same(a, b) for a, b in zip(local[k], df[k])), k


def test_longest_cases_first():
    """The cost order: splines and open references before circles; a draw adds to a run."""
    case = {'kind': 'circle', 'duration': 30.0}
    assert case_cost(dict(case, kind='spline')) > case_cost(dict(case, kind='lane_change')) \
        > case_cost(case)
    assert case_cost(dict(case, duration=60.0)) == 2.0 * case_cost(case)
    assert case_cost(dict(case, plant='multibody')) > case_cost(dict(case, kind='slalom'))
    assert case_cost(dict(case, kind='spline'), drawn_there=True) \
        > case_cost(dict(case, kind='spline'))
    assert case_cost(dict(case, kind='spline'), True) > case_cost(dict(case, kind='circle'), True)


def _bits(x):
    return np.asarray(x, dtype=float).view(np.int64)


def test_pruned_projection_is_the_projection_onto_every_segment():
    """Bit for bit, ties (repeated and collinear vertices), far points, NaN and inf included."""
    rng = np.random.default_rng(4)
    for trial in range(12):
        n = int(rng.integers(70, 3000))
        th = np.linspace(0.0, 2.0 * np.pi, n)
        poly = np.column_stack([(15.0 + 4.0 * np.sin(3.0 * th)) * np.cos(th),
                                (9.0 + 2.0 * np.cos(5.0 * th)) * np.sin(2.0 * th)])
        if trial % 3 == 0:
            poly = np.round(poly, 1)          # repeated vertices and exact ties
        m = int(rng.integers(50, 1500))
        pts = poly[rng.integers(0, n, m)] + rng.normal(0.0, [0.05, 0.5, 5.0, 40.0][trial % 4],
                                                       (m, 2))
        pts[:5] = poly[:5]                    # on vertices: two segments equally near
        if trial % 4 == 1:
            pts[7], pts[8, 1] = np.nan, np.inf
        got = metrics.polyline_errors(pts, poly)
        a, d = poly[:-1], np.diff(poly, axis=0)
        seg2 = np.einsum('ij,ij->i', d, d)
        keep = seg2 > 0.0
        a, d, seg2 = a[keep], d[keep], seg2[keep]
        seg = np.sqrt(seg2)
        s0 = np.concatenate(([0.0], np.cumsum(seg)[:-1]))
        want = [np.empty(len(pts)) for _ in range(3)]
        metrics._project_all(pts, a, d, seg2, seg, s0, *want)
        for g, w in zip(got, want):
            np.testing.assert_array_equal(_bits(g), _bits(w))


_ENVELOPE_FLOATS = r"""
import json, sys
import numpy as np
from moto_control.envelope import load_envelope, steady_roll
out = {}
for bike in ('pocket_bike', 'table1_racing'):
    env = load_envelope(bike)
    rng = np.random.default_rng(11)
    vs = rng.uniform(0.2, 1.2 * env.v_max, 300)
    ks = rng.uniform(-1.0, 1.0, 300) * rng.choice([1.0, 1e-3, 0.0], 300)
    out[bike] = [[float(steady_roll(env.params, v, k)).hex() for v, k in zip(vs, ks)],
                 [float(env.kappa_max(v)).hex() for v in vs[:60]]]
json.dump(out, sys.stdout)
"""


def test_compiled_envelope_gives_the_python_floats():
    """steady_roll and kappa_max compiled (the draws' cost) and as Python: the same bits."""
    import os
    import subprocess
    import sys

    from pathlib import Path
    repo = str(Path(__file__).resolve().parents[1])

    def floats(no_jit):
        env = dict(os.environ, MOTO_NO_JIT='1' if no_jit else '0',
                   PYTHONPATH=os.pathsep.join([repo, os.environ.get('PYTHONPATH', '')]))
        run = subprocess.run([sys.executable, '-c', _ENVELOPE_FLOATS], env=env, check=True,
                             capture_output=True, text=True, timeout=120)
        return json.loads(run.stdout)
    assert floats(False) == floats(True)
