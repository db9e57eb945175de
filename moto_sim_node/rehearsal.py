"""
rehearsal: the first ride and the faults of a real bike, rehearsed on ``driver_emulator``.

Runs what the README's bring-up runs, as separate processes on this ROS domain:
``driver_emulator`` (the pocket bike on its stand, pushed off at ``push_off_speed`` when the
stand releases it) and ``controller_node`` with ``config/first_ride.yaml``; arms the
controller through ``moto/arm`` as ``bike_operator arm`` does, and watches the ground truth
(evaluation only) and what the controller says (its terminal and ``/diagnostics``). Each
case injects one fault (a ``driver_emulator`` ``faults`` entry, a stalled controller
process, or the e-stop) at ``FAULT_AT`` seconds after the arm and reports::

    case | up | max speed | what the controller said | time to the word

Usage::

    python -m moto_sim_node.rehearsal [CASE ...] [--list] [--out DIR]

``make bench`` runs every case (``bench/bench_faults.py``); ``test/test_first_ride.py`` runs
the first ride and a combined fault ride. The processes of a case run in their own process
groups and are killed with them. Where the user may (root or ``CAP_SYS_NICE``), the
emulator and the controller run at nice ``PRIORITY_NICE``, as the controller does on the
bike's computer (docs/realtime.md): a rehearsal on a busy machine (a parallel test suite, a
build) then rehearses the bike, not the machine's load.
"""

import argparse
from dataclasses import dataclass, field
import math
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from typing import Dict, List, Optional, Tuple

from .runtime.cli import quiet_broken_pipe
from .runtime.dds import local_discovery_env

__all__ = ['CASES', 'Case', 'FIRST_RIDE_FILE', 'main', 'ride', 'RideResult']

REPO = Path(__file__).resolve().parent.parent
#: the controller parameters of the README's first ride
FIRST_RIDE_FILE = REPO / 'config' / 'first_ride.yaml'
#: the emulated bike: the pocket bike on its stand, pushed off at 2 m/s (a jog)
EMULATOR = {'params_file': 'pocket_bike', 'push_off_speed': 2.0}
#: the fault cases' ride: a 5 m circle at 3 m/s, the bike started in its steady turn (the
#: emulator's stand holds it rolling there until the first command); speed cap 3.5 m/s
CIRCLE_EMULATOR = {'params_file': 'pocket_bike', 'push_off_speed': 0.0, 'v0': 3.0,
                   'curvature0': 0.2}
CIRCLE_CONTROLLER = {'reference': '"{type: circle, radius: 5.0, speed: 3.0}"',
                     'speed_cap': 3.5}
#: when a case's fault starts, after the arm [s wall]
FAULT_AT = 6.0
#: nice value of the rehearsal's emulator and controller, where the user may lower it
PRIORITY_NICE = -10
_LOG = re.compile(r'^\[(\w+)\] \[(\d+\.\d+)\] \[([\w./]+)\]: (.*)$')


@dataclass(frozen=True)
class Case:
    """One rehearsal: a fault (or none), its words, and how long to ride."""

    name: str
    faults: str = ''                    #: driver_emulator faults (plant time since release)
    stall: float = 0.0                  #: SIGSTOP the controller this long at FAULT_AT [s]
    estop: bool = False                 #: publish moto/estop true at FAULT_AT
    duration: float = 14.0              #: wall time after the arm [s]
    circle: bool = True                 #: the 5 m circle at 3 m/s; False: the first ride
    words: Tuple[str, ...] = ()         #: what the controller should say (a regex each)
    stays_up: bool = True               #: expected to stay up


def _fault(kind: str, what: str, extra: str = '', duration: float = 1.0) -> str:
    key = 'actuator' if kind in ('stuck', 'slow') else 'topic'
    return (f'[{{kind: {kind}, {key}: {what}, at: {FAULT_AT:g}, duration: {duration:g}'
            f'{extra}}}]')


#: the cases of the fault table (bench/bench_faults.py)
CASES = (
    Case('first ride (push-off 2 m/s, 15 m circle anchored at the bike)', duration=16.0,
         circle=False, words=('engaged', 'anchored')),
    Case('e-stop on the first ride', estop=True, duration=16.0, circle=False,
         words=('e-stop', r'-> stopping', r'catch the bike', r'-> disarmed')),
    Case('odometry silent 3 s, first ride', _fault('dropout', 'odom', duration=3.0),
         circle=False, words=('odometry lost', 'straight and slow', 're-joined')),
    # the re-join from the straight line onto the 5 m circle is an upright start on a curve
    # of 10 deg of lean: the EIC does not hold it (docs/controller_node.md)
    Case('odometry silent 3 s', _fault('dropout', 'odom', duration=3.0),
         words=('odometry lost', 'straight and slow', 're-joined'), stays_up=False),
    Case('IMU frozen 1 s', _fault('freeze', 'imu'), words=('frozen', 'stopping'),
         stays_up=False),
    Case('encoders silent 1 s', _fault('dropout', 'encoders'),
         words=('encoders lost', 'stopping')),
    Case('steering stuck 1 s', _fault('stuck', 'steering'),
         words=('steering does not follow',), stays_up=False),
    Case('rear wheel stuck 4 s, with the e-stop', _fault('stuck', 'rear_wheel', duration=4.0),
         estop=True, words=('rear wheel does not follow',)),
    Case('controller stalled 0.2 s', stall=0.2, words=('stalled',)),
    Case('controller stalled 0.5 s', stall=0.5, words=('stalled',)),
)


@dataclass
class RideResult:
    """What a rehearsal saw."""

    case: str
    armed: str = ''                     #: the arm service's answer
    up: bool = False                    #: never fell (ground truth)
    v_max: float = 0.0                  #: ground truth [m/s]
    roll_max: float = 0.0               #: ground truth [rad]
    said: List[Tuple[float, str]] = field(default_factory=list)  #: (s after the fault, line)
    states: List[str] = field(default_factory=list)  #: the controller's states, in order
    fault_t: Optional[float] = None     #: wall time of the fault (epoch) [s]
    fell: Optional[float] = None        #: when the emulated bike fell, after the fault [s]
    log_dir: str = ''

    def first(self, pattern: str) -> Optional[Tuple[float, str]]:
        """Return the first line said at or after the fault that matches ``pattern``."""
        rx = re.compile(pattern)
        for t, text in self.said:
            if t >= -0.05 and rx.search(text):
                return t, text
        return None


def _may_raise_priority() -> bool:
    """Return whether this user may start a process at :data:`PRIORITY_NICE`."""
    import resource
    if os.geteuid() == 0:
        return True
    soft = resource.getrlimit(resource.RLIMIT_NICE)[0]      # the floor is 20 - soft
    return soft == resource.RLIM_INFINITY or 20 - soft <= PRIORITY_NICE


def _python_module(name: str, args, log: Path, env) -> subprocess.Popen:
    cmd = [sys.executable, '-m', f'moto_sim_node.{name}', '--ros-args', *args]
    if _may_raise_priority():       # every thread (DDS's too) starts at the raised priority
        cmd = ['nice', '-n', str(PRIORITY_NICE - os.nice(0)), *cmd]
    return subprocess.Popen(cmd, cwd=REPO, env=env, stdout=log.open('w'),
                            stderr=subprocess.STDOUT, start_new_session=True)


def _params(d: Dict) -> list:
    out = []
    for k, v in d.items():
        v = str(v).lower() if isinstance(v, bool) else v
        out += ['-p', f'{k}:={v}']
    return out


def _stop(p: Optional[subprocess.Popen]) -> None:
    if p is None or p.poll() is not None:
        return
    try:
        os.killpg(p.pid, signal.SIGCONT)
        os.killpg(p.pid, signal.SIGINT)
        p.wait(5.0)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        p.wait(5.0)


def _said(log: Path, node: str) -> List[Tuple[float, str, str]]:
    out = []
    for line in log.read_text(errors='replace').splitlines():
        m = _LOG.match(line)
        if m and m.group(3).endswith(node):
            out.append((float(m.group(2)), m.group(1), m.group(4)))
    return out


def ride(case: Case, out_dir: Optional[Path] = None, controller_overrides=None) -> RideResult:
    """Run one rehearsal (see the module); return what it saw."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Bool
    from std_srvs.srv import SetBool
    from .controller_node import ESTOP_QOS

    out_dir = Path(out_dir or tempfile.mkdtemp(prefix='rehearsal_'))
    out_dir.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    local_discovery_env(env)
    env['PYTHONPATH'] = os.pathsep.join([str(REPO)] + [
        p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p])
    res = RideResult(case.name, log_dir=str(out_dir))
    ctrl = dict(CIRCLE_CONTROLLER if case.circle else {}, **(controller_overrides or {}))
    emu = dict(CIRCLE_EMULATOR if case.circle else EMULATOR,
               faults=f'"{case.faults}"' if case.faults else '""')
    ctx = Context()
    rclpy.init(context=ctx)
    node = executor = thread = None
    procs = {}
    gt = []
    try:
        node = rclpy.create_node('rehearsal_probe', context=ctx)
        node.create_subscription(Odometry, 'ground_truth/odom', gt.append, 100)
        arm = node.create_client(SetBool, 'moto/arm')
        pub_estop = node.create_publisher(Bool, 'moto/estop', ESTOP_QOS)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        thread = threading.Thread(target=executor.spin, daemon=True)
        thread.start()
        procs['controller'] = _python_module(
            'controller_node', ['--params-file', str(FIRST_RIDE_FILE), *_params(ctrl)],
            out_dir / 'controller.log', env)
        procs['emulator'] = _python_module('driver_emulator', _params(emu),
                                           out_dir / 'emulator.log', env)
        if not arm.wait_for_service(timeout_sec=60.0):
            raise RuntimeError(f'no moto/arm service: {out_dir / "controller.log"}')
        deadline = time.monotonic() + 30.0
        while True:                      # as an operator does: until the sensors are there
            fut = arm.call_async(SetBool.Request(data=True))
            t_end = time.monotonic() + 5.0
            while not fut.done() and time.monotonic() < t_end:
                time.sleep(0.01)
            r = fut.result() if fut.done() else None
            res.armed = r.message if r is not None else 'no answer'
            if (r is not None and r.success) or time.monotonic() > deadline:
                break
            time.sleep(0.5)
        t_arm = res.fault_t = time.time()       # no fault: times are after the arm
        time.sleep(FAULT_AT)
        if case.stall > 0.0 or case.estop:
            res.fault_t = time.time()
        if case.stall > 0.0:
            os.killpg(procs['controller'].pid, signal.SIGSTOP)
            time.sleep(case.stall)
            os.killpg(procs['controller'].pid, signal.SIGCONT)
        if case.estop:
            pub_estop.publish(Bool(data=True))
        time.sleep(max(case.duration - (time.time() - t_arm), 0.0))
    finally:
        for p in procs.values():
            _stop(p)
        if executor is not None:
            executor.shutdown(timeout_sec=5.0)
        if thread is not None:
            thread.join(5.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    # the fault's time: the emulator's own line when it injected it
    emu_lines = _said(out_dir / 'emulator.log', 'driver_emulator')
    starts = [t for t, _, text in emu_lines if text.startswith('fault starts')]
    if case.faults and starts:
        res.fault_t = starts[0]
    for t, level, text in _said(out_dir / 'controller.log', 'controller_node'):
        res.said.append((t - (res.fault_t or t), f'{level} {text}'))
        m = re.match(r'state \w+ -> (\w+)', text)
        if m:
            res.states.append(m.group(1))
    falls = [t for t, _, text in emu_lines if 'has fallen' in text]
    speeds, rolls = [], []
    for m in gt:
        tw, q = m.twist.twist.linear, m.pose.pose.orientation
        speeds.append(math.hypot(tw.x, tw.y))
        rolls.append(abs(math.atan2(2.0 * (q.w * q.x + q.y * q.z),
                                    1.0 - 2.0 * (q.x * q.x + q.y * q.y))))
    with (out_dir / 'ground_truth.csv').open('w') as f:     # t [s after the fault], ...
        f.write('t,x,y,speed,roll\n')
        for m, v, r in zip(gt, speeds, rolls):
            st = m.header.stamp
            f.write(f'{st.sec + st.nanosec * 1e-9 - (res.fault_t or 0.0):.3f},'
                    f'{m.pose.pose.position.x:.3f},{m.pose.pose.position.y:.3f},{v:.3f},'
                    f'{r:.4f}\n')
    res.v_max = max(speeds, default=0.0)
    res.roll_max = max(rolls, default=0.0)
    # up: it never fell while moving (a bike brought to rest by the stop falls unless
    # someone catches it: nobody does here)
    fell_moving = [v for v, r in zip(speeds, rolls) if r > math.radians(40.0)][:1]
    res.up = bool(gt) and (not falls or (bool(fell_moving) and fell_moving[0] < 0.5))
    res.fell = (falls[0] - (res.fault_t or falls[0])) if falls else None
    return res


def _row(case: Case, r: RideResult) -> str:
    words = []
    for w in case.words:
        hit = r.first(w)
        words.append(f'{hit[1][:90]} (+{hit[0]:.2f} s)' if hit else f'NOT SAID: {w}')
    up = 'up' if r.up and r.fell is None else (
        f'up, at rest after the stop; fell uncaught at +{r.fell:.1f} s' if r.up
        else f'fell at +{r.fell:.2f} s' if r.fell is not None else 'fell')
    return (f'| {case.name} | {up} | {r.v_max:.2f} m/s | {"; ".join(words)} | '
            f'{" -> ".join(r.states)} |')


@quiet_broken_pipe
def main(argv=None) -> int:
    """Run the cases named (default: all) and print the fault table."""
    ap = argparse.ArgumentParser(prog='rehearsal', description=__doc__.split('\n\n')[0])
    ap.add_argument('cases', nargs='*', help='case names (substrings); default: all')
    ap.add_argument('--list', action='store_true', help='list the cases and exit')
    ap.add_argument('--out', type=Path, default=None, help='log directory (default: temp)')
    a = ap.parse_args(argv)
    if a.list:
        for c in CASES:
            print(c.name)
        return 0
    if not FIRST_RIDE_FILE.is_file():
        print(f'rehearsal: {FIRST_RIDE_FILE} not found: run it from the source tree '
              '(python -m moto_sim_node.rehearsal in the repository)', file=sys.stderr)
        return 2
    chosen = [c for c in CASES if not a.cases or any(n in c.name for n in a.cases)]
    if not chosen:
        print(f'rehearsal: no case matches {a.cases}', file=sys.stderr)
        return 2
    print('| case | ground truth | max speed | what the controller said (time after the '
          'fault) | its states |')
    print('|---|---|---|---|---|')
    bad = 0
    for i, c in enumerate(chosen):
        print(f'rehearsal: {i + 1}/{len(chosen)} {c.name} ...', file=sys.stderr, flush=True)
        r = ride(c, a.out / f'case{i}' if a.out else None)
        print(_row(c, r), flush=True)
        bad += (r.up != c.stays_up) or any(r.first(w) is None for w in c.words)
    return 1 if bad else 0


def _terminate(signum, frame):
    raise KeyboardInterrupt      # a SIGTERM ends the case's processes too (ride's finally)


if __name__ == '__main__':
    signal.signal(signal.SIGTERM, _terminate)
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        sys.exit(130)
