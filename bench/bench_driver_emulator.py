"""
The controller against the driver emulator in real time, beside lockstep, and its latency limit.

1. Lockstep: ``demo`` on the scenario (sim_node lockstep, controller_node sync exact).
2. Emulated hardware: ``driver_emulator`` (IMU 200 Hz, encoders 50 Hz, odometry 20 Hz, best
   effort, sensor and command latency with jitter, drops, the motor watchdog; wall clock, no
   ``/clock``) + ``controller_node sync:=latest`` + ``bag_recorder``, one process each, for
   the scenario's duration of wall time; then ``bag_report`` on the bag, the same errors
   (cross-track against the true path after 5 s) as lockstep's.
3. ``--sweep``: the emulated run at growing sensor latency = command latency (jitter half of
   it), ``--sweep-duration`` each, until the bike falls: the largest latency at which it
   stays up.

Run: ``.venv/bin/python bench/bench_driver_emulator.py [--scenario NAME] [--sweep]
[--out DIR]``. Prints one line per run and writes ``DIR/bench.json``. The processes run on
a random ROS domain with localhost discovery; each in a process group of its own, stopped
(SIGINT, then SIGKILL) at the end.
"""

import argparse
import json
import os
from pathlib import Path
import random
import shutil
import signal
import subprocess
import sys
import time

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from moto_sim_node.logic.scenario import load_scenario  # noqa: E402
from moto_sim_node.runtime.parameters import DRIVER_EMULATOR_PARAMETERS  # noqa: E402

#: what the report needs (the 200 Hz driver topics are left out: on a 2-core machine shared
#: with other jobs the recorder's CPU is the controller's)
RECORDED = ['moto/command', 'moto/reference_path', 'moto/reference', 'ground_truth/odom',
            'ground_truth/state', 'diagnostics']
EMULATOR_NAMES = {row[0] for row in DRIVER_EMULATOR_PARAMETERS}
#: the controller's stale_timeout against drivers: five odometry periods at 20 Hz [s] (the
#: 0.1 s default is two, and two dropped odometry samples in a row would stop the bike)
STALE_TIMEOUT = 0.25


def _value(v) -> str:
    if isinstance(v, bool):
        return 'true' if v else 'false'
    return repr(v) if isinstance(v, float) else str(v)


def _start(module, args, params, log):
    cmd = [sys.executable, '-m', module, *args, '--ros-args']
    for k, v in params.items():
        cmd += ['-p', f'{k}:={_value(v)}']
    return subprocess.Popen(cmd, cwd=REPO, stdout=open(log, 'w'), stderr=subprocess.STDOUT,
                            env=dict(os.environ, PYTHONUNBUFFERED='1'), start_new_session=True)


def _stop(proc, timeout=30.0):
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGKILL, 10.0)):
        try:
            os.killpg(proc.pid, sig)
            proc.wait(timeout=wait)
            return
        except ProcessLookupError:
            return
        except subprocess.TimeoutExpired:
            continue


def _errors(summary: dict) -> dict:
    keys = ('cross_track_error_max_m', 'cross_track_error_rms_m', 'max_abs_roll_rad', 'fell',
            'fall_time_s', 'sim_time_s', 'wall_time_s')
    return {k: summary.get(k) for k in keys}


def lockstep(scenario, duration, out: Path) -> dict:
    """Run ``demo`` (lockstep) and return its errors."""
    out.mkdir(parents=True, exist_ok=True)
    subprocess.run([sys.executable, '-m', 'moto_sim_node.demo', '--scenario', scenario,
                    '--out', str(out), '--duration', str(duration)], cwd=REPO,
                   stdout=open(out / 'demo.log', 'w'), stderr=subprocess.STDOUT)
    return _errors(json.loads((out / 'summary.json').read_text()))


class _Monitor:
    """Watch the emulated run: the first command, the fall, the emulator's diagnostics."""

    def __init__(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState
        from moto_sim_node.runtime.qos import COMMAND_NEWEST_QOS, STREAM_REALTIME_QOS
        rclpy.init()
        self.rclpy = rclpy
        self.node = None
        self._make = lambda node: (
            node.create_subscription(JointState, 'moto/command', self._on_cmd,
                                     COMMAND_NEWEST_QOS),
            node.create_subscription(JointState, 'ground_truth/state', self._on_truth,
                                     STREAM_REALTIME_QOS),
            node.create_subscription(DiagnosticArray, 'diagnostics', self._on_diag, 100))
        self.reset()

    def reset(self):
        """Start afresh: a new node, so that nothing queued from the last run arrives."""
        if self.node is not None:
            self.node.destroy_node()
        self.node = self.rclpy.create_node('bench_driver_emulator')
        self._make(self.node)
        self.first_command = None
        self.fallen = False
        self.diag = {}

    def _on_cmd(self, _msg):
        if self.first_command is None:
            self.first_command = time.monotonic()

    def _on_truth(self, msg):
        try:
            self.fallen = self.fallen or msg.position[list(msg.name).index('fallen [1]')] > 0.5
        except ValueError:
            pass

    def _on_diag(self, msg):
        for st in msg.status:
            if st.name == 'driver_emulator: drivers':
                self.diag = {kv.key: kv.value for kv in st.values}

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.rclpy.spin_once(self.node, timeout_sec=0.05)

    def close(self):
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def emulated(sc, duration, out: Path, overrides: dict, mon: _Monitor) -> dict:
    """Run emulator + controller (sync latest) + recorder for ``duration`` s of wall time."""
    out.mkdir(parents=True, exist_ok=True)
    bag = out / 'bag'
    if bag.exists():
        shutil.rmtree(bag)
    procs = {}
    mon.reset()
    t_wall = time.monotonic()
    try:
        procs['recorder'] = _start('moto_sim_node.bag.recorder', ['-o', str(bag), *RECORDED],
                                   {'drain_timeout': 30.0}, out / 'recorder.log')
        ctrl = dict(sc.controller_parameters, sync='latest', use_sim_time=False,
                    stale_timeout=STALE_TIMEOUT)
        procs['controller'] = _start('moto_sim_node.controller_node', [], ctrl,
                                     out / 'controller.log')
        mon.spin(0.5)
        t_up = time.monotonic()
        while mon.node.count_publishers('moto/command') < 1 and time.monotonic() - t_up < 120:
            mon.spin(0.2)
        mon.spin(2.0)                   # the recorder subscribes at its next graph poll
        emu = {k: v for k, v in sc.sim_parameters.items() if k in EMULATOR_NAMES}
        emu.update(overrides)
        procs['emulator'] = _start('moto_sim_node.driver_emulator', [], emu,
                                   out / 'emulator.log')
        t_up = time.monotonic()
        while mon.first_command is None and time.monotonic() - t_up < 120:
            mon.spin(0.2)
        if mon.first_command is None:
            raise RuntimeError(f'no command within 120 s; see {out}/*.log')
        while time.monotonic() - mon.first_command < duration and not mon.fallen:
            mon.spin(0.2)
            dead = [k for k, p in procs.items() if p.poll() is not None]
            if dead:
                raise RuntimeError(f'{dead} exited early; see {out}/*.log')
        mon.spin(1.2)                   # the emulator's last diagnostics
    finally:
        for key in ('emulator', 'controller', 'recorder'):
            if key in procs:
                _stop(procs[key], timeout=60.0 if key == 'recorder' else 10.0)
    wall = time.monotonic() - t_wall
    subprocess.run([sys.executable, '-m', 'moto_sim_node.bag.report', str(bag), '--out',
                    str(out), '--wall-time', f'{wall:.3f}'], cwd=REPO,
                   stdout=open(out / 'report.log', 'w'), stderr=subprocess.STDOUT)
    res = _errors(json.loads((out / 'summary.json').read_text()))
    res['fell'] = bool(res['fell'] or mon.fallen)
    res['emulator'] = dict(overrides)
    res['emulator_diagnostics'] = mon.diag
    return res


def offline_delays(sc, delays, duration) -> list:
    """
    Run the scenario offline (``run_closed_loop``) with a command delay of whole periods.

    CPU-independent: the loop is sampled at 100 Hz exactly and the command of step k is
    applied from step k + d (on top of the one-period hold every sampled loop has). Path
    following from a straight start (``curvature0`` 0) only, the scenario numbers used as
    SAE numbers (the ROS run mirrors twice).
    """
    from moto_control.eic import EICConfig
    from moto_control.offline import cross_track, ERROR_WINDOW_START, run_closed_loop
    from moto_control.offline.cases import noise_from_parameters
    from moto_control.references import build_reference
    from moto_control.velocity_field import VelocityFieldGains
    from moto_dynamics.lagrangian.model import initial_state
    from moto_dynamics.params import load_params
    import numpy as np
    import yaml
    cp, spar = sc.controller_parameters, sc.sim_parameters
    plant = load_params(spar['params_file'])
    cfg = EICConfig.preset(cp.get('eic_preset', 'bike'), params=load_params(cp['params_file']))
    vf = VelocityFieldGains(beta1=cp.get('beta1', 0.0025), beta2=cp.get('beta2', 100.0),
                            length_scale=cp.get('length_scale', 10.0),
                            jerk_feedforward=cp.get('jerk_feedforward', 1.0))
    spec = yaml.safe_load(Path(cp['reference_file']).read_text())['reference']
    path = build_reference(spec if isinstance(spec, dict) else {'type': spec})
    noise = noise_from_parameters(spar)
    x0 = initial_state(plant, v0=spar['v0'], X=spar['x0'], Y=spar['y0'], psi=-spar['yaw0'])
    out = []
    for d in delays:
        log = run_closed_loop(plant, cfg, x0, duration, path=path, vf_gains=vf, noise=noise,
                              seed=spar['seed'], command_delay=d, record_every=5)
        t = log.col('t')
        win = t >= ERROR_WINDOW_START
        xy = np.column_stack([log.col('X'), log.col('Y')])[win]
        ct = np.abs(cross_track(path, xy)) if len(xy) else np.zeros(0)
        out.append({'delay_s': d * 0.01, 'fell': bool(log.fallen), 't_end': float(log.t_end),
                    'cross_track_error_max_m': float(ct.max()) if len(ct) else None,
                    'cross_track_error_rms_m': float(np.sqrt(np.mean(ct ** 2)))
                    if len(ct) else None,
                    'max_abs_roll_rad': float(np.abs(log.col('phi')).max())})
        print(f'offline, command delay {d * 10:3d} ms: fell={log.fallen} at {log.t_end:.1f} s,'
              f' cross-track max {out[-1]["cross_track_error_max_m"]}', flush=True)
    return out


def _line(label, r) -> str:
    ct = r.get('cross_track_error_max_m')
    rms = r.get('cross_track_error_rms_m')
    roll = r.get('max_abs_roll_rad')
    age = r.get('emulator_diagnostics', {}).get('command_age_median [s]')
    age_max = r.get('emulator_diagnostics', {}).get('command_age_max [s]')
    ct = ct if ct is None else f'{ct:.3f}'
    txt = (f'{label:34s} fell={str(r["fell"]):5s} cross-track max {ct}'
           f' m, RMS {rms if rms is None else f"{rms:.3f}"} m, max|roll| '
           f'{roll if roll is None else f"{roll * 57.29578:.1f}"} deg')
    if age is not None:
        txt += f', sensor->command age median {float(age) * 1e3:.1f} ms (max ' \
               f'{float(age_max) * 1e3:.1f} ms)'
    return txt


def main() -> int:
    """Run the comparison (and the sweep); print and write bench.json."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--scenario', default='figure8_path_following')
    ap.add_argument('--duration', type=float, default=None, help="default: the scenario's")
    ap.add_argument('--out', type=Path, default=REPO / 'runs' / 'bench_driver_emulator')
    ap.add_argument('--no-lockstep', action='store_true')
    ap.add_argument('--no-default', action='store_true', help='skip the default-timing run')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                    help='a driver_emulator parameter for every emulated run (float or int)')
    ap.add_argument('--offline-delays', default='',
                    help='command delays [control periods, 10 ms] of an offline run each, '
                         'e.g. 0,1,2,3,5,8 (CPU-independent)')
    ap.add_argument('--no-emulated', action='store_true', help='only lockstep / offline')
    ap.add_argument('--sweep', action='store_true', help='latency sweep until a fall')
    ap.add_argument('--sweep-duration', type=float, default=30.0)
    ap.add_argument('--latencies', default='0.02,0.05,0.1,0.15,0.2,0.3',
                    help='sensor = command latencies of the sweep [s], jitter half of each')
    a = ap.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(100, 200)))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    sc = load_scenario(a.scenario)
    base = {}
    for item in a.set:
        name, _, value = item.partition('=')
        base[name] = float(value) if '.' in value or 'e' in value else int(value)
    duration = a.duration or sc.duration
    results = {'scenario': sc.name, 'duration_s': duration}
    if not a.no_lockstep:
        results['lockstep'] = lockstep(a.scenario, duration, a.out / 'lockstep')
        print(_line('lockstep (sim_node, sync exact)', results['lockstep']), flush=True)
    if a.offline_delays:
        results['offline_delays'] = offline_delays(
            sc, [int(x) for x in a.offline_delays.split(',')], duration)
    if a.no_emulated:
        a.out.mkdir(parents=True, exist_ok=True)
        (a.out / 'bench.json').write_text(json.dumps(results, indent=2) + '\n')
        return 0
    mon = _Monitor()
    try:
        if not a.no_default:
            results['emulated'] = emulated(sc, duration, a.out / 'emulated', dict(base), mon)
            print(_line('driver_emulator (default timing)', results['emulated']), flush=True)
        if a.sweep:
            results['sweep'] = []
            for lat in (float(x) for x in a.latencies.split(',')):
                over = dict(base, sensor_latency=lat, sensor_jitter=lat / 2,
                            command_latency=lat, command_jitter=lat / 2)
                r = emulated(sc, a.sweep_duration, a.out / f'sweep_{lat * 1e3:g}ms', over, mon)
                results['sweep'].append(r)
                print(_line(f'latency {lat * 1e3:g} ms + U(0, {lat * 500:g}) ms, both ways', r),
                      flush=True)
                if r['fell']:
                    break
    finally:
        mon.close()
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / 'bench.json').write_text(json.dumps(results, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
