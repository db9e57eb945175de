"""
Compare the offline sweep runner with the real ROS processes on random envelope cases.

For ``pocket_bike`` and ``table1_racing``: the first ``N`` (default 5) cases of the suite
``bench/bench_envelope.py`` runs (``random_suite(load_envelope(bike), 50, seed=0,
duration=30.0, bike=bike)``), each run twice:

- offline: :func:`moto_control.offline.sweep.run_case` (plant, sensors, estimator and
  controller in one process, no ROS);
- ROS: the case as a scenario (:func:`moto_control.offline.sweep.scenario_for`, written as
  YAML into ``runs/bench_envelope_ros/<bike>/``) through ``python -m moto_sim_node.demo
  --scenario F --out D``: sim_node (lockstep), controller_node and bag_recorder as separate
  processes, then bag_report. The demo runs in its own process group, killed as a whole on
  ``--timeout``.

The two runs are made alike where the scenario allows:

- duration: the scenario gets the offline run's ``T_run`` (an open reference ends
  0.05 s before its end offline);
- start: ``scenario_for`` with the offline row's ``entry_used``: ``start: from_reference``
  for a steady entry or a straight lead, an explicit upright start (x, y, course, speed,
  roll 0) for a ``'straight'`` entry on a reference that curves at t = 0 (``from_reference``
  would start there in the plant's steady turn);
- cross-track error: both figures come from one function,
  :func:`moto_control.offline.metrics.cross_track` of the case's reference
  (``reference_polyline``, 0.2 m vertices), over the samples at least
  :data:`~moto_control.offline.metrics.ERROR_WINDOW_START` (5 s) after the first (offline: the
  loop log, first sample at t = 0; ROS: ``/ground_truth/odom`` from the bag, relative to its
  first stamp). bag_report's ``cross_track_error_max_m`` (same window, but against the
  controller's ``/moto/reference_path`` polyline of 0.05 s spacing) is printed next to it as
  a check; the two polylines differ by their chords' sagitta (a few mm on tight turns).

The noise draws are the same in both (the case's seed) and fall on the same states:
``run_case`` runs the reference's ENU numbers in SAE axes
(:class:`~moto_control.references.spec.SaeReference`, through moto_dynamics.frames), as the
ROS controller does. (Before, the offline loop read the ENU numbers as SAE numbers: its bike
was the mirror image of the ROS one, and the same noise sample met the bike in mirrored
states.) The column ``mirror`` is kept as a check: the same SAE loop rebuilt here
(:class:`MirroredReference` is :class:`~moto_control.references.spec.SaeReference`; plant,
controller, start, duration, noise and window as ``run_case``); it must equal the offline
figure. ``ROS/off`` then checks the ROS plumbing.

Prints one row per case: kind, mode, start, up or fall offline and through ROS, the largest
cross-track error of each and their ratio (ROS / offline), the mirrored offline figure and
ROS / mirror, bag_report's figure, and the wall times; then whether the issue's criterion
holds: up/fall identical in every case, and the cross-track maxima within 10 % where both
stayed up. Figures only, no timed assertions.

Run: ``.venv/bin/python bench/bench_envelope_ros.py [--n 5] [--timeout 600]
[--bikes pocket_bike table1_racing] [--reuse]`` (``--reuse``: take a case's demo run from
its run directory when it holds a summary and a bag, instead of running it again).
"""

import argparse
import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from moto_control.envelope import load_envelope
from moto_control.offline import case_loop_kwargs, cross_track, ERROR_WINDOW_START
from moto_control.offline import finite_max_abs, run_closed_loop
from moto_control.offline.sweep import run_case, scenario_for
from moto_control.references import build_reference, SaeReference
from moto_control.references.random_refs import random_suite
import numpy as np
import yaml

REPO = Path(__file__).resolve().parent.parent
OUT = REPO / 'runs' / 'bench_envelope_ros'
BIKES = ('pocket_bike', 'table1_racing')
#: The suite of bench/bench_envelope.py: 50 cases of 30 s, suite seed 0.
SUITE_N = 50
SUITE_SEED = 0
SUITE_DURATION = 30.0
#: Largest relative difference of the cross-track maxima the criterion allows [1].
TOLERANCE = 0.10


def suite(bike: str):
    """
    Return the suite of ``bench/bench_envelope.py`` for one bike (all 50 cases).

    :param bike: parameter-set name
    """
    return random_suite(load_envelope(bike), SUITE_N, seed=SUITE_SEED,
                        duration=SUITE_DURATION, bike=bike)


#: The ENU reference seen in SAE axes (y -> -y in every derivative), as run_case runs it.
MirroredReference = SaeReference


def offline_mirrored(case, row):
    """
    Return ``(fallen, cross-track max [m])`` of the offline loop on the mirrored reference.

    As :func:`moto_control.offline.sweep.run_case` runs the case
    (:func:`moto_control.offline.cases.case_loop_kwargs`: plant, controller, entry, noise and
    seed; the row's ``T_run`` and ``transient``), but the reference is mirrored: this is the
    SAE loop of the ROS run.

    :param case: the case
    :param row: its ``run_case`` row
    """
    traj = MirroredReference(build_reference(case['spec']))
    kw, _ = case_loop_kwargs(case, traj)
    log = run_closed_loop(T=float(row['T_run']), **kw)
    t = log.col('t')
    xy = np.column_stack([log.col('X'), log.col('Y')])
    win = t >= t[0] + float(row['transient'])
    xt = finite_max_abs(cross_track(traj, xy[win])) if win.any() else None
    return bool(log.fallen), xt


def ros_scenario(case, row):
    """
    Return the scenario mapping that runs ``case`` in the demo as the offline row ran it.

    :param case: the case
    :param row: its offline row (``T_run``, ``entry_used``)
    """
    sc = scenario_for(case, entry=row['entry_used'])
    sc['duration'] = float(row['T_run'])
    start = 'steady' if row['entry_used'] == 'steady' else 'straight'
    if isinstance(sc['start'], dict):       # upright on a curve (scenario_for)
        start = 'upright'
    return sc, start


def run_demo(scenario_file: Path, out: Path, timeout: float):
    """
    Run the demo on a scenario in its own process group; return ``(status, wall [s])``.

    ``status`` is the exit code, or ``'timeout'`` after the group was stopped (SIGINT, then
    SIGKILL after 20 s).

    :param scenario_file: the scenario YAML
    :param out: the run directory
    :param timeout: wall time allowed [s]
    """
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with open(out / 'demo.log', 'w') as log:
        proc = subprocess.Popen(
            [sys.executable, '-m', 'moto_sim_node.demo', '--scenario', str(scenario_file),
             '--out', str(out)], cwd=REPO, stdout=log, stderr=subprocess.STDOUT,
            env=dict(os.environ, PYTHONUNBUFFERED='1'), start_new_session=True)
        try:
            status = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            status = 'timeout'
            for sig, grace in ((signal.SIGINT, 20.0), (signal.SIGKILL, None)):
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    proc.wait(timeout=grace)
                    break
                except subprocess.TimeoutExpired:
                    continue
            proc.wait()
    return status, time.perf_counter() - t0


def ros_cross_track(case, bag: Path, transient: float):
    """
    Return the largest cross-track error [m] of ``/ground_truth/odom`` in a bag, or None.

    The same computation as :func:`moto_control.offline.sweep.run_case`: ``cross_track`` of the
    case's reference over the samples at least ``transient`` after the first.

    :param case: the case
    :param bag: the bag directory
    :param transient: samples before this time after the first are left out [s]
    """
    from moto_sim_node.bag.report import load_bag
    data = load_bag(bag)
    if not data.has('gt_odom'):
        return None
    gt = data.series['gt_odom']
    t = (gt.times() - gt.times()[0]) / 1e9
    xy = np.column_stack([gt.column('x'), gt.column('y')])
    win = t >= transient
    if not win.any():
        return None
    return finite_max_abs(cross_track(build_reference(case['spec']), xy[win]))


def _fmt(x, spec='.4f'):
    return '-' if x is None or (isinstance(x, float) and not math.isfinite(x)) \
        else format(x, spec)


def _updown(fallen):
    if fallen is None:
        return 'error'
    return 'FALL' if fallen else 'up'


def compare_case(case, timeout: float, reuse: bool = False):
    """
    Run one case offline and through the demo; return the comparison row.

    :param case: the case
    :param timeout: wall time allowed for the demo [s]
    :param reuse: take the demo run from its directory if it holds a summary and a bag
    """
    row = run_case(case)
    mir_fell, mir_xt = offline_mirrored(case, row)
    sc, start = ros_scenario(case, row)
    out = OUT / case['bike'] / sc['name']
    out.mkdir(parents=True, exist_ok=True)
    scenario_file = out.parent / f"{sc['name']}.yaml"
    text = yaml.safe_dump(sc, sort_keys=False)
    reused = (reuse and scenario_file.exists() and scenario_file.read_text() == text
              and (out / 'summary.json').exists() and (out / 'bag' / 'metadata.yaml').exists())
    summary = {}
    if reused:
        summary = json.loads((out / 'summary.json').read_text())
        status, wall = (1 if summary.get('fell') else 0), summary.get('wall_time_s') or 0.0
    else:
        scenario_file.write_text(text)
        status, wall = run_demo(scenario_file, out, timeout)
        if (out / 'summary.json').exists():
            summary = json.loads((out / 'summary.json').read_text())
    ros_fell = bool(summary['fell']) if status in (0, 1) and 'fell' in summary else None
    ros_xt = None
    if ros_fell is not None and (out / 'bag').is_dir():
        ros_xt = ros_cross_track(case, out / 'bag', float(row['transient']))
    off_xt = row['cross_track_max']
    off_xt = None if off_xt is None or not math.isfinite(off_xt) else float(off_xt)
    ratio = ros_xt / off_xt if ros_xt is not None and off_xt else None
    ratio_mir = ros_xt / mir_xt if ros_xt is not None and mir_xt else None
    return {'bike': case['bike'], 'index': case['index'], 'kind': case['kind'],
            'mode': case['mode'], 'start': start, 'off_fell': bool(row['fallen']),
            'ros_fell': ros_fell, 'ros_status': status, 'off_xt': off_xt, 'ros_xt': ros_xt,
            'ratio': ratio, 'mir_fell': mir_fell, 'mir_xt': mir_xt, 'ratio_mir': ratio_mir,
            'reused': reused, 'report_xt': summary.get('cross_track_error_max_m'),
            'off_wall': float(row['wall_time']), 'ros_wall': wall, 'out': str(out)}


HEADER = (f"{'bike':13s} {'#':>2s} {'kind':18s} {'mode':15s} {'start':8s} "
          f"{'offline':>7s} {'ROS':>5s}  {'xt off [m]':>10s} {'xt ROS [m]':>10s} "
          f"{'ROS/off':>7s} {'mirror [m]':>10s} {'ROS/mir':>9s} {'report [m]':>10s}  "
          f"{'wall off':>8s} {'wall ROS':>8s}")


def format_row(r) -> str:
    """Return one table line of a comparison row."""
    ros = _updown(r['ros_fell']) if r['ros_fell'] is not None else str(r['ros_status'])
    return (f"{r['bike']:13s} {r['index']:2d} {r['kind']:18s} {r['mode']:15s} "
            f"{r['start']:8s} {_updown(r['off_fell']):>7s} {ros:>5s}  "
            f"{_fmt(r['off_xt']):>10s} {_fmt(r['ros_xt']):>10s} {_fmt(r['ratio'], '.3f'):>7s} "
            f"{_fmt(r['mir_xt']):>10s} {_fmt(r['ratio_mir'], '.6f'):>9s} "
            f"{_fmt(r['report_xt']):>10s}  {r['off_wall']:7.1f}s {r['ros_wall']:7.1f}s")


def verdict(rows):
    """
    Return ``(holds, lines)``: the issue's criterion over the comparison rows.

    Up/fall identical in every case (a demo error or timeout fails it), and
    ``|ROS / offline - 1| <= 10 %`` of the cross-track maxima where both stayed up.

    :param rows: comparison rows
    """
    same = [r for r in rows if r['ros_fell'] is not None and r['ros_fell'] == r['off_fell']]
    up = [r for r in rows if r['ros_fell'] is False and r['off_fell'] is False]
    within = [r for r in up if r['ratio'] is not None and abs(r['ratio'] - 1.0) <= TOLERANCE]
    dev = [abs(r['ratio'] - 1.0) for r in up if r['ratio'] is not None]
    lines = [f'up/fall identical: {len(same)}/{len(rows)} cases',
             f'cross-track max within {TOLERANCE:.0%}: {len(within)}/{len(up)} cases up in both'
             + (f' (largest deviation {max(dev):.1%}, median {np.median(dev):.1%})'
                if dev else '')]
    mir = [abs(r['ratio_mir'] - 1.0) for r in up if r['ratio_mir'] is not None]
    same_mir = sum(r['ros_fell'] is not None and r['ros_fell'] == r['mir_fell'] for r in rows)
    lines.append(f'ROS vs the mirrored offline loop (same noise draws on the same states): '
                 f'up/fall identical {same_mir}/{len(rows)}'
                 + (f', largest cross-track deviation {max(mir):.2e}' if mir else ''))
    holds = len(same) == len(rows) and len(within) == len(up)
    return holds, lines


def main(argv=None) -> int:
    """Run the comparison and print the table; return 0 (figures only)."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0].strip())
    ap.add_argument('--n', type=int, default=5, help='first N cases of each suite')
    ap.add_argument('--timeout', type=float, default=600.0, help='wall time per demo run [s]')
    ap.add_argument('--bikes', nargs='+', default=list(BIKES), help='parameter sets')
    ap.add_argument('--reuse', action='store_true',
                    help='reuse a demo run directory that holds a summary and a bag')
    a = ap.parse_args(argv)
    print(f'suite: random_suite(load_envelope(bike), {SUITE_N}, seed={SUITE_SEED}, '
          f'duration={SUITE_DURATION:g}, bike=bike)[:{a.n}]; cross-track after '
          f'{ERROR_WINDOW_START:g} s; runs in {OUT}/', flush=True)
    print(HEADER, flush=True)
    rows = []
    for bike in a.bikes:
        for case in suite(bike)[:a.n]:
            r = compare_case(case, a.timeout, a.reuse)
            rows.append(r)
            print(format_row(r), flush=True)
    holds, lines = verdict(rows)
    for line in lines:
        print(line)
    print(f'criterion (up/fall identical, cross-track max within {TOLERANCE:.0%}): '
          f"{'HOLDS' if holds else 'DOES NOT HOLD'}")
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / 'comparison.json').write_text(json.dumps(rows, indent=2) + '\n')
    print(f'wrote {OUT}/comparison.json')
    return 0


if __name__ == '__main__':
    sys.exit(main())
