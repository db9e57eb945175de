"""
The ROS loop side by side: rclpy's executor against moto_sim_node.runtime.event_loop, in one run.

Prints, with the date and the machine's ``uptime`` load at each measurement:

- **lockstep** (``demo``: recorder + lockstep sim + controller + the demo's monitor, full bag):
  the real-time factor of the running part (first sample to last, start-up apart) and CPU ms
  per 10 ms step per process (``summary.json`` ``cpu_ms_per_step``, from ``/proc/<pid>/stat``),
  for :data:`CONFIGS` (today's code: rclpy's executor, the monitor taking every sample, the
  recorder waking per delivery; the event loop with the demo's defaults; the same with the
  evaluation-only topics at 10 Hz), interleaved ``--repeats`` times; medians and the ratio;
- **realtime** 100 Hz with the recorder: IMU receipt -> command receipt median / p99 / max in
  a probe in this process (as ``bench/bench_latency.py``), and the controller's own step
  latency from its ``controller_node: deadline`` status, per loop;
- **offline** closed loop (:func:`moto_control.offline.loop.run_closed_loop`, the default scenario
  ``figure8_path_following``'s numbers: eq. 68 path following, Table 1 bike, paper noise):
  sim seconds per wall second.

Run: ``.venv/bin/python bench/bench_loop.py [--duration 20] [--repeats 2] [--latency 20]
[--baseline REV]`` (``--baseline``: a fourth lockstep column, git revision REV's demo with its
own defaults, from a temporary worktree, interleaved with the others).
"""

import argparse
import datetime
import json
import os
from pathlib import Path
import signal
import statistics
import subprocess
import sys
import tempfile
import time

REPO = Path(__file__).resolve().parent.parent
LOOPS = ('executor', 'waitset')
#: the lockstep configurations: name -> demo options. 'executor' is today's code (rclpy's
#: executor everywhere, the monitor taking every sample, the recorder waking per delivery)
CONFIGS = {
    'executor': ['--event-loop', 'executor', '--monitor', 'every', '--recorder-interval', '0'],
    'waitset': ['--event-loop', 'waitset'],
    'waitset_eval10': ['--event-loop', 'waitset', '--evaluation-rate', '10'],
}


def _load() -> str:
    return ', '.join(f'{x:.2f}' for x in os.getloadavg())


def _median(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def lockstep_run(config: str, duration: float, out: Path, tree: Path = REPO) -> dict:
    """
    Run the demo once with ``CONFIGS[config]``; return its summary figures and the load.

    :param tree: the checkout to run (``--baseline``: another revision's, with its defaults)
    """
    load = _load()
    options = CONFIGS.get(config, [])
    proc = subprocess.run([sys.executable, '-m', 'moto_sim_node.demo', '--scenario',
                           'figure8_path_following', '--duration', f'{duration:g}', '--out',
                           str(out)] + options,
                          cwd=tree, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    summary_file = out / 'summary.json'
    if not summary_file.exists():
        return {'error': proc.stdout[-2000:], 'load': load}
    s = json.loads(summary_file.read_text())
    counts = s.get('message_counts', {})
    return {'rtf': s.get('real_time_factor'), 'startup': s.get('startup_wall_time_s'),
            'cpu': s.get('cpu_ms_per_step', {}), 'load': load, 'messages': sum(counts.values()),
            'ctl_p99': s.get('deadlines', {}).get('controller_node', {}).get('p99_ms'),
            'fell': s.get('fell')}


def realtime_latency(loop: str, seconds: float) -> dict:
    """IMU receipt -> command receipt in realtime with the recorder; return the figures."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from moto_sim_node.runtime.qos import COMMAND_QOS, DIAGNOSTICS_QOS, SENSOR_QOS
    from sensor_msgs.msg import Imu, JointState
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    tmp = Path(tempfile.mkdtemp(prefix='bench_loop_rt_'))
    ev = ['-p', f'event_loop:={loop}']
    procs = [
        subprocess.Popen([sys.executable, '-m', 'moto_sim_node.bag.recorder', '-o',
                          str(tmp / 'bag'), '--use-sim-time', '--ros-args'] + ev, env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO),
        subprocess.Popen([sys.executable, '-m', 'moto_sim_node.sim_node', '--ros-args', '-p',
                          'mode:=realtime', '-p', 'params_file:=table1_racing', '-p', 'x0:=0.0',
                          '-p', 'y0:=40.0', '-p', 'v0:=0.1']
                         + ev, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         cwd=REPO),
        subprocess.Popen([sys.executable, '-m', 'moto_sim_node.controller_node', '--ros-args',
                          '-p', 'use_sim_time:=true', '-p', 'params_file:=table1_racing',
                          '-p', 'reference:=eq68', '-p', 'auto_arm:=true',
                          '-p', 'engage_speed:=0.0'] + ev, env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO),
    ]
    rclpy.init()
    node = rclpy.create_node('bench_loop_probe')
    t_imu, lat, deadline = {}, [], {}

    def stamp(msg):
        return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    def on_imu(msg):
        t_imu[stamp(msg)] = time.monotonic_ns()

    def on_cmd(msg):
        now = time.monotonic_ns()
        t = t_imu.pop(stamp(msg), None)
        if t is not None:
            lat.append((now - t) * 1e-6)

    def on_diag(msg):
        for st in msg.status:
            if st.name.endswith(': deadline'):
                deadline[st.name] = {kv.key: kv.value for kv in st.values}

    node.create_subscription(Imu, 'imu/data', on_imu, SENSOR_QOS)
    node.create_subscription(JointState, 'moto/command', on_cmd, COMMAND_QOS)
    node.create_subscription(DiagnosticArray, 'diagnostics', on_diag, DIAGNOSTICS_QOS)
    load = _load()
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds + 60.0:
            rclpy.spin_once(node, timeout_sec=0.05)
            if len(lat) > 200 and time.monotonic() - t0 > seconds:
                break
        load = _load()
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGINT)
        for p in reversed(procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
        node.destroy_node()
        rclpy.try_shutdown()
    rx = sorted(lat[100:])       # skip the start (discovery, first steps)
    if len(rx) < 20:
        return {'error': f'only {len(rx)} answered samples', 'load': load}
    ctl = deadline.get('controller_node: deadline', {})
    sim = deadline.get('sim_node: deadline', {})
    return {'n': len(rx), 'median': statistics.median(rx),
            'p99': rx[int(0.99 * (len(rx) - 1))], 'max': rx[-1], 'load': load,
            'ctl_median': ctl.get('run median [ms]'), 'ctl_p99': ctl.get('run p99 [ms]'),
            'sim_p99': sim.get('run p99 [ms]'), 'sim_behind': sim.get('max behind [ms]'),
            'sim_period_p99': sim.get('period p99 [ms]')}


def offline_rtf(duration: float) -> dict:
    """Run the default scenario's loop offline (no ROS); return sim seconds per wall second."""
    from moto_control.offline import paper_path_following, run_closed_loop
    from moto_control.velocity_field import VelocityFieldGains
    from moto_sim_node.logic.scenario import load_scenario
    sc = load_scenario('figure8_path_following')
    ctl = sc.controller_parameters
    vf = VelocityFieldGains(beta1=ctl.get('beta1', 0.0025), beta2=ctl.get('beta2', 100.0))

    def run(T):
        return run_closed_loop(**paper_path_following(T, vf, seed=0))
    run(0.5)            # warm-up: compilation and caches
    t0 = time.perf_counter()
    log = run(duration)
    wall = time.perf_counter() - t0
    return {'rtf': log.t_end / wall, 'sim': log.t_end, 'wall': wall, 'load': _load(),
            'step_us_median': float(statistics.median(log.step_us))}


def _fmt(v, spec='.2f'):
    return 'n/a' if v is None else format(v, spec)


def main(argv=None) -> int:
    """Measure and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=20.0, help='lockstep sim time [s]')
    ap.add_argument('--repeats', type=int, default=2, help='lockstep runs per loop')
    ap.add_argument('--latency', type=float, default=20.0,
                    help='realtime wall time per loop [s]; 0 skips')
    ap.add_argument('--offline', type=float, default=20.0, help='offline sim time [s]; 0 skips')
    ap.add_argument('--baseline', metavar='REV',
                    help='also run the demo of git revision REV (its defaults; a temporary '
                         'worktree, this venv) in the same rounds: the code before a change')
    a = ap.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if 'ROS_DOMAIN_ID' not in os.environ:
        os.environ['ROS_DOMAIN_ID'] = str(100 + os.getpid() % 100)
    start = datetime.datetime.now(datetime.timezone.utc)
    print(f'bench_loop: {start:%Y-%m-%d %H:%M} UTC, {os.cpu_count()} cores, load {_load()}',
          flush=True)
    tmp = Path(tempfile.mkdtemp(prefix='bench_loop_'))
    names = list(CONFIGS)
    trees = {}
    if a.baseline:
        tree = tmp / 'baseline'
        made = subprocess.run(['git', 'worktree', 'add', '--detach', str(tree), a.baseline],
                              cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True)
        if made.returncode != 0:
            print(f'bench_loop: --baseline {a.baseline}: {made.stdout.strip()}',
                  file=sys.stderr)
            return 2
        rev = subprocess.run(['git', 'rev-parse', '--short', a.baseline], cwd=REPO,
                             stdout=subprocess.PIPE, text=True).stdout.strip()
        names.append(f'baseline {rev}')
        trees[names[-1]] = tree
    runs = {loop: [] for loop in names}
    try:
        _lockstep_rounds(a, names, trees, runs, tmp)
    finally:
        for tree in trees.values():
            subprocess.run(['git', 'worktree', 'remove', '--force', str(tree)], cwd=REPO,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _print_results(a, names, runs, start)
    return 0


def _lockstep_rounds(a, names, trees, runs, tmp) -> None:
    """Run every configuration ``a.repeats`` times, interleaved, alternating the order."""
    for r in range(a.repeats):
        for loop in (names if r % 2 == 0 else names[::-1]):     # interleaved, alternating
            res = lockstep_run(loop, a.duration, tmp / f'{loop.replace(" ", "_")}_{r}',
                               trees.get(loop, REPO))
            runs[loop].append(res)
            if 'error' in res:
                print(f'  lockstep {loop} #{r}: FAILED\n{res["error"]}', flush=True)
                continue
            cpu = res['cpu']
            print(f'  lockstep {loop:16s} #{r}: {res["rtf"]:.2f}x real time, CPU/step '
                  + ', '.join(f'{k} {v:.2f}' for k, v in cpu.items())
                  + f' ms; {res["messages"]} msgs; load {res["load"]}', flush=True)


def _print_results(a, names, runs, start) -> None:
    """Realtime and offline runs, then the table."""
    lat = {}
    if a.latency > 0:
        for loop in LOOPS:
            lat[loop] = realtime_latency(loop, a.latency)
            print(f'  realtime {loop:8s}: {lat[loop]}', flush=True)
    off = offline_rtf(a.offline) if a.offline > 0 else None

    def med(loop, get):
        return _median([get(x) for x in runs[loop] if 'error' not in x])
    rows = [('lockstep RTF, running part [x]', lambda x: x['rtf'])]
    procs = sorted({k for loop in names for x in runs[loop] if 'error' not in x
                    for k in x['cpu']}, key=lambda k: (k == 'total', k))
    rows += [(f'CPU ms/step {k}', lambda x, k=k: x['cpu'].get(k)) for k in procs]
    rows += [('controller step p99 (lockstep) [ms]', lambda x: x['ctl_p99'])]
    print(f'\nbench_loop ({start:%Y-%m-%d %H:%M} UTC, {os.cpu_count()} cores; loads per run '
          'above; lockstep medians of', a.repeats, f'run(s) of {a.duration:g} s sim)')
    print('(ratio: how many times better the waitset column is than the executor column; '
          'eval 10 Hz: ground truth and controller state at 10 Hz)')
    base = names[3] if len(names) > 3 else None
    if base:
        print(f'(ratio to {base}: how many times better the waitset column is than that '
              'revision, run as its demo runs by default)')
    extra = f' {base:>16s} | {"ratio":>6s} |' if base else ''
    print(f'| {"figure":38s} | {"executor":>9s} | {"waitset":>9s} | {"ratio":>6s} | '
          f'{"waitset, eval 10 Hz":>19s} |' + extra)
    print(f'|{"-" * 40}|{"-" * 11}|{"-" * 11}|{"-" * 8}|{"-" * 21}|'
          + (f'{"-" * 18}|{"-" * 8}|' if base else ''))

    def better(name, old, new):
        if not (old and new):
            return None
        return new / old if name.startswith('lockstep RTF') else old / new
    for name, get in rows:
        e, w, w10 = (med(c, get) for c in names[:3])
        line = (f'| {name:38s} | {_fmt(e):>9s} | {_fmt(w):>9s} | '
                f'{_fmt(better(name, e, w)):>6s} | {_fmt(w10):>19s} |')
        if base:
            b = med(base, get)
            line += f' {_fmt(b):>16s} | {_fmt(better(name, b, w)):>6s} |'
        print(line)
    for key, name in (('median', 'realtime IMU->command median [ms]'),
                      ('p99', 'realtime IMU->command p99 [ms]'),
                      ('max', 'realtime IMU->command max [ms]'),
                      ('ctl_p99', 'realtime controller step p99 [ms]'),
                      ('sim_p99', 'realtime sim pacing lateness p99 [ms]'),
                      ('sim_period_p99', '  the same, last report period [ms]')):
        vals = []
        for loop in LOOPS:
            v = lat.get(loop, {}).get(key)
            vals.append(None if v in (None, 'nan') else float(v))
        ratio = vals[0] / vals[1] if all(vals) else None
        print(f'| {name:38s} | {_fmt(vals[0]):>9s} | {_fmt(vals[1]):>9s} | {_fmt(ratio):>6s} | '
              f'{"":>19s} |')
    if off:
        print(f'| {"offline closed loop RTF [x]":38s} | {_fmt(off["rtf"], ".1f"):>21s} | '
              f'{"":>6s} | {"":>19s} |')
        print(f'offline: {off["sim"]:.1f} s sim in {off["wall"]:.2f} s wall, controller step '
              f'median {off["step_us_median"]:.0f} us; load {off["load"]}')
    print('realtime loads: ' + '; '.join(f'{k} {v.get("load")}' for k, v in lat.items()))
    print(f'end load {_load()}')


if __name__ == '__main__':
    sys.exit(main())
