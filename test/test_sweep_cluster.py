"""
The sweep on an existing dask cluster: a real ``dask scheduler`` and two ``dask worker``.

The test starts the scheduler and two workers with dask's own command-line tools (the
``dask`` next to this Python), on loopback addresses only and on a port that was free, each
in a process group of its own, with the repository on the workers' ``PYTHONPATH`` (a real
cluster needs the package installed, at the same version, on every machine:
docs/envelope.md). It waits until the scheduler has written its address and both workers
have joined, runs the sweep CLI against the scheduler (``--scheduler tcp://127.0.0.1:PORT``),
and checks that the cases are the suite drawn here and the rows those of :func:`run_case`
here, all but the wall times, and that both workers ran cases. Every process group it
started is stopped at the end (SIGINT, then SIGKILL).
"""

import json
import os
from pathlib import Path
import signal
import socket
import subprocess
import sys
import time

from helpers.ros import REPO, ros_env, sigint_default, stop_group, wait_for
import pytest
import yaml

DASK = Path(sys.executable).parent / 'dask'
TIMEOUT = 90.0
#: the sweep: 4 short cases, both modes (case i: kind i % 2, mode i // 2)
N, SEED, DURATION, KINDS = 4, 3, 2.0, ('circle', 'spline')

pytestmark = pytest.mark.skipif(not DASK.is_file(), reason=f'no dask CLI at {DASK}')


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _start(args, log: Path, cwd: Path):
    """Start ``args`` in its own process group, stdout and stderr into ``log``."""
    env = ros_env()                              # the repository first on PYTHONPATH
    env.pop('DASK_DISTRIBUTED__SCHEDULER_ADDRESS', None)
    return subprocess.Popen([str(a) for a in args], cwd=cwd, env=env, stdout=log.open('w'),
                            stderr=subprocess.STDOUT, start_new_session=True,
                            preexec_fn=sigint_default)


def _tails(logs):
    return '\n'.join(f'--- {p.name}:\n' + '\n'.join(p.read_text().splitlines()[-15:])
                     for p in logs if p.is_file())


def test_sweep_on_a_running_scheduler_equals_the_local_rows(tmp_path):
    """Scheduler + two workers (dask CLI): the suite's cases, the local rows, both workers."""
    import pandas as pd

    from dask.distributed import Client
    from moto_control.envelope import load_envelope
    from moto_control.offline.sweep import run_case, WALL_FIELDS
    from moto_control.references.random_refs import random_suite
    # the local rows first: the cases' compiled code is then in numba's on-disk cache, so
    # neither worker spends its first seconds compiling (on a fresh clone the one that
    # compiled longer had all the cases taken by the other before it ran one)
    env = load_envelope('pocket_bike')
    cases = random_suite(env, N, SEED, duration=DURATION, bike='pocket_bike', kinds=KINDS)
    local_rows = [run_case(c) for c in cases]
    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    info = tmp_path / 'scheduler.json'
    logs = [tmp_path / f'{name}.log' for name in ('scheduler', 'worker0', 'worker1', 'sweep')]
    procs = []
    try:
        procs.append(_start([DASK, 'scheduler', '--host', '127.0.0.1', '--port', port,
                             '--no-dashboard', '--scheduler-file', info], logs[0], tmp_path))
        assert wait_for(lambda: info.is_file() and info.stat().st_size > 0, TIMEOUT), \
            _tails(logs)
        assert wait_for(lambda: json.loads(info.read_text() or '{}').get('address'), 5.0) \
            == address, _tails(logs)
        for i in (0, 1):
            procs.append(_start([DASK, 'worker', address, '--name', f'w{i}', '--nthreads', 1,
                                 '--host', '127.0.0.1', '--no-dashboard',
                                 '--local-directory', tmp_path / f'w{i}'],
                                logs[1 + i], tmp_path))
        with Client(address, timeout=TIMEOUT) as client:
            client.wait_for_workers(2, timeout=TIMEOUT)
            out = tmp_path / 'sweep'
            sweep = _start([sys.executable, '-m', 'moto_control.offline.sweep',
                            '--scheduler', address, '--bike', 'pocket_bike', '--n', N,
                            '--seed', SEED, '--duration', DURATION, '--kinds', *KINDS,
                            '--out', out, '--no-progress'], logs[3], REPO)
            procs.append(sweep)
            t0 = time.monotonic()
            assert sweep.wait(timeout=TIMEOUT) == 0, _tails(logs)
            took = time.monotonic() - t0
            # both workers ran cases (each imported the loop to run one)
            ran = client.run(lambda: 'moto_control.offline.loop' in sys.modules)
            assert sorted(ran.values()) == [True, True], ran
            client.shutdown()                   # scheduler and workers end (quicker than INT)
        assert yaml.safe_load((out / 'cases.yaml').read_text()) == cases
        assert [c['mode'] for c in cases] == ['tracking', 'tracking', 'path_following',
                                              'path_following']
        remote = pd.read_csv(out / 'table.csv')
        local_csv = tmp_path / 'local.csv'
        pd.DataFrame(local_rows).to_csv(local_csv, index=False)
        local = pd.read_csv(local_csv)
        assert list(remote.columns) == list(local.columns)
        assert 'error' not in remote
        for k in local.columns:
            if k in WALL_FIELDS:
                continue
            same = (remote[k] == local[k]) | (remote[k].isna() & local[k].isna())
            assert same.all(), (k, list(remote[k]), list(local[k]))
        assert took < TIMEOUT
    finally:
        for proc in procs:                  # every group at once: workers take seconds
            _signal_group(proc.pid, signal.SIGINT)
        for proc in reversed(procs):
            stop_group(proc)
        for proc in procs:                  # nothing left in any group (once reaped)
            assert wait_for(lambda: not _group_alive(proc.pid), 10.0), \
                f'process group {proc.pid} still has processes'


def _signal_group(pgid: int, sig) -> None:
    try:
        os.killpg(pgid, sig)
    except ProcessLookupError:
        pass


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True
