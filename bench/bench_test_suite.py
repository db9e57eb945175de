"""
The wait for ``make test``: the whole suite's wall time, as ``make test`` runs it.

Runs the suite once the way the Makefile's ``test`` target does (``pytest -q test -n
TEST_WORKERS --dist loadfile``, pytest-xdist workers, a ROS domain per test), from this
checkout, and prints the wall time against the product's goal (6 minutes on 2 cores), the
counts (passed, failed, skipped), the machine's load before and after, and the slowest test
files (the sum of their tests' set-up, call and tear-down times, from pytest's
``--durations``) with the worker count. No assertion on the time: a failing test makes the
bench exit 1, a slow suite only shows in the figures.

Run: ``.venv/bin/python bench/bench_test_suite.py [--workers 2] [--top 12]`` (about 6 minutes
on 2 cores).
"""

import argparse
import collections
import datetime
import os
from pathlib import Path
import re
import subprocess
import sys
import time

REPO = Path(__file__).resolve().parent.parent
GOAL_S = 360.0                      #: the product's goal for ``make test`` on 2 cores [s]
_DURATION = re.compile(r'^\s*([\d.]+)s (setup|call|teardown)\s+(\S+?)::')
_SUMMARY = re.compile(r'^=*\s*(.*\b(?:passed|failed)\b.*) in [\d.]+s')


def _load() -> str:
    return ', '.join(f'{x:.2f}' for x in os.getloadavg())


def _makefile_default(name: str, fallback: str) -> str:
    text = (REPO / 'Makefile').read_text()
    m = re.search(rf'^{name} \?= *(\S+)', text, re.MULTILINE)
    return m.group(1) if m else fallback


def main(argv=None) -> int:
    """Run the suite once; print its figures."""
    ap = argparse.ArgumentParser(description=__doc__.strip().split('\n\n')[0])
    ap.add_argument('--workers', type=int,
                    default=int(_makefile_default('TEST_WORKERS', '2')),
                    help='pytest-xdist workers (default: TEST_WORKERS of the Makefile)')
    ap.add_argument('--top', type=int, default=12, help='slowest test files to list')
    args = ap.parse_args(argv)
    timeout = _makefile_default('PYTEST_TIMEOUT', '300')
    cmd = [sys.executable, '-m', 'pytest', '-q', 'test', '-n', str(args.workers),
           '--dist', 'loadfile', f'--timeout={timeout}', '--durations=0',
           '-p', 'no:cacheprovider']
    print(f'bench_test_suite: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} '
          f'UTC, os.cpu_count() = {os.cpu_count()}, load before {_load()}', flush=True)
    print('command: ' + ' '.join(['python'] + cmd[1:]), flush=True)
    t0 = time.monotonic()
    proc = subprocess.run(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True)
    wall = time.monotonic() - t0
    per_file = collections.Counter()
    summary = ''
    for line in proc.stdout.splitlines():
        m = _DURATION.match(line)
        if m:
            per_file[m.group(3)] += float(m.group(1))
        m = _SUMMARY.match(line)
        if m:
            summary = m.group(1).strip('= ')
    if proc.returncode != 0:
        tail = proc.stdout.splitlines()[-60:]
        print('\n'.join(tail))
    print(f'\nworkers {args.workers}: {summary or "no summary line"}; load after {_load()}')
    print(f'wall time {wall:.0f} s ({wall / 60.0:.1f} min); goal {GOAL_S / 60.0:.0f} min '
          f'on 2 cores: {"met" if wall <= GOAL_S else "NOT met"}')
    total = sum(per_file.values())
    print(f'test time summed over the files {total:.0f} s: {total / wall:.2f} tests running '
          'at once on average')
    print(f'\nslowest {args.top} files (set-up + call + tear-down of their tests):')
    for name, s in per_file.most_common(args.top):
        print(f'  {s:7.1f} s  {name}')
    return 0 if proc.returncode == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
