"""
Benchmark the controller over each bike's operating envelope: a randomized suite.

For ``table1_racing`` and ``pocket_bike``: 50 random references each
(moto_control.references.random_refs, suite seed 0; circles, lane changes, ISO double lane
changes, slaloms, Lissajous 8s and closed splines, half tracking and half path following,
drawn inside 80 % of the envelope's limits), 30 s each, with the paper's sensor noise,
drawn and run through moto_control.offline.sweep.run_suite on a local dask cluster of 2
worker processes (the multibody sets: drawn here, run through run_sweep).

Prints per bike: cases, fraction still up at the end, the 95th percentile and the largest
"max cross-track error" (after the 5 s entry transient, over the cases that stayed up), then
the fraction up per kind and mode, and the median wall time of a case. Writes each bike's
``table.csv``, ``cases.yaml`` and plots to ``runs/bench_envelope/<bike>/``. Figures only, no
timed assertions.

The envelope is ``moto_control.envelope.load_envelope(bike)`` (the parameter file with its
``_envelope`` block; ``python -m moto_control.envelope`` prints it). The controller is the
node's default (``moto_control.offline.sweep.controller_for``: ``eic_preset`` bike).

Multibody sets (``--multibody``: after the two bikes; ``--multibody-only``: those alone): the
same kind of suite drawn in the envelope of the matched Lagrangian set that the controller runs
on (``moto_control.offline.sweep.MULTIBODY_MODELS``: ``nehaoua_2013`` on ``nehaoua_2013_eic``,
``pocket_bike_multibody`` on ``pocket_bike``), each case run on the multibody plant through
the simulator core (case ``plant: multibody``, ``moto_control.offline.loop``; upright straight
entries). The multibody plant integrates at 1 kHz with its inner loops and runs about 5-15x
slower than real time on this machine: use a small N there.

``--v-max-factor=F``: cap each bike's envelope at ``F v*`` (a low-speed suite: with F = 1.7
the speeds are drawn from ``[v_min, 1.7 v*]``; the Lissajous, whose speed varies by more than
that band, is left out of the kinds).

``--serial``: run the cases one after another in this process
(``moto_control.offline.sweep.run_case``, the same rows) instead of on the dask cluster: one
computing process, for a loaded machine.

Run: ``make bench`` or ``.venv/bin/python bench/bench_envelope.py [N] [DURATION]
[--multibody | --multibody-only] [--serial] [--v-max-factor=F] [--suite-seed=S]
[--bikes=A,B] [--kinds=extra|all|K,L] [--margin=M]``.

``--kinds=extra`` (or ``all``, or a list): the generator's other kinds (Lissajous curves of
other frequency ratios, open courses of straights and arcs, loops at a curvature speed
profile); ``--margin=1``: references up to the envelope's edge (the suite's default is 0.8).

``--suite-seed=S``: draw the suite from another seed (0 is the README's table; the others are
references no one tuned on).
"""

import argparse
import json
import math
from pathlib import Path
import sys
import time

from moto_control.envelope import load_envelope
from moto_control.offline.sweep import MULTIBODY_MODELS, plot_sweep, run_case, run_suite
from moto_control.offline.sweep import run_sweep, summarise
from moto_control.references.random_refs import ALL_KINDS, EXTRA_KINDS, KINDS, MARGIN
from moto_control.references.random_refs import random_suite
import numpy as np
import pandas as pd
import yaml

BIKES = ('table1_racing', 'pocket_bike')
OUT = Path('runs/bench_envelope')


def main(argv):
    """Run the suite per bike and print the summary."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0].strip())
    ap.add_argument('n', nargs='?', type=int, default=50, help='references per bike (50)')
    ap.add_argument('duration', nargs='?', type=float, default=30.0,
                    help='duration of each run [s] (30)')
    group = ap.add_mutually_exclusive_group()
    group.add_argument('--multibody', action='store_true',
                       help='the multibody sets too, after the two bikes')
    group.add_argument('--multibody-only', action='store_true', help='the multibody sets only')
    ap.add_argument('--serial', action='store_true',
                    help='run the cases one after another in this process (no dask cluster)')
    ap.add_argument('--v-max-factor', type=float, default=None, metavar='F',
                    help="cap each envelope's speed at F v* (a low-speed suite)")
    ap.add_argument('--suite-seed', type=int, default=0, metavar='S',
                    help='seed of the random suite (0: the README table); other seeds draw '
                    'references nobody looked at')
    ap.add_argument('--kinds', default=None, metavar='K,L',
                    help='reference kinds to cycle over (default the suite\'s; "extra": '
                    f'{",".join(EXTRA_KINDS)}; "all": both)')
    ap.add_argument('--margin', type=float, default=MARGIN, metavar='M',
                    help=f'fraction of each envelope limit a reference may use ({MARGIN}; '
                    '1: up to the edge)')
    ap.add_argument('--bikes', default=None, metavar='A,B',
                    help=f'the bikes to run (default {",".join(BIKES)})')
    a = ap.parse_args(argv)
    if a.n < 1 or not a.duration > 0.0:
        ap.error('N must be >= 1 and DURATION > 0')
    if a.v_max_factor is not None and not a.v_max_factor > 0.0:
        ap.error('--v-max-factor must be > 0')
    n, duration, v_max_factor = a.n, a.duration, a.v_max_factor
    if not 0.0 < a.margin <= 1.0:
        ap.error('--margin must be in (0, 1]')
    kinds = {}
    if a.kinds is not None:
        named = {'extra': EXTRA_KINDS, 'all': ALL_KINDS}
        chosen = named.get(a.kinds) or tuple(k for k in a.kinds.split(',') if k)
        bad = [k for k in chosen if k not in ALL_KINDS]
        if bad:
            ap.error(f'--kinds: {bad[0]!r} is not one of {",".join(ALL_KINDS)}')
        kinds = {'kinds': chosen}
    bikes = BIKES if a.bikes is None else tuple(b for b in a.bikes.split(',') if b)
    unknown = [b for b in bikes if b not in BIKES]
    if unknown:
        ap.error(f'--bikes: {unknown[0]!r} is not one of {",".join(BIKES)}')
    runs = [] if a.multibody_only else [(bike, bike, None) for bike in bikes]
    if a.multibody or a.multibody_only:
        runs += [(mb, bike, mb) for mb, bike in MULTIBODY_MODELS.items()]
    results = {}
    for label, bike, multibody in runs:
        env = load_envelope(bike)
        if v_max_factor is not None:
            env = load_envelope(bike, v_max=v_max_factor * env.v_star)
            kinds = {'kinds': tuple(k for k in kinds.get('kinds', KINDS)
                                    if k not in ('lissajous', 'lissajous_ratio'))}
        print(f'{label}: envelope ({bike}): v {env.v_min:.2f}-{env.v_max:.2f} m/s, lean limit '
              f'{math.degrees(env.phi_limit(env.v_min)):.1f}-'
              f'{math.degrees(env.phi_limit(env.v_max)):.1f} deg', flush=True)
        t0 = time.perf_counter()
        suite = dict(duration=duration, bike=bike, margin=a.margin, **kinds)
        if a.serial or multibody:
            cases = random_suite(env, n, seed=a.suite_seed, **suite)
            if multibody:
                cases = [dict(c, plant='multibody', plant_params=multibody) for c in cases]
            t_draw = time.perf_counter() - t0
            t0 = time.perf_counter()
            if a.serial:
                df = pd.DataFrame([run_case(c) for c in cases])
            else:
                df = run_sweep(cases, n_workers=2, progress=False)
            drawn = f'drawn in {t_draw:.1f} s, run in {time.perf_counter() - t0:.1f} s'
        else:
            # drawn on the workers too, each case where it runs (the sweep CLI's way)
            cases, df = run_suite(env, n, a.suite_seed, n_workers=2, progress=False, **suite)
            drawn = f'drawn and run in {time.perf_counter() - t0:.1f} s'
        tag = ''.join([f'_seed{a.suite_seed}' if a.suite_seed else '',
                       f'_vmax{v_max_factor:g}vstar' if v_max_factor is not None else '',
                       f'_margin{a.margin:g}' if a.margin != MARGIN else '',
                       f'_{a.kinds}' if a.kinds in ('extra', 'all') else
                       ('_kinds' if a.kinds else '')])
        out = OUT / (label + tag)
        out.mkdir(parents=True, exist_ok=True)
        df.to_csv(out / 'table.csv', index=False)
        with open(out / 'cases.yaml', 'w') as fh:
            yaml.safe_dump(cases, fh, sort_keys=False)
        plot_sweep(df, env, out)
        s = summarise(df)[bike]
        results[label] = s
        where = 'serially' if a.serial else 'on 2 workers'
        print(f'{label}: {s["cases"]} cases of {duration:g} s ({drawn} {where}; median case '
              f'{np.median(df["wall_time"]):.1f} s)')
        print(f'  fraction up {s["fraction_up"]:.2f}, errors {s["errors"]}; max cross-track '
              f'error of the cases up: p95 {s["cross_track_p95"]:.3f} m, max '
              f'{s["cross_track_max"]:.3f} m')
        for (kind, mode), g in df.groupby(['kind', 'mode'], sort=False):
            up = g[g['fallen'] == False]  # noqa: E712
            err = up['cross_track_max'].dropna()
            print(f'  {kind:19s} {mode:15s} up {len(up)}/{len(g)}'
                  + (f', max cross-track median {np.median(err):.3f} m' if len(err) else ''))
        print(f'  wrote {out}/', flush=True)
    print(json.dumps(results, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
