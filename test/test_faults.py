"""
Fault injection into the real processes over real DDS, each case bounded in time.

Every process a test starts runs in a process group of its own and is ended with its group
(SIGINT, then SIGKILL after 10 s). DDS isolation: the test's own ``ROS_DOMAIN_ID`` and
localhost discovery (conftest.py), inherited by every process started here.

The numbered fault cases and the test that keeps each fixed (a case covered elsewhere
is referenced, not repeated):

1. controller_node SIGKILLed and restarted mid-run: :func:`test_restarted_controller_re_engages`.
2. sim_node SIGKILLed (controller on sim time), then a fresh sim:
   :func:`test_dead_sim_is_noticed_and_a_new_one_accepted`.
3. a 1 kHz flood of stale, future, negative-stamped, NaN, wrong-length and good commands
   into a realtime sim: :func:`test_command_flood_in_realtime`.
4. a loaded machine: a stalled controller process reports its deadline:
   :func:`test_stalled_controller_reports_its_deadline`; the 10-minute realtime loop:
   ``bench/bench_soak.py`` (RSS, lag, late and dropped commands, deadline levels, the
   bike up).
5. bad sim parameters (one line, no traceback), undeclared ones refused: test_bad_input.py.
6. a full disk under the recorder: test_full_disk.py.
7. bag_report on a bag with only ``/clock``: test_bag_report.py.
8. absurd scenario numbers, Ctrl-C in demo: test_scenario.py, test_bad_input.py.
9. two sim_nodes on one domain: :func:`test_two_sims_on_one_domain_are_refused`.
10. an ``/odom`` position jump of 1e6 m: test_controller_node.py
    ``test_position_jump_is_rejected_with_a_warning_and_a_lasting_one_rebased``.

What passed before and stays covered: SIGKILL of the recorder (the bag recovers):
test_bag_recorder.py; NaN and fuzzed commands: test_sim_node.py and case 3 here; NaN
sensors: test_controller_node.py ``test_nan_sample_gives_safe_command_error_and_recovery``;
bad bags: test_bag_player.py, test_bag_report.py.
"""

import math
import os
import signal
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from helpers.ros import RosNode, start_tool, stop_group, wait_for
from moto_sim_node.controller_node import STATE_NAMES
from moto_sim_node.runtime import qos
from nav_msgs.msg import Odometry
import pytest
from rcl_interfaces.msg import Log
from sensor_msgs.msg import Imu, JointState

#: the processes it starts run against the wall clock (conftest: realtime)
pytestmark = pytest.mark.realtime

NS = 1_000_000_000
EQ68_SIM = ('-p', 'mode:=lockstep', '-p', 'x0:=0.0', '-p', 'y0:=40.0', '-p', 'v0:=0.1',
            '-p', 'seed:=1', '-p', 'lockstep_min_subscribers:=2',
            '-p', 'lockstep_wall_timeout:=4.0')
# a simulated bike: armed at start, riding from any speed (as a scenario's controller)
SIM_ARMED = ('-p', 'auto_arm:=true', '-p', 'engage_speed:=0.0')
EQ68_CTRL = ('-p', 'use_sim_time:=true', '-p', 'reference:=eq68', '-p', 'eic_preset:=paper',
             '-p', 'jerk_feedforward:=0.0') + SIM_ARMED
IX, IY = STATE_NAMES.index('ref_x [m]'), STATE_NAMES.index('ref_y [m]')
ITAU = STATE_NAMES.index('tau [s]')


def _ns(st) -> int:
    return st.sec * NS + st.nanosec


def stop(p, sig=signal.SIGINT):
    """End ``p``'s whole process group: SIGINT (then SIGKILL, :func:`stop_group`) or ``sig``."""
    if sig == signal.SIGINT:
        stop_group(p)
        return
    try:
        os.killpg(p.pid, sig)
    except ProcessLookupError:
        pass
    p.wait(timeout=10)


def ros_args(*pairs):
    """
    Return ``--ros-args`` and the given ``-p name:=value`` arguments.

    The cases ride the racing bike of Table 1 (the nodes' default is the pocket bike).
    """
    return ('--ros-args', '-p', 'params_file:=table1_racing') + tuple(pairs)


class Probe:
    """A test-side node: ground truth, commands, controller state, diagnostics, /rosout."""

    def __init__(self, lockstep=True):
        """Subscribe; the sensor topics only on :meth:`arm` (the lockstep sim then starts)."""
        self.ros = RosNode('fault_probe')
        self.node = self.ros.node
        self.lock = threading.Lock()
        self.gt = {}            # stamp -> (x, y, fallen, steer_rate_cmd_applied)
        self.cmd = []           # (stamp, velocity, wall)
        self.ctrl = []          # (stamp, position list)
        self.diag = []          # (wall, status)
        self.log = []
        self.lossless = lockstep
        gt_qos = qos.GROUND_TRUTH_QOS if lockstep else qos.SENSOR_BEST_EFFORT_QOS
        n = self.node
        n.create_subscription(JointState, '/ground_truth/state', self._on_state, gt_qos)
        n.create_subscription(JointState, '/moto/command', self._on_cmd,
                              qos.COMMAND_QOS if lockstep else qos.SENSOR_BEST_EFFORT_QOS)
        n.create_subscription(JointState, '/moto/controller_state', self._on_ctrl, gt_qos)
        n.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag,
                              qos.DIAGNOSTICS_QOS)
        n.create_subscription(Log, '/rosout', self._on_log, 100)

    def arm(self):
        """Subscribe to the sensor topics too (counted by a lockstep sim)."""
        for topic, typ in (('/imu/data', Imu), ('/odom', Odometry),
                           ('/joint_states', JointState)):
            self.node.create_subscription(typ, topic, lambda m: None, qos.SENSOR_QOS)

    def _on_state(self, m):
        d = dict(zip(m.name, m.position))
        with self.lock:
            self.gt[_ns(m.header.stamp)] = d

    def _on_cmd(self, m):
        with self.lock:
            self.cmd.append((_ns(m.header.stamp), tuple(m.velocity), time.monotonic()))

    def _on_ctrl(self, m):
        with self.lock:
            self.ctrl.append((_ns(m.header.stamp), list(m.position)))

    def _on_diag(self, m):
        with self.lock:
            self.diag.extend((time.monotonic(), s) for s in m.status)

    def _on_log(self, m):
        with self.lock:
            self.log.append((time.monotonic(), m.name, m.msg))

    def t(self):
        """Return the newest ground-truth stamp [s]."""
        with self.lock:
            return max(self.gt) / NS if self.gt else 0.0

    def fallen(self):
        """Return True once the ground truth says fallen."""
        with self.lock:
            return any(d.get('fallen [1]', 0.0) > 0.5 for d in self.gt.values())

    def statuses(self, name, since=0.0):
        """Return the diagnostic statuses called ``name`` received after ``since`` (wall)."""
        with self.lock:
            return [s for w, s in self.diag if s.name == name and w >= since]

    def close(self):
        """Destroy the node."""
        self.ros.close()


def _run_until(probe, procs, pred, timeout, what):
    end = time.monotonic() + timeout
    while not pred():
        for name, p in procs.items():
            assert p.poll() is None, f'{name} exited with {p.returncode}'
        assert time.monotonic() < end, f'timed out waiting for {what}'
        time.sleep(0.02)


def _start_loop(tmp_path, probe, sim_args=EQ68_SIM, ctrl_args=EQ68_CTRL, tag=''):
    procs = {'sim': start_tool('sim_node', *ros_args(*sim_args), log=tmp_path / f'sim{tag}.log',
                               new_session=True),
             'ctrl': start_tool('controller_node', *ros_args(*ctrl_args),
                                log=tmp_path / f'ctrl{tag}.log', new_session=True)}
    node = probe.node
    assert wait_for(lambda: node.count_publishers('/moto/controller_state') >= 1
                    and node.count_publishers('/ground_truth/state') >= 1, 40.0), \
        'the publishers of both nodes'
    time.sleep(0.5)
    probe.arm()
    return procs


# ------------------------------------------------------------------------------------ case 1

CIRCLE_SIM = ('-p', 'mode:=lockstep', '-p', 'x0:=40.0', '-p', 'y0:=0.0', '-p', 'yaw0:=1.5708',
              '-p', 'v0:=8.0', '-p', 'seed:=2', '-p', 'lockstep_min_subscribers:=2',
              '-p', 'lockstep_wall_timeout:=4.0')
CIRCLE_CTRL = ('-p', 'use_sim_time:=true', '-p', 'mode:=tracking',
               '-p', 'reference:="{type: circle, radius: 40.0, speed: 8.0}"') + SIM_ARMED


@pytest.mark.parametrize('sim_args, ctrl_args, t_restart', [
    (EQ68_SIM, EQ68_CTRL, 9.0), (CIRCLE_SIM, CIRCLE_CTRL, 4.0)],
    ids=['path_following_eq68', 'tracking_circle'])
def test_restarted_controller_re_engages(tmp_path, sim_args, ctrl_args, t_restart):
    """
    Case 1: SIGKILL the controller mid-run, start a new one: it re-engages.

    Path following, eq. (68), restarted at 9 s. Before: the new controller took the reference
    up at tau = 0, (0, 40), 29.6 m from the bike; the steer rate hit its 3 rad/s limit and the
    bike fell. Now its first reference point is the path's point nearest the bike, its first
    commands are moderate, and the bike stays up. Tracking a 40 m circle at 8 m/s, restarted
    at 4 s: the reference is re-timed to the point beside the bike (before: the new time base
    started at the circle's first point, a quarter of the way round).
    """
    probe = Probe()
    procs = {}
    try:
        procs = _start_loop(tmp_path, probe, sim_args, ctrl_args)
        _run_until(probe, procs, lambda: probe.t() >= t_restart or probe.fallen(), 60.0,
                   f'{t_restart} s')
        assert not probe.fallen()
        stop(procs.pop('ctrl'), signal.SIGKILL)
        t_kill = probe.t()
        with probe.lock:
            n_ctrl = len(probe.ctrl)
            n_cmd = len(probe.cmd)
        procs['ctrl2'] = start_tool('controller_node', *ros_args(*ctrl_args),
                                    log=tmp_path / 'ctrl2.log', new_session=True)
        _run_until(probe, procs, lambda: probe.t() >= t_kill + 5.0 or probe.fallen(), 60.0,
                   '5 s after the restart')
        with probe.lock:
            after = probe.ctrl[n_ctrl:]
            cmds = probe.cmd[n_cmd:]
            gt = dict(probe.gt)
    finally:
        for p in procs.values():
            stop(p)
        probe.close()
    k0, first = after[0]
    bike = gt[k0]
    gap = math.hypot(first[IX] - bike['x [m]'], first[IY] - bike['y [m]'])
    steer_rates = [abs(v[0]) for _, v, _ in cmds[:50]]
    print(f'restart at {t_kill:.2f} s: first reference point ({first[IX]:.2f}, '
          f'{first[IY]:.2f}) m, {gap:.2f} m from the bike at ({bike["x [m]"]:.2f}, '
          f'{bike["y [m]"]:.2f}); tau {first[ITAU]:.2f} s; max |steer rate| of the first '
          f'50 commands {max(steer_rates):.3f} rad/s; fallen {probe.fallen()}')
    assert gap < 2.0
    assert max(steer_rates) < 1.5
    assert not probe.fallen()
    assert probe.t() >= t_kill + 5.0


# ------------------------------------------------------------------------------------ case 2

def test_dead_sim_is_noticed_and_a_new_one_accepted(tmp_path):
    """
    Case 2: SIGKILL the lockstep sim (the controller is on sim time), then start a new one.

    Before: no diagnostic, no safe command and no log line from the controller; the new
    sim's samples were ignored until its time passed the old one. Now within
    ``plant_timeout`` (3 s wall) an ERROR diagnostic, a log line and the safe state; the new
    sim's time is a new epoch: its samples are answered at once and the bike stays up.
    """
    probe = Probe()
    procs = {}
    try:
        procs = _start_loop(tmp_path, probe)
        _run_until(probe, procs, lambda: probe.t() >= 4.0 or probe.fallen(), 60.0, '4 s')
        stop(procs.pop('sim'), signal.SIGKILL)
        t_kill, w_kill = probe.t(), time.monotonic()
        with probe.lock:
            n_cmd = len(probe.cmd)
        silent = wait_for(lambda: [s for s in probe.statuses('controller_node: control',
                                                             w_kill)
                                   if 'plant is silent' in s.message], 10.0)
        w_silent = time.monotonic()
        time.sleep(0.5)
        with probe.lock:
            # what the controller sends once it has said the plant is silent (before that, a
            # loaded controller may still answer the samples queued before the kill)
            safe = [c for c in probe.cmd[n_cmd:] if c[2] >= w_silent]
            logged = [m for w, name, m in probe.log if w >= w_kill and 'silent' in m]
        probe.gt.clear()
        procs['sim2'] = start_tool('sim_node', *ros_args(*EQ68_SIM), log=tmp_path / 'sim2.log',
                                   new_session=True)
        w_new = time.monotonic()
        _run_until(probe, procs, lambda: probe.t() >= 4.0 or probe.fallen(), 60.0,
                   '4 s of the new sim')
        w_done = time.monotonic()
        with probe.lock:
            new_cmds = [c for c in probe.cmd[n_cmd:] if c[0] < t_kill * NS - 0.5 * NS]
        epochs = [s for s in probe.statuses('controller_node: control', w_new)
                  if 'new epoch' in s.message]
        ignored = [int(kv.value) for s in probe.statuses('controller_node: control', w_new)
                   for kv in s.values if kv.key == 'ignored_stamps']
    finally:
        for p in procs.values():
            stop(p)
        probe.close()
    print(f'sim killed at {t_kill:.2f} s: controller diagnostic after '
          f'{w_silent - w_kill:.2f} s wall ({"found" if silent else "none"}), log lines '
          f'{len(logged)}, commands after the kill {len(safe)} (steer rates '
          f'{[round(c[1][0], 3) for c in safe[:3]]}); new sim: 4 s of it in '
          f'{w_done - w_new:.1f} s wall, {len(new_cmds)} commands answered, ignored stamps '
          f'{ignored[-1] if ignored else None}, fallen {probe.fallen()}')
    assert silent and silent[0].level == DiagnosticStatus.ERROR
    assert logged
    # safe: sync exact answers each stamp once, so no command (the last set was answered);
    # the node is in its safe state and says so
    assert all(c[1][0] == 0.0 for c in safe)
    assert {kv.key: kv.value for kv in silent[0].values}['safe'] == 'True'
    assert epochs
    assert not probe.fallen() and len(new_cmds) >= 340      # every stamp < 3.5 s
    assert ignored and ignored[-1] < 50


# ------------------------------------------------------------------------------------ case 9

def test_two_sims_on_one_domain_are_refused(tmp_path):
    """
    Case 9: two sim_nodes on one domain with one controller.

    Before: nothing warned; the controller mixed both streams. Now the sims report the
    second publisher of /clock and of their sensor topics, and the controller refuses to mix
    the streams: safe commands and an ERROR naming the topic and its publisher count.
    """
    sim = ('-p', 'mode:=lockstep', '-p', 'x0:=0.0', '-p', 'y0:=40.0', '-p', 'v0:=3.0')
    probe = Probe()
    procs = {}
    try:
        procs['sim_a'] = start_tool('sim_node', *ros_args(*sim), log=tmp_path / 'sim_a.log',
                                    new_session=True)
        procs['sim_b'] = start_tool('sim_node', *ros_args(*sim), log=tmp_path / 'sim_b.log',
                                    new_session=True)
        procs['ctrl'] = start_tool('controller_node', *ros_args(*EQ68_CTRL),
                                   log=tmp_path / 'ctrl.log', new_session=True)
        refused = wait_for(lambda: [s for s in probe.statuses('controller_node: control')
                                    if "two plants' streams" in s.message], 40.0)
        t_refused = time.monotonic()
        sims = wait_for(lambda: [s for s in probe.statuses('sim_node: command')
                                 if '/clock has 2 publishers' in s.message], 10.0)
        time.sleep(1.0)
        with probe.lock:
            # the commands received 0.3 s after the refusal was seen: a command published just
            # before the refusal can arrive after it (another topic, the poll's granularity)
            late = [c for c in probe.cmd if c[2] > t_refused + 0.3]
            around = [(c[0], round(c[1][0], 3), round(c[2] - t_refused, 3))
                      for c in probe.cmd[-30:]]
    finally:
        for p in procs.values():
            stop(p)
        probe.close()
    print('controller:', refused[0].message if refused else None)
    print('sim:', sims[0].message if sims else None)
    assert refused and refused[0].level == DiagnosticStatus.ERROR
    assert '/imu/data has 2 publishers' in refused[0].message or \
        '/odom has 2 publishers' in refused[0].message or \
        '/joint_states has 2 publishers' in refused[0].message
    assert sims and sims[0].level == DiagnosticStatus.ERROR
    # steering held: only safe commands, if any (the lockstep sims then wait for the
    # answers to their own stamps; a controller that kept mixing would keep them going)
    assert all(c[1][0] == 0.0 for c in late), around
    assert 'safe command' in refused[0].message


# ------------------------------------------------------------------------------------ case 3

def _flood_message(kind, k_ns, value):
    m = JointState()
    m.name = ['steering', 'front_wheel', 'rear_wheel']
    m.velocity = [value, 0.0, 0.0]
    k = {'stale': k_ns - 5 * NS, 'future': k_ns + 5 * NS, 'good': k_ns}.get(kind, k_ns)
    m.header.stamp.sec, m.header.stamp.nanosec = int(k // NS), int(k % NS)
    if kind == 'negative':
        m.header.stamp.sec, m.header.stamp.nanosec = -1, 0
    elif kind == 'nan':
        m.velocity = [math.nan, 0.0, 0.0]
    elif kind == 'short':
        m.velocity = [value]
    elif kind == 'names':
        m.name = ['steering', 'front_wheel', 'bogus']
    return m


def test_command_flood_in_realtime(tmp_path):
    """
    Case 3: a realtime sim under a flood of bad commands, with a good one every 0.1 s.

    Stale, future, negative-stamped, NaN and malformed commands, as fast as the test can
    send them (about 1 kHz on an idle machine).

    Before: the stale and future commands were applied (the sim never looked at a stamp). Now
    none of them is, they are counted (``commands_late``) and reported, and each good command
    takes effect in the sample after the one it answers (delays in sim time: the sample a
    command answers to the first sample that shows it applied; one period is 10 ms).
    """
    probe = Probe(lockstep=False)
    applied = []                         # (wall, stamp, applied steer rate)
    probe.node.create_subscription(
        JointState, '/ground_truth/state',
        lambda m: applied.append((time.monotonic(), _ns(m.header.stamp), m.position[
            list(m.name).index('applied_steer_rate_cmd [rad/s]')])), qos.SENSOR_BEST_EFFORT_QOS)
    pub = probe.node.create_publisher(JointState, '/moto/command', qos.COMMAND_REALTIME_QOS)
    sim = start_tool('sim_node', *ros_args('-p', 'v0:=0.0', '-p', 'command_timeout:=1.0',
                                           '-p', 'command_max_age:=0.5'),
                     log=tmp_path / 'sim.log', new_session=True)
    sent = []                            # (stamp, value) of the good commands
    bad_kinds = ('stale', 'future', 'negative', 'nan', 'short', 'names')
    try:
        assert wait_for(lambda: len(applied) > 50, 40.0), 'realtime samples'
        n_bad, t_end, i = 0, time.monotonic() + 4.0, 0
        next_good = time.monotonic()
        while time.monotonic() < t_end:
            k = applied[-1][1]        # the newest sample, as a controller stamps its answer
            if time.monotonic() >= next_good:
                value = 0.001 * (len(sent) + 1)
                pub.publish(_flood_message('good', k, value))
                sent.append((k, value))
                next_good += 0.1
            else:
                pub.publish(_flood_message(bad_kinds[i % len(bad_kinds)], k, 2.5))
                n_bad += 1
                i += 1
            time.sleep(0.001)
        time.sleep(0.3)
        diag = probe.statuses('sim_node: command')
    finally:
        stop(sim)
        probe.close()
    values = {kv.key: kv.value for kv in diag[-1].values}
    delays = []              # sim time from the sample a good command answers to its effect
    for k, value in sent:
        hit = sorted(a[1] for a in applied if abs(a[2] - value) < 1e-12)
        if hit:
            delays.append((hit[0] - k) / NS)
    delays.sort()
    bad_applied = [a for a in applied if abs(a[2] - 2.5) < 1e-9]
    late_msgs = [s.message for s in diag if 'late commands not applied' in s.message]
    print(f'flood: {n_bad} bad commands in 4 s ({n_bad / 4.0:.0f}/s), {len(sent)} good; good '
          f'applied {len(delays)}, delay median {1e3 * delays[len(delays) // 2]:.1f} ms, max '
          f'{1e3 * delays[-1]:.1f} ms; samples with a bad command applied {len(bad_applied)}; '
          f"late {values.get('commands_late')}, rejected {values.get('commands_rejected')}, "
          f"dropped {values.get('commands_dropped')}; {late_msgs[:1]}")
    assert not bad_applied                          # not one stale, future or bad command
    # counted and reported (those that were taken: the rest are superseded or lost before)
    assert int(values['commands_late']) > 0 and late_msgs
    assert int(values['commands_late']) + int(values['commands_rejected']) + int(
        values['commands_dropped']) >= 0.9 * n_bad
    # the good ones: no backlog (a take drains the whole queue, the newest good one holds);
    # their delay is the sim's take interval, which on two loaded cores is CPU-bound
    assert len(delays) >= 0.4 * len(sent)
    assert delays[len(delays) // 2] <= 0.15


# ------------------------------------------------------------------------------------ case 4

def test_stalled_controller_reports_its_deadline(tmp_path):
    """
    Case 4: the realtime loop's controller stalls (SIGSTOP 0.4 s, as a loaded machine does).

    Before: nothing said so (the newest sample after the stall looked fresh, and the bike was
    lost without a word). Now the controller's ``controller_node: deadline`` status goes
    ERROR ("fell behind") as soon as it runs again, and it logs the same once; the stall is
    measured on the node clock (sim time here), so it is at least the sim time that passed.
    """
    probe = Probe(lockstep=False)
    sim_args = ('-p', 'x0:=0.0', '-p', 'y0:=40.0', '-p', 'v0:=0.1', '-p', 'seed:=1',
                '-p', 'command_timeout:=2.0')
    ctrl_args = EQ68_CTRL + ('-p', 'sync:=latest')
    procs = _start_loop(tmp_path, probe, sim_args, ctrl_args)
    try:
        _run_until(probe, procs, lambda: len(probe.cmd) > 150, 40.0, 'realtime commands')
        # the log line is throttled to one per 5 s: a start-up stall may have used it
        with probe.lock:
            first = probe.cmd[0][2]
        time.sleep(max(0.0, first + 8.0 - time.monotonic()))
        since = time.monotonic()
        assert not [s for s in probe.statuses('controller_node: deadline', since)
                    if s.level == DiagnosticStatus.ERROR]
        os.killpg(procs['ctrl'].pid, signal.SIGSTOP)
        time.sleep(0.4)
        os.killpg(procs['ctrl'].pid, signal.SIGCONT)
        n = len(probe.cmd)
        _run_until(probe, procs, lambda: len(probe.cmd) > n + 100, 20.0, 'commands again')
        time.sleep(0.5)
        errors = [s for s in probe.statuses('controller_node: deadline', since)
                  if s.level == DiagnosticStatus.ERROR]
        with probe.lock:
            logs = [m for w, name, m in probe.log if w >= since and 'deadline' in m
                    and name.endswith('controller_node')]
    finally:
        for p in procs.values():
            stop(p)
        probe.close()
    assert errors, 'no controller_node: deadline ERROR after the stall'
    assert 'fell behind' in errors[0].message
    behind = max(float({kv.key: kv.value for kv in s.values}['behind [ms]']) for s in errors)
    print(f'stall 400 ms: {errors[0].message}; behind {behind:.1f} ms; log {logs[:1]}')
    # ERROR means past the 100 ms limit; how much of the 400 ms one wake-up sees depends on
    # how the sim-time clock messages queued meanwhile are taken (120-400 ms seen)
    assert behind > 100.0
    assert all('fell behind' in m for m in logs)    # the log line (throttled: may be absent)
