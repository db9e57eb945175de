"""
Benchmark the sweep CLI: the time of 50 cases per bike on 2 local workers (target <= 60 s).

For ``pocket_bike`` and ``table1_racing``: ``python -m moto_control.offline.sweep --bike B
--n 50 --workers 2 --no-progress --out runs/bench_sweep/B`` as a subprocess, the command a
user types (30 s a case, suite seed 0, a local dask cluster of 2 worker processes; the
cases drawn on the workers, then run there). Prints per bike: the wall time of the whole
command (start-up, draws, runs, table, plots), its CPU time (the command and its workers:
user + system of the reaped children), the load average before and after, the fraction
of cases up, and the median and total of the cases' own wall times (``wall_time``; of which
``loop_wall_time`` is the closed loop). The 60 s target is for 2 cores doing nothing else:
on a loaded machine compare the CPU times.

``--cluster``: the same once more against a running cluster, a ``dask scheduler`` and two
``dask worker`` (dask's CLI, loopback only, a free port) started here and stopped again,
through ``--scheduler tcp://127.0.0.1:PORT`` (the workers already up: their start-up is not
counted).

Run: ``make bench`` or ``.venv/bin/python bench/bench_sweep.py [--n 50] [--duration 30]
[--bikes pocket_bike,table1_racing] [--cluster]``.
"""

import argparse
import json
import os
from pathlib import Path
import resource
import signal
import socket
import subprocess
import sys
import time

REPO = Path(__file__).resolve().parent.parent
OUT = Path('runs/bench_sweep')
BIKES = ('pocket_bike', 'table1_racing')
TARGET = 60.0
DASK = Path(sys.executable).parent / 'dask'


def _env():
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(
        [str(REPO)] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p])
    return env


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_cli(bike: str, n: int, duration: float, out: Path, scheduler=None):
    """Run the sweep CLI once; return ``(wall [s], cpu [s], load before, load after)``."""
    cmd = [sys.executable, '-m', 'moto_control.offline.sweep', '--bike', bike, '--n', str(n),
           '--duration', str(duration), '--out', str(out), '--no-progress']
    cmd += ['--scheduler', scheduler] if scheduler else ['--workers', '2']
    load0 = os.getloadavg()[0]
    cpu0 = _children_cpu()
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=REPO, env=_env(), check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0, _children_cpu() - cpu0, load0, os.getloadavg()[0]


def report(bike, how, wall, cpu, load0, load1, out: Path):
    """Print one run's figures."""
    import pandas as pd
    df = pd.read_csv(out / 'table.csv')
    summary = json.loads((out / 'summary.json').read_text())
    up = next(iter(summary.values()))['fraction_up']
    verdict = 'within' if wall <= TARGET else 'OVER'
    print(f'{bike:14s} {how:22s} {len(df)} cases: {wall:6.1f} s wall ({verdict} {TARGET:g} s), '
          f'CPU {cpu:6.1f} s, load {load0:.2f} -> {load1:.2f}; up {up:.2f}; case wall '
          f'median {df["wall_time"].median():.2f} s, sum {df["wall_time"].sum():.1f} s '
          f'(loop {df["loop_wall_time"].sum():.1f} s)', flush=True)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _stop(proc):
    for sig, wait in ((signal.SIGINT, 10), (signal.SIGKILL, 10)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout=wait)
            break
        except subprocess.TimeoutExpired:
            pass
    proc.wait()


def start_cluster(log_dir: Path):
    """Start a scheduler and two workers (dask CLI, loopback); return ``(address, procs)``."""
    from dask.distributed import Client
    log_dir.mkdir(parents=True, exist_ok=True)
    address = f'tcp://127.0.0.1:{_free_port()}'
    procs = []

    def start(args, name):
        procs.append(subprocess.Popen([str(a) for a in args], cwd=log_dir, env=_env(),
                                      stdout=(log_dir / f'{name}.log').open('w'),
                                      stderr=subprocess.STDOUT, start_new_session=True))
    try:
        start([DASK, 'scheduler', '--host', '127.0.0.1', '--port', address.rsplit(':', 1)[1],
               '--no-dashboard'], 'scheduler')
        for i in (0, 1):
            start([DASK, 'worker', address, '--nthreads', 1, '--host', '127.0.0.1',
                   '--no-dashboard', '--local-directory', log_dir / f'w{i}'], f'worker{i}')
        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=60)
    except BaseException:
        for p in procs:
            _stop(p)
        raise
    return address, procs


def stop_cluster(address, procs):
    """Shut the cluster down (quicker than a worker's SIGINT), then stop every group."""
    from dask.distributed import Client
    try:
        with Client(address, timeout=10) as client:
            client.shutdown()
    except (OSError, TimeoutError):
        pass
    for p in procs:
        _stop(p)


def main(argv=None) -> int:
    """Run the sweep CLI per bike (and on a running cluster with --cluster); print figures."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0].strip())
    ap.add_argument('--n', type=int, default=50, help='cases per bike (50)')
    ap.add_argument('--duration', type=float, default=30.0, help='run length per case [s]')
    ap.add_argument('--bikes', default=','.join(BIKES), help='bikes, comma separated')
    ap.add_argument('--cluster', action='store_true',
                    help='also against a dask scheduler and two dask workers started here')
    a = ap.parse_args(argv)
    bikes = [b for b in a.bikes.split(',') if b]
    print(f'bench_sweep: {a.n} cases of {a.duration:g} s per bike, os.cpu_count() = '
          f'{os.cpu_count()}, load {os.getloadavg()[0]:.2f}', flush=True)
    for bike in bikes:
        out = OUT / bike
        wall, cpu, l0, l1 = run_cli(bike, a.n, a.duration, out)
        report(bike, 'local, 2 workers', wall, cpu, l0, l1, out)
    if a.cluster:
        address, procs = start_cluster(OUT / 'cluster')
        try:
            for bike in bikes:
                out = OUT / f'{bike}_cluster'
                wall, cpu, l0, l1 = run_cli(bike, a.n, a.duration, out, scheduler=address)
                report(bike, 'running cluster, 2 w.', wall, cpu, l0, l1, out)
        finally:
            stop_cluster(address, procs)
        print('  (running cluster: CPU is the CLI process alone; the workers run on)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
