"""
Identification on bags with known truth: random pocket bikes ride the excitation ride.

For each of ``--draws`` random plausible pocket bikes (seeded; around ``pocket_bike``: h and
trail +-30 %, I_x +-50 %, the three tyre stiffnesses +-40 % each, the steering-servo and
wheel-loop time constants +-50 %, uniform), the excitation ride
(``config/scenarios/pocket_identification.yaml``: the controller on the nominal
``pocket_bike`` set, the plant on the drawn bike, the paper's sensor noise) runs through the
ROS processes (``moto_sim_node.demo``: sim_node, controller_node and bag_recorder in
lockstep). Then ``identify`` runs on the bag with ``--initial pocket_bike``, and once more
with ``--fix h=`` a tilt-test value (the true h with 2 % measurement noise).

Prints per draw the true and identified values and their errors; then, over the draws:

- the pendulum length (I_x + m h^2)/(m h) (and so the capsize rate) within 5 %: the fraction
  of draws (target 95 %);
- h and I_x within 10 % where reported as determined, and I_x with ``--fix h``;
- trail within 15 % and cornering stiffness within 25 % where determined;
- the identification's wall time for the 120 s ride (target 2 minutes);
- the random suite (``--cases`` references of the pocket bike's envelope, seeded) on each
  drawn bike with the controller on the identified set against the controller on the true
  set: the fraction up and the 95th percentile of the largest cross-track error.

Model-structure mismatch (``--multibody N``, after the draws): the excitation ride of the
11-DoF multibody plant of Nehaoua et al. (2013) (``pocket_bike_multibody``, the controller on
the hand-matched Lagrangian ``pocket_bike``; a gentler excitation, 0.2 rad/s and 0.05 m/s, as
0.4 rad/s felled that plant), ``identify`` on its bag, then the multibody suite (N references
of suite seed 0, 30 s, upright straight entries) with the controller on the hand-matched set
and on the identified one.

Run: ``make bench`` or ``.venv/bin/python bench/bench_identification.py [--draws N]
[--cases M] [--out DIR] [--skip-suite] [--start K] [--multibody N]``. Figures only, no
assertions.
"""

import argparse
import dataclasses
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import time

import numpy as np
import yaml

REPO = Path(__file__).resolve().parent.parent
#: The draw's factor ranges (uniform), relative to pocket_bike.
RANGES = {'h': 0.30, 'I_x': 0.50, 'l_t': 0.30, 'k_gamma': 0.40, 'k_phi': 0.40,
          'k_lambda': 0.40, 'tau_steer': 0.50, 'tau_wheel': 0.50}
TILT_NOISE = 0.02


def _env():
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    extra = [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p]
    env['PYTHONPATH'] = os.pathsep.join([str(REPO)] + extra)
    env.setdefault('ROS_DOMAIN_ID', '231')
    return env


def draw_bike(rng, nominal):
    """Return a perturbed copy of ``nominal`` and its factors."""
    factors = {k: float(rng.uniform(1.0 - r, 1.0 + r)) for k, r in RANGES.items()}
    return dataclasses.replace(nominal, **{k: getattr(nominal, k) * f
                                           for k, f in factors.items()}), factors


def write_set(mapping, params, path, name):
    """Write ``mapping`` (a shipped set's file) with the values of ``params`` for RANGES."""
    data = dict(mapping)
    data['name'] = name
    for k in RANGES:
        data[k] = float(getattr(params, k))
    path.write_text(yaml.safe_dump(data, sort_keys=False))


def ride(i, true_file, out):
    """Run the excitation ride of draw ``i`` through the ROS processes; return the bag."""
    sc = yaml.safe_load((REPO / 'config/scenarios/pocket_identification.yaml').read_text())
    sc['name'] = f'identification_draw_{i:02d}'
    sc['plant'] = {'model': 'lagrangian', 'params': str(true_file)}
    sc['controller']['params'] = 'pocket_bike'
    sc['seed'] = 100 + i
    sc_file = out / 'scenario.yaml'
    sc_file.write_text(yaml.safe_dump(sc, sort_keys=False))
    t0 = time.monotonic()
    res = subprocess.run([sys.executable, '-m', 'moto_sim_node.demo', '--scenario', str(sc_file),
                          '--out', str(out / 'run')], env=_env(), cwd=REPO,
                         capture_output=True, text=True, timeout=900)
    wall = time.monotonic() - t0
    bags = sorted((out / 'run').rglob('metadata.yaml'))
    if res.returncode != 0 or not bags:
        tail = (res.stderr or res.stdout).strip().splitlines()[-3:]
        return None, wall, ' | '.join(tail)
    return bags[0].parent, wall, ''


def identify(bag, out_file, fix=''):
    """Run ``identify``; return (exit code, wall time, output)."""
    cmd = [sys.executable, '-m', 'moto_sim_node.identify', str(bag), '--initial', 'pocket_bike',
           '--out', str(out_file), '--quiet', '--no-plot']
    if fix:
        cmd += ['--fix', fix]
    t0 = time.monotonic()
    res = subprocess.run(cmd, env=_env(), cwd=REPO, capture_output=True, text=True,
                         timeout=900)
    return res.returncode, time.monotonic() - t0, res.stdout + res.stderr


def suite(true_file, controller_file, n, seed, workers):
    """Run the random suite on the true bike with the controller on ``controller_file``."""
    from moto_control.envelope import load_envelope
    from moto_control.offline.sweep import run_sweep
    from moto_control.references.random_refs import random_suite
    env = load_envelope('pocket_bike')
    cases = random_suite(env, n, seed, duration=20.0, bike=str(true_file))
    for c in cases:
        c['controller_bike'] = str(controller_file)
    rows = run_sweep(cases, n_workers=workers, progress=False, as_frame=False)
    up = [not r.get('fallen', True) and 'error' not in r for r in rows]
    ct = [r['cross_track_max'] for r, u in zip(rows, up) if u and
          math.isfinite(r.get('cross_track_max', math.nan))]
    return float(np.mean(up)), float(np.percentile(ct, 95)) if ct else math.nan


def multibody(root, n):
    """Identify a Lagrangian set from a multibody ride; compare the multibody suites."""
    from moto_control.envelope import load_envelope
    from moto_control.offline.sweep import run_case
    from moto_control.references.random_refs import random_suite
    out = root / 'multibody'
    out.mkdir(parents=True, exist_ok=True)
    sc = yaml.safe_load((REPO / 'config/scenarios/pocket_identification.yaml').read_text())
    sc.update(name='identification_multibody', seed=3,
              plant={'model': 'multibody', 'params': 'pocket_bike_multibody'})
    sc['controller'] = {'mode': 'path_following', 'params': 'pocket_bike',
                        'gains': {'excitation': 0.2, 'excitation_speed_step': 0.05}}
    (out / 'scenario.yaml').write_text(yaml.safe_dump(sc, sort_keys=False))
    res = subprocess.run([sys.executable, '-m', 'moto_sim_node.demo', '--scenario',
                          str(out / 'scenario.yaml'), '--out', str(out / 'run')], env=_env(),
                         cwd=REPO, capture_output=True, text=True, timeout=1800)
    if res.returncode != 0:
        print(f'multibody: the excitation ride failed: {res.stdout.strip()[-300:]}')
        return
    code, wall, text = identify(out / 'run' / 'bag', out / 'identified.yaml')
    print(f'multibody: identify exit {code} in {wall:.0f} s')
    for line in text.splitlines():
        if 'held-out' in line or line.startswith('  ') or line.split(' ')[0] in (
                'L', 'h', 'I_x', 'k_gamma', 'tau_steer', 'tau_wheel', 'note:'):
            print(f'  {line}')
    env = load_envelope('pocket_bike')
    for label, bike in (('hand-matched pocket_bike', 'pocket_bike'),
                        ('identified from the multibody ride', str(out / 'identified.yaml'))):
        rows = []
        for c in random_suite(env, n, 0, duration=30.0, bike=bike):
            c.update(plant='multibody', plant_params='pocket_bike_multibody', entry='straight')
            rows.append(run_case(c))
        up = [not r['fallen'] for r in rows]
        ct = [r['cross_track_max'] for r, u in zip(rows, up) if u]
        print(f'multibody suite, controller on the {label}: {sum(up)} of {len(up)} up, p95 '
              f'cross-track {np.percentile(ct, 95) if ct else math.nan:.3f} m', flush=True)


def main(argv=None):
    """Run the bench; print the figures."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--draws', type=int, default=20)
    ap.add_argument('--cases', type=int, default=8)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--workers', type=int, default=2)
    ap.add_argument('--out', default=str(REPO / 'runs' / 'bench_identification'))
    ap.add_argument('--skip-suite', action='store_true')
    ap.add_argument('--multibody', type=int, default=0, metavar='N',
                    help='then the model-structure mismatch with N multibody suite cases')
    ap.add_argument('--start', type=int, default=0,
                    help='resume: draw the same bikes but ride from this draw on; the summary '
                         'merges every rows*.json of --out (a later run of a draw wins)')
    opts = ap.parse_args(argv)
    from moto_control.identification.fit import pendulum_length
    from moto_dynamics.params import load_params, read_param_file
    nominal = load_params('pocket_bike')
    _, mapping = read_param_file('pocket_bike')
    rng = np.random.default_rng(opts.seed)
    root = Path(opts.out)
    root.mkdir(parents=True, exist_ok=True)
    print(f'bench_identification: {opts.draws} draws (seed {opts.seed}), os.cpu_count() = '
          f'{os.cpu_count()}, load {os.getloadavg()[0]:.2f}', flush=True)
    rows = []
    for i in range(opts.draws):
        true, factors = draw_bike(rng, nominal)
        if i < opts.start:          # the same random stream as a run from draw 0
            rng.standard_normal()
            continue
        out = root / f'draw_{i:02d}'
        out.mkdir(parents=True, exist_ok=True)
        true_file = out / 'true.yaml'
        write_set(mapping, true, true_file, f'draw_{i:02d}')
        bag, ride_wall, why = ride(i, true_file, out)
        row = {'draw': i, 'factors': factors, 'ride_wall': ride_wall}
        if bag is None:
            row['error'] = f'ride failed: {why}'
            print(f'draw {i:2d}: ride failed: {why}', flush=True)
            rows.append(row)
            continue
        code, wall, text = identify(bag, out / 'identified.yaml')
        row['identify_wall'] = wall
        if code != 0:
            row['error'] = f'identify exit {code}: {text.strip().splitlines()[-1]}'
            print(f'draw {i:2d}: {row["error"]}', flush=True)
            rows.append(row)
            continue
        ident = yaml.safe_load((out / 'identified.yaml').read_text())['_identification']
        h_tilt = true.h * (1.0 + TILT_NOISE * float(rng.standard_normal()))
        code2, wall2, text2 = identify(bag, out / 'identified_h.yaml', fix=f'h={h_tilt:.5f}')
        ident_h = yaml.safe_load((out / 'identified_h.yaml').read_text())['_identification'] \
            if code2 == 0 else {}
        truth = {'L': pendulum_length(true), 'h': true.h, 'I_x': true.I_x, 'l_t': true.l_t,
                 'k_gamma': true.k_gamma, 'k_phi': true.k_phi, 'k_lambda': true.k_lambda,
                 'tau_steer': true.tau_steer, 'tau_wheel': true.tau_wheel}
        row['err'] = {k: ident[k]['value'] / truth[k] - 1.0 for k in truth if k in ident}
        row['det'] = {k: bool(ident[k]['determined']) for k in truth if k in ident}
        row['err_h'] = {k: ident_h[k]['value'] / truth[k] - 1.0 for k in truth if k in ident_h}
        row['det_h'] = {k: bool(ident_h[k]['determined']) for k in truth if k in ident_h}
        row['identify_h_wall'] = wall2
        line = ' '.join(f'{k} {100 * v:+5.1f}%{"" if row["det"][k] else "?"}'
                        for k, v in row['err'].items())
        print(f'draw {i:2d}: ride {ride_wall:5.1f} s, identify {wall:5.1f} s: {line}',
              flush=True)
        if not opts.skip_suite:
            up_i, p95_i = suite(true_file, out / 'identified.yaml', opts.cases, 1000 + i,
                                opts.workers)
            up_t, p95_t = suite(true_file, true_file, opts.cases, 1000 + i, opts.workers)
            row['suite'] = {'up_identified': up_i, 'p95_identified': p95_i, 'up_true': up_t,
                            'p95_true': p95_t}
            print(f'          suite: up {100 * up_i:.0f} % (true set {100 * up_t:.0f} %), '
                  f'p95 cross-track {p95_i:.3f} m (true set {p95_t:.3f} m)', flush=True)
        rows.append(row)
    (root / f'rows_{opts.start:02d}.json').write_text(json.dumps(rows, indent=1))
    merged = {}
    for f in sorted(root.glob('rows*.json')):
        for r in json.loads(f.read_text()):
            if 'err' in r or r['draw'] not in merged:
                merged[r['draw']] = r
    rows = [merged[k] for k in sorted(merged)]
    ok = [r for r in rows if 'err' in r]
    print(f'\nsummary over {len(ok)} identified draws of {len(rows)} '
          f'({len(rows) - len(ok)} failed):')

    def frac(key, tol, det_key='det', err_key='err', only_det=True):
        vals = [(abs(r[err_key][key]) <= tol) for r in ok if key in r.get(err_key, {})
                and (r[det_key].get(key) or not only_det)]
        n_det = len(vals)
        return (f'{sum(vals)}/{n_det}' if n_det else '0/0'), n_det

    for key, tol, only in (('L', 0.05, False), ('h', 0.10, True), ('I_x', 0.10, True),
                           ('l_t', 0.15, True), ('k_gamma', 0.25, True)):
        f, n = frac(key, tol, only_det=only)
        dets = sum(r['det'].get(key, False) for r in ok)
        print(f'  {key:8s} within {100 * tol:.0f} %: {f}'
              + ('' if not only else f' of the draws reporting it determined ({dets}/{len(ok)})'))
    f, n = frac('I_x', 0.10, 'det_h', 'err_h', only_det=False)
    print(f'  I_x with --fix h (tilt test, {100 * TILT_NOISE:.0f} % noise) within 10 %: {f}')
    f, n = frac('l_t', 0.15, 'det_h', 'err_h', only_det=False)
    print(f'  l_t with --fix h within 15 %: {f}')
    walls = [r['identify_wall'] for r in ok]
    if walls:
        print(f'  identify wall time (120 s ride): median {np.median(walls):.0f} s, max '
              f'{max(walls):.0f} s')
    s = [r['suite'] for r in ok if 'suite' in r]
    if s:
        up_i = np.mean([x['up_identified'] for x in s])
        up_t = np.mean([x['up_true'] for x in s])
        p_i = np.nanmedian([x['p95_identified'] / x['p95_true'] - 1.0 for x in s])
        worst = np.nanmax([abs(x['p95_identified'] / x['p95_true'] - 1.0) for x in s])
        print(f'  suite ({opts.cases} cases per draw): up {100 * up_i:.1f} % with the '
              f'identified set, {100 * up_t:.1f} % with the true set; p95 cross-track, '
              f'identified / true - 1: median {100 * p_i:+.1f} %, worst {100 * worst:.1f} %')
        within = sum(abs(x['p95_identified'] / x['p95_true'] - 1.0) <= 0.10 for x in s)
        print(f'  p95 cross-track within 10 % of the true set: {within} of {len(s)} draws')
    if opts.multibody:
        multibody(root, opts.multibody)
    return 0


if __name__ == '__main__':
    sys.exit(main())
