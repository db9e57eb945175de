"""
The warm ``make demo``: the whole command and its phases, from the command to the report.

``make demo`` runs ``.venv/bin/python -m moto_sim_node.demo``: three ROS processes
(bag_recorder, lockstep sim_node, controller_node) run the default scenario (``pocket_figure8``,
60 s of sim time) as fast as the machine allows, then the report (7 PNGs and
``summary.json``) is written. This bench runs that command once to warm up (numba's cache,
Python's bytecode), then ``--runs`` times (default 3), each into a directory of its own, and
prints per run and as medians:

- **start-up**: the command to sample 0 (the demo's ``demo: started in S s``, counted from
  the demo process's start);
- **running part**: sample 0 to the last sample (the lockstep loop; its real-time factor);
- **report + shutdown**: the last sample to the command's exit (stopping the three
  processes, the report, the exit), measured here;
- **whole command**: from this bench starting the process to its exit, and its real-time
  factor (sim time over it);

with the machine's load at each run, and the product's goals beside the medians (whole
command 4x real time or better: 60 s in 15 s; start-up and report 3 s or less each; the
loop 5x real time or better).

Run: ``.venv/bin/python bench/bench_demo.py [--runs 3] [--scenario NAME] [--duration S]``
(``--duration``: another sim time than the scenario's, e.g. 20 for a quick look). Exits 1 if
a run fails (its output is printed). Each run takes ~15-30 s.
"""

import argparse
import datetime
import json
import os
from pathlib import Path
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

REPO = Path(__file__).resolve().parent.parent
#: the product's goals for the warm ``make demo`` (60 s of sim time)
GOALS = {'startup': 3.0, 'report': 3.0, 'whole_rtf': 4.0, 'loop_rtf': 5.0}
_STARTED = re.compile(r'^demo: started in ([\d.]+) s', re.MULTILINE)
_DONE = re.compile(r'^demo: done in ([\d.]+) s: start-up ([\d.]+) s, running part ([\d.]+) s, '
                   r'shutdown ([\d.]+) s, report ([\d.]+) s', re.MULTILINE)


def _load() -> str:
    return ', '.join(f'{x:.2f}' for x in os.getloadavg())


def demo_run(out: Path, options: list) -> dict:
    """Run the demo once into ``out``; return its phase times [s] and the load before it."""
    load = _load()
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, '-m', 'moto_sim_node.demo', '--out', str(out)]
                          + options, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True)
    whole = time.monotonic() - t0
    done = _DONE.search(proc.stdout)
    summary_file = out / 'summary.json'
    if proc.returncode not in (0, 1) or not done or not summary_file.exists():
        return {'error': f'exit {proc.returncode}\n{proc.stdout[-3000:]}', 'load': load}
    s = json.loads(summary_file.read_text())
    startup, loop = float(done.group(2)), float(done.group(3))
    return {'load': load, 'whole': whole, 'startup': startup, 'loop': loop,
            'shutdown': float(done.group(4)), 'report_only': float(done.group(5)),
            'report': whole - startup - loop, 'sim': s.get('sim_time_s') or 0.0,
            'run_sim': s.get('run_sim_time_s') or 0.0, 'fell': s.get('fell'),
            'startup_cpu': s.get('startup_cpu_s') or {}}


def _rtf(sim, wall):
    return sim / wall if wall > 0 else None


def _fmt(v, spec='.2f'):
    return 'n/a' if v is None else format(v, spec)


def _print_run(label: str, r: dict) -> None:
    print(f'  {label}: whole {r["whole"]:.1f} s ({_fmt(_rtf(r["sim"], r["whole"]), ".2f")}x '
          f'real time), start-up {r["startup"]:.1f} s, running part {r["loop"]:.1f} s '
          f'({_fmt(_rtf(r["run_sim"], r["loop"]), ".2f")}x), report + shutdown '
          f'{r["report"]:.1f} s (shutdown {r["shutdown"]:.1f}, report {r["report_only"]:.1f}); '
          f'{"FELL; " if r["fell"] else ""}load {r["load"]}', flush=True)
    if r['startup_cpu']:
        cpu = r['startup_cpu']
        print('    CPU to sample 0 [s]: ' + ', '.join(f'{k} {v:.2f}' for k, v in cpu.items())
              + f'; sum {sum(cpu.values()):.2f} on {os.cpu_count()} cores', flush=True)


def main(argv=None) -> int:
    """Warm up, run the demo ``--runs`` times and print the phases and their medians."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--runs', type=int, default=3, help='measured runs (default 3)')
    ap.add_argument('--scenario', default=None, help="the demo's --scenario (default: its own)")
    ap.add_argument('--duration', type=float, default=None,
                    help="the demo's --duration [s of sim time] (default: the scenario's)")
    a = ap.parse_args(argv)
    options = (['--scenario', a.scenario] if a.scenario else []) + (
        ['--duration', f'{a.duration:g}'] if a.duration else [])
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if 'ROS_DOMAIN_ID' not in os.environ:
        os.environ['ROS_DOMAIN_ID'] = str(100 + os.getpid() % 100)
    start = datetime.datetime.now(datetime.timezone.utc)
    print(f'bench_demo: {start:%Y-%m-%d %H:%M} UTC, {os.cpu_count()} cores, load {_load()}; '
          f'python -m moto_sim_node.demo {" ".join(options)}'.rstrip(), flush=True)
    tmp = Path(tempfile.mkdtemp(prefix='bench_demo_'))
    runs = []
    try:
        for k in range(a.runs + 1):
            r = demo_run(tmp / f'run{k}', options)
            if 'error' in r:
                print(f'  run {k}: FAILED (load {r["load"]})\n{r["error"]}', flush=True)
                return 1
            _print_run('warm-up' if k == 0 else f'run {k}', r)
            if k:
                runs.append(r)
            shutil.rmtree(tmp / f'run{k}', ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    _print_table(runs, a.runs)
    return 0


def _print_table(runs: list, n: int) -> None:
    def med(key):
        return statistics.median(r[key] for r in runs)
    sim, run_sim = med('sim'), med('run_sim')
    whole, startup, loop, report = med('whole'), med('startup'), med('loop'), med('report')
    print(f'\nbench_demo: medians of {n} warm run(s) of {sim:.0f} s sim (loads per run above)')
    print(f'| {"phase":36s} | {"median":>8s} | {"goal":>16s} |')
    print(f'|{"-" * 38}|{"-" * 10}|{"-" * 18}|')
    rows = [
        ('start-up (command to sample 0) [s]', startup, f'<= {GOALS["startup"]:g} s'),
        ('running part [s]', loop, ''),
        ('  its real-time factor [x]', _rtf(run_sim, loop), f'>= {GOALS["loop_rtf"]:g}x'),
        ('report + shutdown [s]', report, f'<= {GOALS["report"]:g} s (report)'),
        ('  shutdown (stopping the nodes) [s]', med('shutdown'), ''),
        ('  report (bag to PNGs, summary) [s]', med('report_only'), ''),
        ('whole command [s]', whole, f'<= {sim / GOALS["whole_rtf"]:.1f} s'),
        ('  its real-time factor [x]', _rtf(sim, whole), f'>= {GOALS["whole_rtf"]:g}x'),
    ]
    for key in sorted({k for r in runs for k in r['startup_cpu']}):
        values = [r['startup_cpu'][key] for r in runs if key in r['startup_cpu']]
        rows.insert(1, (f'  CPU to sample 0, {key} [s]', statistics.median(values), ''))
    for name, value, goal in rows:
        spec = '.2f' if name.endswith('[x]') or 'CPU' in name else '.1f'
        print(f'| {name:36s} | {_fmt(value, spec):>8s} | {goal:>16s} |')
    print(f'end load {_load()}')


if __name__ == '__main__':
    sys.exit(main())
