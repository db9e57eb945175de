"""
The main job behind ``make demo``: a scenario run by separate ROS processes, then a report.

It starts ``bag_recorder``, ``sim_node`` (lockstep) and ``controller_node`` as three
processes, as a user would in three terminals, runs the scenario as fast as the machine
allows with a progress line, shuts everything down cleanly and writes ``bag_report``'s report::

    python -m moto_sim_node.demo [--scenario NAME|PATH] [--out DIR] [--duration S]

``--scenario`` is a file in ``config/scenarios/`` (default :data:`DEFAULT_SCENARIO`,
``pocket_figure8``: the pocket bike's velocity-field path following of a 24 m x 36 m figure-8
with the paper's sensor noise; ``figure8_path_following`` is the paper's eq. 68 run) or any
path; ``--out`` (default ``runs/latest``) receives ``bag/`` (rosbag2, MCAP), ``report/*.png``,
``summary.json`` and the processes' logs. Start-up, so that the bag holds every message from
the first: the recorder, the controller (it publishes nothing before sensor data) and the sim
start together; the sim, in lockstep, waits for the command publisher and three subscribers
per sensor topic (controller, recorder, and this process's gate); once the recorder
subscribes to every controller and sim topic, the gate opens and sample 0 goes out. At the
end the sim, the controller and the recorder are stopped in that order (the recorder drains
what is queued and closes the bag), and the report is written in this process
(``bag_report``'s code, its imports loaded while the processes stop). Two lines give the
times from the command on: ``demo: started in S s`` at sample 0, and ``demo: done in S s:
start-up, running part, shutdown, report`` at the end. Exit status: 0 the bike stayed up, 1
it fell (the bag and report are still written), 2 a set-up error (bad scenario, a process
failed).

The run is isolated: unless ``ROS_DOMAIN_ID`` is set, it picks a random domain in 100-200
(printed, so ``ros2 topic echo`` or Foxglove can join it), and discovery is localhost-only
unless ``ROS_AUTOMATIC_DISCOVERY_RANGE`` says otherwise. Fast DDS participants re-announce
themselves every 0.25 s (:mod:`moto_sim_node.runtime.dds`, unless the user set a profile file).
"""

import json
import math
import os
from pathlib import Path
import random
import shutil
import signal
import subprocess
import sys
import time
from types import SimpleNamespace

from .runtime.cli import (ArgumentParser, EXIT_BAD_INPUT, EXIT_BROKEN_PIPE, EXIT_INTERRUPTED,
                          EXIT_TERMINATED, quiet_broken_pipe, silence_stdout, wants_help)
from .runtime.interrupts import interrupt_handler, sigint_handler

__all__ = ['DEFAULT_SCENARIO', 'main']

#: the scenario ``make demo`` runs: the product's bike, the pocket bike
DEFAULT_SCENARIO = 'pocket_figure8'

# relative names, as the nodes use them (resolved in the root namespace here); /clock is global
_SIM_TOPICS = ('/clock', 'imu/data', 'odom', 'joint_states', 'ground_truth/odom',
               'ground_truth/state', 'robot_description')
#: the sim's tf topics, awaited when tf2_msgs imports (the bag then shows the bike moving in
#: Foxglove's 3D panel); without it the sim warns and publishes neither
_TF_TOPICS = ('tf', 'tf_static')
_CONTROLLER_TOPICS = ('moto/command', 'moto/reference', 'moto/controller_state',
                      'moto/reference_path')


def _process_age() -> float:
    """Return how long ago this process started [s] (Linux ``/proc``; 0 when unreadable)."""
    try:
        with open('/proc/self/stat') as f:
            start_ticks = int(f.read().rpartition(')')[2].split()[19])
        with open('/proc/uptime') as f:
            uptime = float(f.read().split()[0])
        return max(0.0, uptime - start_ticks / os.sysconf('SC_CLK_TCK'))
    except (OSError, ValueError, IndexError):
        return 0.0


#: monotonic time of the command's start: the phase times the demo prints count from it
_T_COMMAND = time.monotonic() - _process_age()


# -- the checked scenarios, kept between runs ---------------------------------------------------

#: what :func:`_load_scenario` keeps of a scenario (moto_sim_node.logic.scenario.Scenario)
_SCENARIO_FIELDS = ('name', 'path', 'description', 'model', 'plant_params', 'mode', 'duration',
                    'seed', 'sim_parameters', 'controller_parameters')
#: checked scenarios kept, at most (the oldest go)
_SCENARIO_CACHE_SIZE = 32
_CACHE_VERSION = 2


def _scenario_cache_file(name_or_path) -> Path:
    """Return the cache file of ``--scenario name_or_path`` as given here (cwd, interpreter)."""
    import hashlib
    key = json.dumps([_CACHE_VERSION, str(name_or_path), os.getcwd(), sys.executable,
                      sys.version, os.environ.get('MOTO_NO_JIT', '')])
    return _cache_dir() / f'{hashlib.sha256(key.encode()).hexdigest()[:32]}.json'


def _cache_dir() -> Path:
    """Return the directory of the checked scenarios (beside the package's bytecode)."""
    return Path(__file__).resolve().parent / '__pycache__' / 'demo_scenarios'


def _cached_scenario(name_or_path):
    """
    Return the scenario :func:`_load_scenario` checked before, if nothing it read changed.

    Checking a scenario (its envelope, the plant's steady turn) takes a second or two, and
    the imports it needs as long again: with every file it read (the scenario, the parameter
    sets, the code of every module then loaded) unchanged in size and time, its result is the
    same. None: not kept, or something changed (then it is checked again).
    """
    try:
        entry = json.loads(_scenario_cache_file(name_or_path).read_text())
        for path, mtime_ns, size, digest in entry['files']:
            st = os.stat(path)
            if st.st_mtime_ns != mtime_ns or st.st_size != size or (
                    digest and _digest(path) != digest):
                return None
        return SimpleNamespace(**entry['scenario'])
    except (OSError, ValueError, KeyError, TypeError):
        return None


#: files whose time and size are enough (code: as Python's own bytecode cache checks it);
#: the others (the scenario, the parameter sets) are compared by content too
_CODE = ('.py', '.pyc', '.so')


def _digest(path: str) -> str:
    import hashlib
    with open(path, 'rb') as f:
        return hashlib.sha256(f.read()).hexdigest()


#: the files opened while a scenario is checked (an audit hook records them; None: not now)
_opened = None
_hooked = False


def _on_audit(event, args):
    if _opened is not None and event == 'open' and args and isinstance(args[0], (str, bytes)):
        _opened.add(os.path.abspath(os.fsdecode(args[0])))


def _load_scenario(name_or_path):
    """
    Check a scenario (moto_sim_node.logic.scenario.load_scenario) and keep its result.

    :raises ScenarioError: as load_scenario (a refused scenario is not kept)
    """
    global _opened, _hooked
    if not _hooked:
        sys.addaudithook(_on_audit)
        _hooked = True
    _opened = set()
    try:
        from .logic.scenario import load_scenario
        sc = load_scenario(name_or_path)
        opened, _opened = _opened, None
    finally:
        _opened = None
    fields = {k: getattr(sc, k) for k in _SCENARIO_FIELDS}
    fields['path'] = str(fields['path'])
    files = opened | {m.__file__ for m in list(sys.modules.values())
                      if isinstance(getattr(m, '__file__', None), str)}
    try:
        stats = [(f, os.stat(f)) for f in sorted(files)
                 if os.path.isfile(f) and not f.startswith(('/proc/', '/sys/', '/dev/'))]
        _store_scenario(name_or_path, {
            'scenario': fields,
            'files': [(f, st.st_mtime_ns, st.st_size,
                       '' if f.endswith(_CODE) or f not in opened else _digest(f))
                      for f, st in stats]})
    except (OSError, TypeError, ValueError):
        pass        # not kept: the next run checks it again
    return SimpleNamespace(**fields)


def _store_scenario(name_or_path, entry: dict) -> None:
    target = _scenario_cache_file(name_or_path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f'{target.name}.{os.getpid()}.tmp')
    tmp.write_text(json.dumps(entry))
    os.replace(tmp, target)
    kept = sorted(target.parent.glob('*.json'), key=lambda f: f.stat().st_mtime)
    for old in kept[:-_SCENARIO_CACHE_SIZE]:
        old.unlink(missing_ok=True)


def _have_tf2_msgs() -> bool:
    try:
        import tf2_msgs.msg  # noqa: F401
    except ImportError:
        return False
    return True


def _ros_value(v) -> str:
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _spawn(args, log: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m'] + args, stdout=log.open('w'),
                            stderr=subprocess.STDOUT, env=dict(os.environ, PYTHONUNBUFFERED='1'))


def _stop_all(procs: dict, interrupted: bool, closed=None) -> None:
    """
    Stop sim, controller and recorder in that order; a Ctrl-C meanwhile kills what is left.

    The controller outlives the sim by the sim's exit (its last diagnostics reach the bag),
    and the recorder outlives both: it drains what is queued and closes the bag.

    :param interrupted: the run was stopped by Ctrl-C, which a terminal also sent to the
        children: the recorder gets a moment to close the bag on that one signal (a second
        one would make it skip the drain)
    :param closed: callable, True once the bag is closed: then the recorder may still be
        exiting (:func:`_reap` waits for it); None waits for its exit
    """
    try:
        for key in ('sim', 'controller', 'recorder'):
            if key not in procs:
                continue
            if key == 'recorder' and interrupted:
                try:
                    procs[key].wait(timeout=3.0)
                except subprocess.TimeoutExpired:
                    pass
            _stop(procs[key], timeout=90.0 if key == 'recorder' else 10.0,
                  done=closed if key == 'recorder' else None)
    except KeyboardInterrupt:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
        raise


def _node_args(module: str, params: dict) -> list:
    out = [f'moto_sim_node.{module}', '--ros-args']
    for k, v in params.items():
        out += ['-p', f'{k}:={_ros_value(v)}']
    return out


def _stop(p: subprocess.Popen, timeout: float = 20.0, done=None) -> None:
    """
    Send SIGINT to ``p``; wait until it exits (kill it after ``timeout`` [s]).

    :param done: callable: stop waiting as soon as it returns True (``p`` may still run)
    """
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    deadline = time.monotonic() + timeout
    try:
        while done is not None and p.poll() is None:
            if done():
                return
            if time.monotonic() > deadline:
                raise subprocess.TimeoutExpired(p.args, timeout)
            time.sleep(0.01)
        p.wait(timeout=max(0.0, deadline - time.monotonic()))
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()


def _reap(procs: dict, timeout: float = 90.0) -> None:
    """Wait for the processes still exiting (after :func:`_stop_all` with ``closed``)."""
    for p in procs.values():
        if p.poll() is None:
            try:
                p.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
            except KeyboardInterrupt:
                p.kill()
                p.wait()
                raise


def _cpu_s(pid) -> float:
    """Return the CPU time (user + system) of process ``pid`` [s]; NaN when unreadable."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            fields = f.read().rpartition(')')[2].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    except (OSError, ValueError, IndexError):
        return math.nan


def _cpu_times(procs: dict) -> dict:
    """Return ``{process: CPU time [s]}`` for the children and this process (``demo``)."""
    out = {k: _cpu_s(p.pid) for k, p in procs.items()}
    t = os.times()
    out['demo'] = t.user + t.system
    return out


def _cpu_per_step(first: dict, last: dict, steps: int) -> dict:
    """Return ``{process: CPU [ms] per step}`` of the running part (Linux ``/proc``)."""
    if steps <= 0:
        return {}
    out = {k: 1e3 * (last[k] - first[k]) / steps for k in last if k in first}
    out = {k: round(v, 3) for k, v in out.items() if math.isfinite(v)}
    out['total'] = round(sum(out.values()), 3)
    return out


def _print_timing(summary: dict) -> None:
    """Print the running part's RTF, CPU per step and the deadlines of sim and controller."""
    if summary.get('real_time_factor') is not None and 'run_wall_time_s' in summary:
        print(f"demo: running part {summary['run_sim_time_s']:.1f} s sim in "
              f"{summary['run_wall_time_s']:.1f} s wall ({summary['real_time_factor']:.2f}x "
              f"real time); start-up {summary['startup_wall_time_s']:.1f} s")
    cpu = summary.get('cpu_ms_per_step') or {}
    if cpu:
        print('demo: CPU per step [ms]: ' + ', '.join(f'{k} {v:.2f}' for k, v in cpu.items()))
    for node, d in (summary.get('deadlines') or {}).items():
        if d.get('steps'):
            print(f"demo: {node} deadline: median {d['median_ms']:.2f} ms, p99 "
                  f"{d['p99_ms']:.2f} ms, max {d['max_ms']:.2f} ms, {d['overruns']} of "
                  f"{d['steps']} past {d['budget_ms']:g} ms; max behind "
                  f"{d['max_behind_ms']:.1f} ms ({d['last_level']})")


class _GlobalSpin:
    """The monitor's loop before runtime.event_loop: ``rclpy.spin_once`` (for benches)."""

    def __init__(self, node):
        self._node = node

    def add_node(self, node):
        pass

    def spin_once(self, timeout_sec=None):
        import rclpy
        rclpy.spin_once(self._node, timeout_sec=timeout_sec)

    def shutdown(self):
        pass


def _wall_split(t_wall, t_run, t_end, run_sim, sim_time) -> dict:
    """
    Return the summary's wall-time figures: start-up and running part apart.

    :param t_wall: monotonic time the demo started the processes [s]
    :param t_run: monotonic time the first sample arrived [s]
    :param t_end: monotonic time the last awaited sample arrived [s]
    :param run_sim: sim time covered between those two samples [s]
    :param sim_time: sim time the bag covers [s] (None: unknown)
    """
    run_wall = t_end - t_run
    total = sim_time / (t_end - t_wall) if sim_time and t_end > t_wall else None
    return {
        'startup_wall_time_s': t_run - t_wall,
        'run_wall_time_s': run_wall,
        'run_sim_time_s': run_sim,
        #: the running part only (first sample to last); start-up apart
        'real_time_factor': run_sim / run_wall if run_wall > 0 else None,
        #: sim time over start-up plus run (what real_time_factor was before)
        'real_time_factor_with_startup': total,
    }


class Terminated(KeyboardInterrupt):
    """SIGTERM (``kill``, a supervisor, a test's time-out): stop as on Ctrl-C."""

    #: the signal that raises it (cli.install_interrupt_hooks raises it again)
    signum = signal.SIGTERM


#: SIGTERM raises :class:`Terminated` (held back while a C extension initialises, as SIGINT)
_on_sigterm = interrupt_handler(Terminated)


@quiet_broken_pipe
def main(argv=None) -> int:
    """Run a scenario end to end; return the exit status (Ctrl-C: 130 after one line)."""
    # Ctrl-C is a KeyboardInterrupt, even when started with SIGINT ignored (a background job
    # of a script), as rclpy's handler made it before, and never lands inside a C extension's
    # import (moto_sim_node.runtime.interrupts). SIGTERM too (unlike a terminal's Ctrl-C it
    # reached the demo only): without this a `kill` left the three children running
    signal.signal(signal.SIGINT, sigint_handler)
    signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _run(argv)
    except KeyboardInterrupt as exc:  # during the imports, the set-up or a second Ctrl-C
        if isinstance(exc, Terminated):
            print('\ndemo: terminated', file=sys.stderr)
            return EXIT_TERMINATED
        print('\ndemo: interrupted', file=sys.stderr)
        return EXIT_INTERRUPTED


def _run(argv) -> int:
    # the heavy imports (numpy, rclpy, the messages) come here, under main's Ctrl-C guard
    if wants_help(['demo'] + list(sys.argv[1:] if argv is None else argv)):
        # the shipped names only (logic.scenario.list_scenarios), not the scenario checks'
        # imports (numba, the controller): --help stays quick
        from moto_dynamics.params import shipped_names
        names = f' ({", ".join(shipped_names("scenarios"))})'
    else:
        names = ''     # the list is only shown by --help
    ap = ArgumentParser(prog='demo', description='Run a scenario: sim_node, '
                        'controller_node and bag_recorder, then bag_report.')
    ap.add_argument('--scenario', default=DEFAULT_SCENARIO,
                    help=f'a name in config/scenarios{names} or a path '
                         f'(default {DEFAULT_SCENARIO}: the pocket bike)')
    ap.add_argument('--out', type=Path, default=Path('runs/latest'), help='output directory')
    ap.add_argument('--duration', type=float, default=None,
                    help='override the scenario duration [s of sim time]')
    ap.add_argument('--start-timeout', type=float, default=120.0,
                    help='wall time allowed for the processes to come up [s]')
    ap.add_argument('--monitor', choices=('poll', 'every'), default='poll',
                    help="the demo's progress: 'poll' the newest ground truth every 0.1 s "
                         "(default) or take 'every' sample")
    ap.add_argument('--evaluation-rate', type=float, default=0.0, metavar='HZ',
                    help='rate of the evaluation-only topics (ground truth, controller state '
                         'and reference) [Hz]; 0 (default): every sample')
    ap.add_argument('--recorder-interval', type=float, default=0.005, metavar='S',
                    help="the recorder's min_wake_interval [s] (default 0.005; 0: wake at "
                         'once)')
    ap.add_argument('--event-loop', choices=('waitset', 'executor'), default='waitset',
                    help="the processes' event loop (moto_sim_node.runtime.event_loop): 'waitset' "
                         "(default) or rclpy's 'executor'")
    a = ap.parse_args(argv)
    sc = _cached_scenario(a.scenario)
    if sc is None:
        from .logic.scenario import ScenarioError
        try:
            sc = _load_scenario(a.scenario)
        except ScenarioError as exc:
            print(f'demo: {exc}', file=sys.stderr)
            return EXIT_BAD_INPUT
    duration = sc.duration if a.duration is None else a.duration
    if not (duration > 0.0 and math.isfinite(duration)):
        print('demo: --duration must be > 0', file=sys.stderr)
        return EXIT_BAD_INPUT
    # isolate the run: another run's nodes on the same domain would mix into the bag
    if 'ROS_DOMAIN_ID' not in os.environ:
        os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(100, 200))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    from .runtime.dds import local_discovery_env
    local_discovery_env()     # the processes see each other's topics within 0.25 s
    out = a.out
    out.mkdir(parents=True, exist_ok=True)
    bag = out / 'bag'
    if bag.exists():
        shutil.rmtree(bag)
    for old in ('summary.json', 'report'):
        if (out / old).is_dir():
            shutil.rmtree(out / old)
        elif (out / old).exists():
            (out / old).unlink()
    print(f'demo: scenario {sc.name} ({sc.mode}, {duration:g} s sim) -> {out}/ '
          f'(ROS_DOMAIN_ID {os.environ["ROS_DOMAIN_ID"]}, discovery '
          f'{os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]})')
    sim_params = dict(sc.sim_parameters, lockstep_min_subscribers=3, event_loop=a.event_loop,
                      evaluation_rate_hz=a.evaluation_rate)
    controller_params = dict(sc.controller_parameters, event_loop=a.event_loop,
                             evaluation_rate_hz=a.evaluation_rate)
    rate_hz = float(sim_params.get('rate_hz', 100.0))

    procs = {}
    status = 0
    mon = loop = None
    t_wall = time.monotonic()
    t_run = t_end = t_stopped = None
    cpu_first = cpu_end = {}
    preload = None
    try:
        # the three start together, first: this process's own imports (rclpy, the messages,
        # the event loop) overlap their start-up; the gate below holds sample 0 back until
        # the recorder subscribes to every topic (a generous drain: at shutdown the recorder
        # takes everything still queued)
        procs['recorder'] = _spawn(['moto_sim_node.bag.recorder', '-o', str(bag),
                                    '--use-sim-time', '--ros-args', '-p',
                                    'drain_timeout:=60.0', '-p', f'event_loop:={a.event_loop}',
                                    '-p', f'min_wake_interval:={a.recorder_interval!r}'],
                                   out / 'bag_recorder.log')
        procs['controller'] = _spawn(_node_args('controller_node', controller_params),
                                     out / 'controller_node.log')
        procs['sim'] = _spawn(_node_args('sim_node', sim_params), out / 'sim_node.log')
        import rclpy
        from rclpy.signals import SignalHandlerOptions
        from .runtime.demo_monitor import Monitor, spin_until
        from .runtime.event_loop import EventLoop
        # Python's own SIGINT handler, not rclpy's: Ctrl-C is a KeyboardInterrupt wherever it
        # lands, not a context shut down under a node being built
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        mon = Monitor(poll=a.monitor == 'poll')
        loop = EventLoop() if a.event_loop == 'waitset' else _GlobalSpin(mon)
        loop.add_node(mon)
        topics = _CONTROLLER_TOPICS + _SIM_TOPICS + (_TF_TOPICS if _have_tf2_msgs() else ())
        if not spin_until(loop, mon, lambda: mon.recorder_has(topics), a.start_timeout,
                          procs.values()):
            raise RuntimeError('bag_recorder did not subscribe to the controller and sim '
                               'topics; see the logs')
        mon.open_gate()
        tty = sys.stdout.isatty()
        last = 0.0
        t_run = None
        while mon.t < duration and not mon.fallen:
            loop.spin_once(timeout_sec=0.1)
            mon.poll()
            now = time.monotonic()
            if mon.n and t_run is None:
                t_run, t_first = now, mon.t
                cpu_first = _cpu_times(procs)
                mon.close_gate()
                print(f'demo: started in {t_run - _T_COMMAND:.1f} s (the three processes '
                      'up, sample 0 out)', flush=True)
            if mon.n == 0 and now - t_wall > a.start_timeout:
                raise RuntimeError(f'no sample within {a.start_timeout:g} s')
            dead = [k for k, p in procs.items() if p.poll() is not None]
            if dead:
                raise RuntimeError(f'process(es) {dead} exited early; see {out}/*.log')
            if now - last > (1.0 if tty else 10.0):
                last = now
                rtf = mon.t / max(now - (t_run or now), 1e-9)
                line = (f'  t = {mon.t:6.1f} / {duration:g} s  v = {mon.speed:5.2f} m/s  '
                        f'max|roll| = {math.degrees(mon.max_roll):5.1f} deg  '
                        f'({rtf:4.1f}x real time)')
                print('\r' + line if tty else line, end='' if tty else '\n', flush=True)
        t_end = time.monotonic()
        cpu_end = _cpu_times(procs)
        preload = _preload_report()     # while the processes stop
        if tty:
            print()
        if mon.fallen:
            print(f'demo: the bike FELL at t = {mon.t:.2f} s')
    except KeyboardInterrupt as exc:
        terminated = isinstance(exc, Terminated)   # SIGTERM: the children did not get it
        print('\ndemo: ' + ('terminated' if terminated else 'interrupted') + '; stopping the '
              'processes (Ctrl-C again: at once)', file=sys.stderr)
        status = EXIT_TERMINATED if terminated else EXIT_INTERRUPTED
    except RuntimeError as exc:
        print(f'\ndemo: {exc}', file=sys.stderr)
        status = EXIT_BAD_INPUT
    except BrokenPipeError:     # `demo | head`: the reader is gone; stop the run quietly
        silence_stdout()
        status = EXIT_BROKEN_PIPE
    finally:
        # a run that ended as it should goes on once the bag is closed (the recorder exits
        # meanwhile; reaped after the report)
        _stop_all(procs, interrupted=status == EXIT_INTERRUPTED,
                  closed=(lambda: (bag / 'metadata.yaml').exists()) if status == 0 else None)
        if loop is not None:
            loop.shutdown()
        if mon is not None:
            mon.destroy_node()
        if 'rclpy' in sys.modules:
            sys.modules['rclpy'].try_shutdown()
    t_stopped = time.monotonic()
    wall = t_stopped - t_wall
    stopped = (EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_TERMINATED, EXIT_BROKEN_PIPE)
    if status in stopped and not (bag / 'metadata.yaml').exists():
        _reap(procs)
        return status
    print('demo: report ...', flush=True)
    try:
        if preload is not None:
            preload.join()
        from .bag import report
        code = report.run(['--out', str(out), '--wall-time', f'{wall:.3f}', str(bag)])
    finally:
        _reap(procs)
    if code != 0:
        print('demo: bag_report failed', file=sys.stderr)
        return status or EXIT_BAD_INPUT
    summary_file = out / 'summary.json'
    fell = mon.fallen if mon is not None else False
    if summary_file.exists():
        summary = json.loads(summary_file.read_text())
        summary.setdefault('scenario', sc.name)
        summary['scenario'] = sc.name
        if t_run is not None and t_end is not None:
            summary.update(_wall_split(t_wall, t_run, t_end, mon.t - t_first,
                                       summary.get('sim_time_s')))
            summary['cpu_ms_per_step'] = _cpu_per_step(
                cpu_first, cpu_end, int(round((mon.t - t_first) * rate_hz)))
            # each process's CPU time from its start to sample 0: what start-up costs
            summary['startup_cpu_s'] = {k: round(v, 3) for k, v in cpu_first.items()
                                        if math.isfinite(v)}
        _print_timing(summary)
        summary_file.write_text(json.dumps(summary, indent=2) + '\n')
        fell = bool(summary.get('fell', fell))
        if t_run is not None and t_end is not None:
            _print_phases(t_run, t_end, t_stopped, time.monotonic(), summary.get('sim_time_s'))
    if status:
        return status
    return 1 if fell else 0


def _preload_report():
    """Import bag_report and matplotlib in a thread (the demo only waits meanwhile)."""
    import threading

    def load():
        try:
            from .bag import report
            report.preload()
        except Exception:  # noqa: B902 - the report's own imports say it again, in the open
            pass
    thread = threading.Thread(target=load, name='report-imports', daemon=True)
    thread.start()
    return thread


def _print_phases(t_run, t_end, t_stopped, t_done, sim_time) -> None:
    """Print the whole command's phases, from the command to the report written."""
    total = t_done - _T_COMMAND
    rtf = f'; {sim_time / total:.1f}x real time' if sim_time and total > 0 else ''
    print(f'demo: done in {total:.1f} s: start-up {t_run - _T_COMMAND:.1f} s, running part '
          f'{t_end - t_run:.1f} s, shutdown {t_stopped - t_end:.1f} s, report '
          f'{t_done - t_stopped:.1f} s{rtf}', flush=True)


def _exit(code: int) -> None:
    """
    Exit with ``code``, the objects left frozen first.

    The interpreter's last collections then skip them: ~0.4 s less at exit with numba, scipy
    and rclpy loaded.
    """
    import gc
    gc.freeze()
    sys.exit(code)


if __name__ == '__main__':
    _exit(main())
