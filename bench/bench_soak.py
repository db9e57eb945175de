"""
Soak the realtime loop: sim_node (realtime) + controller_node (sync latest) + bag_recorder.

Usage::

    .venv/bin/python bench/bench_soak.py [MINUTES] [--interval S] [--out DIR]

Runs the three processes as a user runs them on this machine (fault case 4 of
test/test_faults.py) for MINUTES (default 10) of wall time: eq. (68) path following from
(0, 40) at 0.1 m/s with the paper's noise, the sim paced by the wall clock
(``mode:=realtime``), the controller on its 100 Hz timer (``sync:=latest``,
``use_sim_time:=true``), the recorder writing every topic to ``DIR/bag`` (default: a
temporary directory, removed at the end). An in-process monitor
prints every ``--interval`` wall seconds (default 60):

- ``rss``: resident memory of each process [MB] (``/proc/<pid>/status`` VmRSS);
- ``lag``: for each ``/moto/command`` the monitor receives, the newest sample stamp it has
  received (``/ground_truth/state``) minus the command's stamp (the sample it answers), in sim
  milliseconds: median, p99 and max over the interval (measured from the stamps here, not
  from the nodes' deadline diagnostics);
- ``cmds``: commands received in the interval;
- ``late``, ``dropped``: the sim's ``commands_late`` and ``commands_dropped`` (its
  ``sim_node: command`` diagnostics, cumulative), ``failsafe``: the sim's failsafe flag;
- ``safe``: safe commands of the controller (cumulative, ``controller_node: control``);
- ``deadline ERR``: ``controller_node: deadline`` / ``sim_node: deadline`` statuses at ERROR
  (the loop fell behind by more than ``deadline_behind_limit``) in the interval, and the
  largest ``behind`` each reported [ms]; the summary names each node's first ERROR and, if
  the bike fell, how long before the fall it came;
- ``up``: whether the bike is up (``fallen [1]`` of ``/ground_truth/state``), and the sim time;
- ``load``: the 1-minute load average (``uptime``).

Exit status 0 when the bike stayed up, 1 when it fell, 2 when a process died. Without
``ROS_DOMAIN_ID`` the run takes a random private domain (localhost discovery).
"""

import argparse
import os
from pathlib import Path
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

REPO = Path(__file__).resolve().parent.parent
NS = 1_000_000_000
SIM = ('mode:=realtime', 'x0:=0.0', 'y0:=40.0', 'yaw0:=0.0', 'v0:=0.1', 'seed:=1')
CTRL = ('use_sim_time:=true', 'sync:=latest', 'reference:=eq68', 'eic_preset:=paper',
        'jerk_feedforward:=0.0')


def _env() -> dict:
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(
        [str(REPO)] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p])
    env['PYTHONUNBUFFERED'] = '1'
    return env


def _spawn(module: str, args, log: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m', module, *args], cwd=REPO, env=_env(),
                            stdout=log.open('w'), stderr=subprocess.STDOUT,
                            start_new_session=True)


def _stop(p: subprocess.Popen, timeout: float = 15.0) -> None:
    if p.poll() is None:
        try:
            os.killpg(p.pid, signal.SIGINT)
        except ProcessLookupError:
            return
    try:
        p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait()


def _rss_mb(pid: int) -> float:
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float('nan')


def _deadline_cell(deadlines) -> str:
    errors, behind = deadlines
    return (f'{errors["ctrl"]}/{errors["sim"]} ({behind["ctrl"]:.0f}/{behind["sim"]:.0f})')


def _deadline_summary(mon) -> str:
    """Say whether the deadline diagnostics fired, and how long before a fall."""
    parts = []
    for node, name in (('ctrl', 'controller_node'), ('sim', 'sim_node')):
        first = mon.dl_first[node]
        parts.append(f'{name}: deadline ERROR first at sim t {first[0]:.2f} s ({first[1]})'
                     if first else f'{name}: no deadline ERROR')
    text = '; '.join(parts)
    if mon.fall_t is not None:
        firsts = [f[0] for f in mon.dl_first.values() if f is not None and f[0] <= mon.fall_t]
        text += (f'; fell at sim t {mon.fall_t:.2f} s, ' + (
            f'{mon.fall_t - min(firsts):.2f} s after the first deadline ERROR' if firsts
            else 'with no deadline ERROR before it'))
    return text


def _pct(values, q):
    if not values:
        return float('nan')
    v = sorted(values)
    return v[min(len(v) - 1, int(q * len(v)))]


class Monitor:
    """Stamps, diagnostics and the fall flag, from a node of its own."""

    def __init__(self):
        """Create the node and its subscriptions (best effort, as a viewer would)."""
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        from moto_sim_node.runtime import qos
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from sensor_msgs.msg import JointState
        self.rclpy = rclpy
        self.error_level = DiagnosticStatus.ERROR
        self.ctx = Context()
        rclpy.init(context=self.ctx, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('soak_monitor', context=self.ctx)
        self.lock = threading.Lock()
        self.newest = None            # newest ground-truth stamp [ns]
        self.fallen = False
        self.lags = []                # this interval [s sim]
        self.cmds = 0
        self.sim_values = {}
        self.ctrl_values = {}
        self.fall_t = None            # sim time of the first fallen sample [s]
        # deadline statuses: this interval's ERROR count and max behind [ms] per node, and
        # the sim time of each node's first deadline ERROR (the stamp of its diagnostics)
        self.dl_errors = {'ctrl': 0, 'sim': 0}
        self.dl_behind = {'ctrl': 0.0, 'sim': 0.0}
        self.dl_first = {'ctrl': None, 'sim': None}
        self.deadlines = (dict(self.dl_errors), dict(self.dl_behind))
        be = qos.SENSOR_BEST_EFFORT_QOS
        self.node.create_subscription(JointState, '/ground_truth/state', self._on_gt, be)
        self.node.create_subscription(JointState, '/moto/command', self._on_cmd, be)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag,
                                      qos.DIAGNOSTICS_QOS)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.thread = threading.Thread(target=self.ex.spin, daemon=True)
        self.thread.start()

    def _on_gt(self, m):
        k = m.header.stamp.sec * NS + m.header.stamp.nanosec
        try:
            fallen = m.position[list(m.name).index('fallen [1]')] > 0.5
        except ValueError:
            fallen = False
        with self.lock:
            if self.newest is None or k > self.newest:
                self.newest = k
            if fallen and self.fall_t is None:
                self.fall_t = k / NS
            self.fallen = self.fallen or fallen

    def _on_cmd(self, m):
        k = m.header.stamp.sec * NS + m.header.stamp.nanosec
        with self.lock:
            self.cmds += 1
            if self.newest is not None:
                self.lags.append((self.newest - k) / NS)

    def _on_diag(self, m):
        t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
        for s in m.status:
            values = {kv.key: kv.value for kv in s.values}
            with self.lock:
                if s.name == 'sim_node: command':
                    self.sim_values = values
                elif s.name == 'controller_node: control':
                    self.ctrl_values = values
                elif s.name in ('controller_node: deadline', 'sim_node: deadline'):
                    node = 'ctrl' if s.name.startswith('controller') else 'sim'
                    try:
                        behind = float(values.get('behind [ms]', 'nan'))
                    except ValueError:
                        behind = float('nan')
                    if behind == behind:
                        self.dl_behind[node] = max(self.dl_behind[node], behind)
                    if s.level == self.error_level:
                        self.dl_errors[node] += 1
                        if self.dl_first[node] is None:
                            self.dl_first[node] = (t, s.message)

    def take(self):
        """Return and reset the interval's figures."""
        with self.lock:
            out = (list(self.lags), self.cmds, dict(self.sim_values), dict(self.ctrl_values),
                   self.fallen, self.newest)
            self.deadlines = (dict(self.dl_errors), dict(self.dl_behind))
            self.lags, self.cmds = [], 0
            self.dl_errors = {'ctrl': 0, 'sim': 0}
            self.dl_behind = {'ctrl': 0.0, 'sim': 0.0}
        return out

    def close(self):
        """Stop spinning and shut the context down."""
        self.ex.shutdown(timeout_sec=5.0)
        self.thread.join(5.0)
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)


def main(argv=None) -> int:
    """Run the soak; print a line per interval and a summary."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[1])
    ap.add_argument('minutes', nargs='?', type=float, default=10.0,
                    help='wall time to run [min] (default 10)')
    ap.add_argument('--interval', type=float, default=60.0,
                    help='wall time between report lines [s] (default 60)')
    ap.add_argument('--out', type=Path, default=None,
                    help='keep the bag and the logs here (default: a temporary directory)')
    a = ap.parse_args(argv)
    if 'ROS_DOMAIN_ID' not in os.environ:
        os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(1, 200))
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    out = a.out or Path(tempfile.mkdtemp(prefix='bench_soak_'))
    out.mkdir(parents=True, exist_ok=True)
    mon = Monitor()
    procs = {}
    status = 0
    try:
        procs['rec'] = _spawn('moto_sim_node.bag.recorder',
                              ['-o', str(out / 'bag'), '--use-sim-time'], out / 'rec.log')
        procs['ctrl'] = _spawn('moto_sim_node.controller_node',
                               ['--ros-args'] + [x for p in CTRL for x in ('-p', p)],
                               out / 'ctrl.log')
        time.sleep(3.0)             # the controller and the recorder up before the sim starts
        procs['sim'] = _spawn('moto_sim_node.sim_node',
                              ['--ros-args'] + [x for p in SIM for x in ('-p', p)],
                              out / 'sim.log')
        print(f'soak: {a.minutes:g} min, domain {os.environ["ROS_DOMAIN_ID"]}, logs in {out}',
              flush=True)
        print('  min | rss sim/ctrl/rec [MB] | lag med/p99/max [ms] | cmds | late | dropped '
              '| failsafe | safe | deadline ERR ctrl/sim (max behind ms) | up (sim t) | load',
              flush=True)
        t0 = time.monotonic()
        end = t0 + 60.0 * a.minutes
        next_line = t0 + a.interval
        all_lags, first_fall = [], None
        while time.monotonic() < end:
            dead = [k for k, p in procs.items() if p.poll() is not None]
            if dead:
                print(f'soak: {", ".join(dead)} exited', flush=True)
                status = 2
                break
            time.sleep(min(0.5, max(0.0, next_line - time.monotonic())))
            if time.monotonic() < next_line:
                continue
            next_line += a.interval
            lags, cmds, sv, cv, fallen, newest = mon.take()
            all_lags += lags
            if fallen and first_fall is None:
                first_fall = (time.monotonic() - t0, newest / NS if newest else None)
            rss = '/'.join(f'{_rss_mb(procs[k].pid):.0f}' for k in ('sim', 'ctrl', 'rec'))
            print(f'{(time.monotonic() - t0) / 60.0:5.1f} | {rss:>21} | '
                  f'{1e3 * _pct(lags, 0.5):6.1f}/{1e3 * _pct(lags, 0.99):6.1f}/'
                  f'{1e3 * (max(lags) if lags else float("nan")):6.1f} | {cmds:5d} | '
                  f'{sv.get("commands_late", "-"):>4} | {sv.get("commands_dropped", "-"):>7} '
                  f'| {sv.get("failsafe", "-"):>8} | {cv.get("safe_commands", "-"):>4} | '
                  f'{_deadline_cell(mon.deadlines):>36} | '
                  f'{"no" if fallen else "yes"} ({(newest or 0) / NS:.1f} s) | '
                  f'{os.getloadavg()[0]:.2f}', flush=True)
        lags, _, sv, cv, fallen, newest = mon.take()
        all_lags += lags
        print(f'soak: {(time.monotonic() - t0) / 60.0:.1f} min wall, sim time '
              f'{(newest or 0) / NS:.1f} s; lag over the run median '
              f'{1e3 * _pct(all_lags, 0.5):.1f} ms, p99 {1e3 * _pct(all_lags, 0.99):.1f} ms, max '
              f'{1e3 * (max(all_lags) if all_lags else float("nan")):.1f} ms; late '
              f'{sv.get("commands_late")}, dropped {sv.get("commands_dropped")}; bike '
              + ('fell' + (f' (seen at {first_fall[0]:.0f} s wall)' if first_fall else '')
                 if fallen else 'up'), flush=True)
        print('soak: ' + _deadline_summary(mon), flush=True)
        if status == 0 and fallen:
            status = 1
    finally:
        for k in ('sim', 'ctrl', 'rec'):
            if k in procs:
                _stop(procs[k])
        mon.close()
        if a.out is None:
            shutil.rmtree(out, ignore_errors=True)
    return status


if __name__ == '__main__':
    sys.exit(main())
