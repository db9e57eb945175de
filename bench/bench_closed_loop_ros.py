"""
Benchmark the closed loop through the real ROS nodes: sim_node (lockstep) + controller_node.

Usage::

    .venv/bin/python bench/bench_closed_loop_ros.py [--duration S] [--seed N] [--sweep]

Scenario (Yi and Zhang, Sec. 5.4): eq. (68) path following on the Table 1 bike from (0, 40) in
``odom`` (ENU) at 0.1 m/s heading east, beta1 = 0.0025, beta2 = 100, the paper's sensor noise,
100 Hz. ``sim_node`` (``mode:=lockstep``) and ``controller_node`` (``use_sim_time:=true``) run
as two subprocesses, as a user starts them in two terminals; an in-process subscriber records
``/ground_truth/odom``, ``/ground_truth/state``, ``/moto/command`` and
``/moto/controller_state`` (and subscribes to the sensor topics, so the lockstep sim, started
with ``lockstep_min_subscribers:=2``, waits for it too and nothing is lost to discovery).

Prints: fell or not, the cross-track error from ``/ground_truth/odom`` against the eq. (68)
path in ENU (max and RMS after the first 5 s), the loop time (tau reaching 40 s, from
``/moto/controller_state``), the same figures of the same scenario run offline
(:func:`moto_control.offline.loop.run_closed_loop`, no ROS) for comparison, peak slip angles
(``/ground_truth/state``), the controller step cost (median and p99 of ``step_us [us]``: sensor
conversion, estimator, field and EIC, without the publishing), the lockstep real-time factor
(sim time over wall time, first to last sample; the recorder's own load included) and the CPU
time of both processes. ``--sweep`` adds beta2 in {50, 100, 200}: max error after 5 s and mean
tau_dot after 5 s. Figures only, no assertions. Without ``ROS_DOMAIN_ID`` in the environment
the run takes a random private domain (localhost discovery), so that other ROS processes on
the machine cannot answer the lockstep sim.
"""

import argparse
from collections import defaultdict
import json
import math
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time

from moto_control.references import eq68
from moto_dynamics import frames
from moto_sim_node.runtime import qos
from nav_msgs.msg import Odometry
import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import Imu, JointState

REPO = Path(__file__).resolve().parent.parent
NS = 1_000_000_000
#: the eq. (68) start of the issue, in odom (ENU)
SIM_EQ68 = {'mode': 'lockstep', 'x0': 0.0, 'y0': 40.0, 'yaw0': 0.0, 'v0': 0.1, 'seed': 1,
            'lockstep_min_subscribers': 2}
RECORDED = ('/ground_truth/odom', '/ground_truth/state', '/moto/command',
            '/moto/controller_state')
CTRL_EQ68 = {'use_sim_time': True, 'mode': 'path_following', 'reference': 'eq68',
             'beta1': 0.0025, 'beta2': 100.0}


def _stamp(stamp) -> int:
    return stamp.sec * NS + stamp.nanosec


class Recorder(Node):
    """Record ground truth, commands and the controller state as plain tuples."""

    def __init__(self, context):
        """Subscribe to the recorded topics and (counting only) to the sensor topics."""
        super().__init__('closed_loop_recorder', context=context)
        self.lock = threading.Lock()
        self.gt = []           # (t_ns, x, y, roll)
        self.state = []        # (t_ns, values) of /ground_truth/state
        self.state_names = None
        self.cmd = []          # (t_ns, (steer rate, front, rear))
        self.ctrl = []         # (t_ns, values) of /moto/controller_state
        self.ctrl_names = None
        self.wall = {}         # first / last wall time of a ground-truth sample
        self.counts = defaultdict(int)
        self.fallen = False
        self.create_subscription(Odometry, '/ground_truth/odom', self._on_gt,
                                 qos.GROUND_TRUTH_QOS)
        self.create_subscription(JointState, '/ground_truth/state', self._on_state,
                                 qos.GROUND_TRUTH_QOS)
        self.create_subscription(JointState, '/moto/command', self._on_cmd, qos.COMMAND_QOS)
        self.create_subscription(JointState, '/moto/controller_state', self._on_ctrl,
                                 qos.GROUND_TRUTH_QOS)

    def arm(self) -> None:
        """
        Subscribe (counting only) to the sensor topics.

        A lockstep sim with ``lockstep_min_subscribers:=2`` waits for these, so calling this
        once the recorder has discovered every publisher it records means that nothing is
        lost to discovery at the start.
        """
        for topic, typ in (('/imu/data', Imu), ('/odom', Odometry),
                           ('/joint_states', JointState)):
            self.create_subscription(typ, topic, lambda m, t=topic: self._count(t),
                                     qos.SENSOR_QOS)

    def publishers_seen(self) -> bool:
        """Return True once every recorded topic has a publisher in the graph."""
        return all(self.count_publishers(t) >= 1 for t in RECORDED)

    def _count(self, topic):
        self.counts[topic] += 1

    def _on_gt(self, m):
        q = m.pose.pose.orientation
        roll, _ = frames.quaternion_to_roll_yaw((q.x, q.y, q.z, q.w))
        now = time.monotonic()
        with self.lock:
            self.gt.append((_stamp(m.header.stamp), m.pose.pose.position.x,
                            m.pose.pose.position.y, roll))
            self.wall.setdefault('first', now)
            self.wall['last'] = now

    def _on_state(self, m):
        if self.state_names is None:
            self.state_names = list(m.name)
            self._i_fallen = self.state_names.index('fallen [1]')
        with self.lock:
            self.state.append((_stamp(m.header.stamp), list(m.position)))
        if m.position[self._i_fallen] > 0.5:
            self.fallen = True

    def _on_cmd(self, m):
        with self.lock:
            self.cmd.append((_stamp(m.header.stamp), tuple(m.velocity)))

    def _on_ctrl(self, m):
        if self.ctrl_names is None:
            self.ctrl_names = list(m.name)
        with self.lock:
            self.ctrl.append((_stamp(m.header.stamp), list(m.position)))

    def sim_time(self) -> float:
        """Return the stamp of the last ground-truth sample [s] (0 before any)."""
        with self.lock:
            return self.gt[-1][0] / NS if self.gt else 0.0

    def column(self, which: str, name: str) -> np.ndarray:
        """Return one named entry of ``/ground_truth/state`` or ``/moto/controller_state``."""
        rows, names = ((self.state, self.state_names) if which == 'state'
                       else (self.ctrl, self.ctrl_names))
        if not rows:
            return np.empty(0)
        i = names.index(name)
        return np.array([r[1][i] for r in rows])


def _ros_value(v) -> str:
    """Return ``v`` as the YAML of a ``-p name:=value`` override (strings double-quoted)."""
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, str):
        return json.dumps(v)      # a YAML mapping such as {type: circle} stays a string
    return repr(v)


def _env() -> dict:
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    env['PYTHONPATH'] = os.pathsep.join(
        [str(REPO)] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p])
    return env


def spawn(module: str, params: dict, log: Path) -> subprocess.Popen:
    """Start ``python -m moto_sim_node.<module> --ros-args -p k:=v ...``; output to ``log``."""
    args = [sys.executable, '-m', f'moto_sim_node.{module}', '--ros-args']
    for k, v in params.items():
        args += ['-p', f'{k}:={_ros_value(v)}']
    return subprocess.Popen(args, cwd=REPO, env=_env(), stdout=log.open('w'),
                            stderr=subprocess.STDOUT)


def stop(p: subprocess.Popen, timeout: float = 10.0) -> None:
    """SIGINT the process, then kill it if it does not exit within ``timeout``."""
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    try:
        p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()


def run_pair(sim_params: dict, ctrl_params: dict, duration: float, timeout: float = 300.0,
             after_fall: float = 0.2) -> Recorder:
    """
    Run sim_node and controller_node as subprocesses until ``duration`` of sim time.

    Stops early ``after_fall`` [s] of sim time after a fall. Returns the recorder (its
    ``wall`` holds the wall times of the first and last ground-truth sample, ``logs`` the
    processes' output).

    :param sim_params: sim_node parameters (``mode: lockstep`` for a repeatable run)
    :param ctrl_params: controller_node parameters
    :param duration: sim time to cover [s]
    :param timeout: wall-time limit [s]
    """
    assert sim_params.get('lockstep_min_subscribers', 1) == 2 or sim_params.get('mode') != \
        'lockstep', 'the lockstep sim must wait for the recorder too'
    ctx = Context()
    # no rclpy signal handler: Ctrl-C raises KeyboardInterrupt here and the finally below
    # stops both processes
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    rec = Recorder(ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(rec)
    spin = threading.Thread(target=ex.spin, daemon=True)
    spin.start()
    tmp = Path(tempfile.mkdtemp(prefix='closed_loop_ros_'))
    procs = {}
    rec.logs = {}
    t_fall = None
    try:
        for name, params in (('sim_node', sim_params), ('controller_node', ctrl_params)):
            procs[name] = spawn(name, params, tmp / f'{name}.log')
        deadline = time.monotonic() + timeout
        armed = None
        while time.monotonic() < deadline:
            if armed is None and rec.publishers_seen():
                armed = time.monotonic()
            elif armed is not None and armed > 0 and time.monotonic() - armed > 0.5:
                rec.arm()           # the lockstep sim starts once these exist
                armed = -1.0
            t = rec.sim_time()
            if t >= duration:
                break
            if rec.fallen:
                t_fall = t if t_fall is None else t_fall
                if t >= t_fall + after_fall:
                    break
            dead = [k for k, p in procs.items() if p.poll() is not None]
            if dead:
                break
            time.sleep(0.02)
    finally:
        # the controller first: the lockstep sim then stalls, and the recorder drains what
        # is still queued for it before the sim goes
        rec.cpu = {k: _cpu_seconds(p.pid) for k, p in procs.items()}
        if 'controller_node' in procs:
            stop(procs['controller_node'])
        _drain(rec)
        for p in procs.values():
            stop(p)
        ex.shutdown(timeout_sec=5.0)
        spin.join(5.0)
        rec.destroy_node()
        rclpy.try_shutdown(context=ctx)
        for k in procs:
            rec.logs[k] = (tmp / f'{k}.log').read_text()
    rec.returncodes = {k: p.returncode for k, p in procs.items()}
    return rec


def _cpu_seconds(pid: int) -> float:
    """Return the CPU time (user + system) a running process has used [s]."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            fields = f.read().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    except (OSError, IndexError, ValueError):
        return math.nan


def _drain(rec: Recorder, quiet: float = 0.3, timeout: float = 20.0) -> None:
    """Wait until the recorder has received nothing new for ``quiet`` seconds."""
    end = time.monotonic() + timeout
    last, t_last = None, time.monotonic()
    while time.monotonic() < end:
        n = (len(rec.gt), len(rec.state), len(rec.cmd), len(rec.ctrl))
        if n != last:
            last, t_last = n, time.monotonic()
        elif time.monotonic() - t_last > quiet:
            return
        time.sleep(0.02)


def cross_track(path, rec: Recorder, t0: float = 5.0) -> np.ndarray:
    """Return the distance of each ground-truth C2 position after ``t0`` to the path (ENU)."""
    from moto_control.offline import closest_distances
    with rec.lock:
        pts = [(x, y) for t, x, y, _ in rec.gt if t >= t0 * NS]
    return closest_distances(path, pts)


def _rms(a) -> float:
    return float(math.sqrt(np.mean(np.square(a)))) if len(a) else math.nan


def report(rec: Recorder, path) -> dict:
    """Return the figures of a recorded eq. (68) run."""
    cte = cross_track(path, rec)
    tau = rec.column('ctrl', 'tau [s]')
    t_ctrl = np.array([r[0] for r in rec.ctrl]) / NS
    i = int(np.argmax(tau >= 40.0)) if tau.size and tau.max() >= 40.0 else None
    step = rec.column('ctrl', 'step_us [us]')
    t_end = rec.gt[-1][0] / NS if rec.gt else 0.0
    t_start = rec.gt[0][0] / NS if rec.gt else 0.0
    wall = rec.wall.get('last', 0.0) - rec.wall.get('first', 0.0)
    tau_dot = rec.column('ctrl', 'tau_dot [1]')
    m = t_ctrl >= 5.0
    return {
        'fell': rec.fallen, 'sim_time': t_end, 'samples': len(rec.gt), 'commands': len(rec.cmd),
        'cte_max': float(cte.max()) if cte.size else math.nan, 'cte_rms': _rms(cte),
        'loop_time': float(t_ctrl[i]) if i is not None else math.nan,
        'slip_front': float(np.abs(rec.column('state', 'slip_angle_front [rad]')).max()),
        'slip_rear': float(np.abs(rec.column('state', 'slip_angle_rear [rad]')).max()),
        'max_roll': float(max(abs(r) for *_, r in rec.gt)) if rec.gt else math.nan,
        'step_median': float(np.median(step)) if step.size else math.nan,
        'step_p99': float(np.percentile(step, 99)) if step.size else math.nan,
        'rtf': (t_end - t_start) / wall if wall > 0 else math.nan, 'wall': wall,
        'tau_dot_mean': float(tau_dot[m].mean()) if m.any() else math.nan,
        'tau_end': float(tau[-1]) if tau.size else math.nan,
        'cpu': dict(getattr(rec, 'cpu', {})),
    }


def offline_figures(duration: float, seed: int) -> dict:
    """Return loop time and cross-track error of the same run offline (no ROS)."""
    from moto_control.offline import closest_distances, paper_path_following, run_closed_loop
    from moto_control.velocity_field import VelocityFieldGains
    path = eq68()
    vf = VelocityFieldGains(beta1=CTRL_EQ68['beta1'], beta2=CTRL_EQ68['beta2'])
    log = run_closed_loop(**paper_path_following(duration, vf, path=path, seed=seed))
    t, tau = log.col('t'), log.col('tau')
    m = t >= 5.0
    cte = closest_distances(path, zip(log.col('X')[m], log.col('Y')[m]))
    return {'loop_time': float(t[np.argmax(tau >= 40.0)]) if tau.max() >= 40.0 else math.nan,
            'cte_max': float(cte.max()) if cte.size else math.nan, 'cte_rms': _rms(cte)}


def _fail_note(rec: Recorder) -> str:
    bad = {k: c for k, c in rec.returncodes.items() if c not in (0, -signal.SIGINT, None)}
    if not bad and rec.gt:
        return ''
    return ' | process exit codes %s; logs:\n%s' % (
        rec.returncodes, '\n'.join(f'--- {k}\n{v[-2000:]}' for k, v in rec.logs.items()))


def main(argv=None) -> int:
    """Run the eq. (68) loop (and optionally the beta2 sweep); print the figures."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[1])
    ap.add_argument('--duration', type=float, default=45.0, help='sim time [s] (default 45)')
    ap.add_argument('--seed', type=int, default=1, help='sensor-noise seed (default 1)')
    ap.add_argument('--sweep', action='store_true', help='also sweep beta2 in {50, 100, 200}')
    a = ap.parse_args(argv)
    if 'ROS_DOMAIN_ID' not in os.environ:
        # a private DDS domain on this host: other runs on the machine (the default domain 0,
        # other engineers' tests) neither disturb the lockstep pair nor are disturbed by it
        os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(101, 200))
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    path = eq68()
    sim = dict(SIM_EQ68, seed=a.seed)
    print('== eq. (68) path following through sim_node (lockstep) + controller_node ==')
    print('sim_node', ' '.join(f'{k}:={_ros_value(v)}' for k, v in sim.items()))
    print('controller_node', ' '.join(f'{k}:={_ros_value(v)}' for k, v in CTRL_EQ68.items()))
    print(f'ROS_DOMAIN_ID={os.environ["ROS_DOMAIN_ID"]}')
    rec = run_pair(sim, CTRL_EQ68, a.duration)
    r = report(rec, path)
    print(f'{"FELL" if r["fell"] else "stayed up"} over {r["sim_time"]:.2f} s of sim time '
          f'({r["samples"]} samples, {r["commands"]} commands recorded)' + _fail_note(rec))
    print(f'cross-track error after 5 s (ground truth vs eq. 68 in ENU): max '
          f'{r["cte_max"]:.3f} m, RMS {r["cte_rms"]:.3f} m (target: max <= 0.3 m)')
    off = offline_figures(a.duration, a.seed)
    print(f'one loop (tau reaching 40 s): {r["loop_time"]:.1f} s (paper: about 65 s); tau at '
          f'the end {r["tau_end"]:.2f} s')
    print(f'the same scenario offline (moto_control.offline.loop, no ROS, SAE numbers): loop '
          f'{off["loop_time"]:.1f} s, cross-track after 5 s max {off["cte_max"]:.3f} m, RMS '
          f'{off["cte_rms"]:.3f} m (noise drawn alike, applied to the mirror image)')
    print(f'peak slip angles: front {math.degrees(r["slip_front"]):.1f} deg, rear '
          f'{math.degrees(r["slip_rear"]):.1f} deg (paper: 15, 6); max |roll| '
          f'{math.degrees(r["max_roll"]):.1f} deg')
    print(f'controller step (estimator + field + EIC, in the node): median '
          f'{r["step_median"]:.0f} us, p99 {r["step_p99"]:.0f} us')
    print(f'lockstep real-time factor: {r["rtf"]:.2f} ({r["sim_time"]:.1f} s sim in '
          f'{r["wall"]:.1f} s wall)')
    print('process CPU time (start-up included): ' + ', '.join(
        f'{k} {c:.1f} s' for k, c in r['cpu'].items()))
    if a.sweep:
        print('== beta2 sweep (Fig. 16 trend: larger beta2, smaller error and lower tau_dot) ==')
        for b2 in (50.0, 100.0, 200.0):
            rs = report(run_pair(sim, dict(CTRL_EQ68, beta2=b2), a.duration), path)
            print(f'beta2 = {b2:5.0f}: {"FELL, " if rs["fell"] else ""}max error after 5 s '
                  f'{rs["cte_max"]:.3f} m, RMS {rs["cte_rms"]:.3f} m, mean tau_dot after 5 s '
                  f'{rs["tau_dot_mean"]:.4f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
