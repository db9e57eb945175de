"""
controller_node on real DDS: refusals, sample handling, faults, latched path, closed loop.

In-process tests run the node and a feeder node (publishes sensor sets and /clock, collects
commands and diagnostics) in their own ``rclpy.context.Context`` with ``parameter_overrides``
(CONVENTIONS.md item 14), spun by an executor thread. The closed-loop tests start sim_node
(lockstep) and controller_node as two subprocesses, as a user does, and record ground truth
and commands with an in-process subscriber. test/conftest.py puts every run on its own DDS
domain.
"""

from collections import defaultdict
from contextlib import contextmanager
import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from helpers.controller import NS, PERIOD_NS, sample_set, sample_stamp as _stamp
from helpers.ros import wait_until
from moto_control.eic import EICConfig
from moto_control.estimator import EstimatorConfig
from moto_control.offline import run_closed_loop
from moto_control.references import eq68
from moto_control.velocity_field import VelocityFieldGains
from moto_dynamics.lagrangian.model import initial_state
from moto_dynamics.params import LagrangianParams
from moto_dynamics.sensors import NoiseConfig
from moto_sim_node.controller_node import ControllerNode, STATE_NAMES
from moto_sim_node.errors import StartupError
from moto_sim_node.runtime import qos
from nav_msgs.msg import Odometry, Path as PathMsg
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

REPO = Path(__file__).resolve().parent.parent
P = LagrangianParams()       # the Table 1 set (config/params/table1_racing.yaml)
#: these tests run P, the racing bike (the nodes' default is the pocket bike)
RACING = {'params_file': 'table1_racing'}
#: the controller on the racing bike with the paper's eq. (68), where a test names no reference
RACING_EQ68 = {**RACING, 'reference': 'eq68'}
NAMES = ['steering', 'front_wheel', 'rear_wheel']
DIAG_NAME = 'controller_node: control'
NOT_C4 = ('{type: straights_arcs, items: [{line: 40.0}, {arc: {radius: 30.0, angle: 1.0}}, '
          '{line: 40.0}], speed: 5.0, transition: 0.0, closed: false}')


def _ns(stamp) -> int:
    return stamp.sec * NS + stamp.nanosec


class Feeder(Node):
    """Publishes sensor sets (and /clock); collects commands, diagnostics, controller state."""

    def __init__(self, context):
        """Create the sensor and clock publishers and the subscriptions."""
        super().__init__('feeder', context=context)
        self.lock = threading.Lock()
        self.msgs = defaultdict(list)
        self.pubs = [self.create_publisher(Imu, '/imu/data', qos.SENSOR_QOS),
                     self.create_publisher(Odometry, '/odom', qos.SENSOR_QOS),
                     self.create_publisher(JointState, '/joint_states', qos.SENSOR_QOS)]
        self.pub_clock = self.create_publisher(Clock, '/clock', qos.CLOCK_QOS)
        for topic, typ, profile in (('/moto/command', JointState, qos.COMMAND_QOS),
                                    ('/diagnostics', DiagnosticArray, qos.DIAGNOSTICS_QOS),
                                    ('/moto/controller_state', JointState,
                                     qos.GROUND_TRUTH_QOS)):
            self.create_subscription(typ, topic, lambda m, t=topic: self._cb(t, m), profile)

    def _cb(self, topic, msg):
        with self.lock:
            self.msgs[topic].append(msg)

    def get(self, topic):
        """Return a copy of the messages received on ``topic``."""
        with self.lock:
            return list(self.msgs[topic])

    def commands(self):
        """Return ``[(stamp_ns, (steer rate, front, rear)), ...]`` received so far."""
        return [(_ns(m.header.stamp), tuple(m.velocity)) for m in self.get('/moto/command')]

    def statuses(self):
        """Return every controller DiagnosticStatus received so far."""
        return [s for a in self.get('/diagnostics') for s in a.status if s.name == DIAG_NAME]

    def clock(self, k):
        """Publish /clock at sample time ``k``."""
        self.pub_clock.publish(Clock(clock=_stamp(k)))

    def send(self, msgs, order=(0, 1, 2)):
        """Publish a sample set (imu, odom, joints) in the given topic order (None: skip)."""
        for i in order:
            if msgs[i] is not None:
                self.pubs[i].publish(msgs[i])


@contextmanager
def controller(overrides, sim_time=False):
    """Run controller_node and a feeder in a fresh context; yield ``(node, feeder)``."""
    ctx = Context()
    rclpy.init(context=ctx)
    node = feeder = thread = None
    executor = SingleThreadedExecutor(context=ctx)
    # a simulated feed: armed at start and riding from any speed (the supervisor's own tests
    # are test_supervisor.py and test_first_ride.py)
    params = {'auto_arm': True, 'engage_speed': 0.0, **RACING_EQ68, **overrides,
              'use_sim_time': sim_time}
    try:
        node = ControllerNode(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        feeder = Feeder(ctx)
        executor.add_node(node)
        executor.add_node(feeder)
        thread = threading.Thread(target=executor.spin, daemon=True)
        thread.start()
        wait_until(lambda: all(p.get_subscription_count() >= 1 for p in feeder.pubs)
                   and node._pub_cmd.get_subscription_count() >= 1
                   and (not sim_time or feeder.pub_clock.get_subscription_count() >= 1),
                   what='discovery')
        yield node, feeder
    finally:
        executor.shutdown(timeout_sec=5.0)
        if thread is not None:
            thread.join(5.0)
        for n in (feeder, node):
            if n is not None:
                n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def lockstep(feeder, k, msgs, expect=True, timeout=5.0):
    """Publish /clock and a set for sample ``k``; wait for its command; return it (or None)."""
    feeder.clock(k)
    feeder.send(msgs)
    stamp = k * PERIOD_NS

    def answered():
        return [c for t, c in feeder.commands() if t == stamp]
    if not expect:
        time.sleep(0.05)
        assert not answered(), k
        return None
    wait_until(lambda: answered(), timeout, f'the command for sample {k}')
    return answered()[0]


# ---------------------------------------------------------------------------- start-up

@pytest.mark.parametrize('overrides,name,text', [
    ({'mode': 'fast'}, 'mode', 'must be one of'),
    ({'sync': 'sometimes'}, 'sync', 'must be one of'),
    ({'reference': NOT_C4}, 'reference', 'not C^4'),
    ({'mode': 'tracking', 'reference': '{type: circle, radius: 3.0, speed: 10.0}'},
     'reference', 'infeasible'),
    ({'reference': '{type: waypoints, points: [[0, 0], [10, 0]]}'}, 'reference',
     'at least 3'),
    ({'reference': '{type: spiral}'}, 'reference', 'reference.type'),
    ({'b1': 20.0}, 'b1', 'Hurwitz'),             # b2 b3 = 15.55 < b1
    ({'beta': 50.0}, 'beta', 'unstable'),          # explicit Euler of the inverter at 100 Hz
    ({'rate_hz': 100}, 'rate_hz', 'decimal point'),
    ({'a1': -1.0}, 'a1', ''),
    ({'params_file': 'no_such_set'}, 'params_file', ''),
    ({'reference_file': '/no/such/scenario.yaml'}, 'reference_file', 'no such file'),
])
def test_bad_parameter_refuses_to_start(overrides, name, text):
    """A bad mode, sync, reference or gain stops the node with a message naming it."""
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        with pytest.raises(StartupError) as info:
            ControllerNode(context=ctx, parameter_overrides=[
                Parameter(k, value=v) for k, v in {**RACING_EQ68, **overrides}.items()])
        assert info.value.parameter == name, str(info.value)
        assert f"parameter '{name}'" in str(info.value) and text in str(info.value)
    finally:
        rclpy.try_shutdown(context=ctx)


def test_reference_file_is_read_and_checked(tmp_path):
    """A scenario's reference: section is used; one without it is refused, named."""
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = ControllerNode(context=ctx, parameter_overrides=[
            Parameter('mode', value='tracking'), Parameter('params_file', value='table1_racing'),
            Parameter('reference_file', value=str(REPO / 'config/scenarios/circle.yaml'))])
        assert node.traj.name == 'circle' and node.cfg.mode == 'tracking'
        node.destroy_node()
        bad = tmp_path / 'bad.yaml'
        bad.write_text('duration: 3.0\n')
        with pytest.raises(StartupError) as info:
            ControllerNode(context=ctx, parameter_overrides=[
                Parameter('reference_file', value=str(bad))])
        assert info.value.parameter == 'reference_file' and 'no reference' in str(info.value)
    finally:
        rclpy.try_shutdown(context=ctx)


def test_reference_file_by_name_or_home_path(tmp_path, monkeypatch):
    """``reference_file``: a shipped scenario's name, or a path with ``~`` expanded."""
    monkeypatch.setenv('HOME', str(tmp_path))
    (tmp_path / 'runs').mkdir()
    (tmp_path / 'runs' / 'mine.yaml').write_text(
        (REPO / 'config/scenarios/circle.yaml').read_text())
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        for ref in ('circle', '~/runs/mine.yaml'):
            node = ControllerNode(context=ctx, parameter_overrides=[
                Parameter('mode', value='tracking'), Parameter('reference_file', value=ref),
                Parameter('params_file', value='table1_racing')])
            assert node.traj.name == 'circle', ref
            node.destroy_node()
        with pytest.raises(StartupError) as info:
            ControllerNode(context=ctx, parameter_overrides=[
                Parameter('reference_file', value='~/runs/none.yaml')])
        assert str(info.value).endswith(f'no such file {tmp_path}/runs/none.yaml')
    finally:
        rclpy.try_shutdown(context=ctx)


def _env():
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    env['PYTHONPATH'] = os.pathsep.join(
        [str(REPO)] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p])
    return env


def test_main_exits_1_naming_the_parameter():
    """``python -m moto_sim_node.controller_node`` with a bad parameter exits 1 and names it."""
    cases = {'mode': ['mode:=fast'], 'sync': ['sync:=sometimes'],
             'reference': ['mode:=tracking',
                           'reference:="{type: circle, radius: 3.0, speed: 10.0}"'],
             'b1': ['b1:=20.0', 'params_file:=table1_racing', 'reference:=eq68'],   # Table 1
             'reference_file': ['reference_file:=/no/such.yaml']}
    procs = {}
    for name, args in cases.items():     # in parallel: each start costs ~2 s of imports
        cmd = [sys.executable, '-m', 'moto_sim_node.controller_node', '--ros-args']
        for a in args:
            cmd += ['-p', a]
        procs[name] = subprocess.Popen(cmd, cwd=REPO, env=_env(), stdout=subprocess.PIPE,
                                       stderr=subprocess.STDOUT, text=True)
    for name, p in procs.items():
        out, _ = p.communicate(timeout=60)
        assert p.returncode == 1, (name, out)
        assert f"cannot start: parameter '{name}'" in out, (name, out)


# ---------------------------------------------------------------------------- sample handling

def test_waits_for_every_sensor_and_says_which_are_missing():
    """No command until /joint_states has delivered too; the diagnostic names it."""
    with controller({'diagnostics_period': 0.1}) as (node, feeder):
        for k in range(40):
            imu, odom, _ = sample_set(k)
            feeder.send((imu, odom, None))
            time.sleep(0.01)
        wait_until(lambda: any('/joint_states' in s.message and '/imu/data' not in s.message
                               for s in feeder.statuses()), what='the waiting diagnostic')
        assert feeder.commands() == []
        waiting = [s for s in feeder.statuses() if '/joint_states' in s.message][-1]
        assert waiting.level == DiagnosticStatus.WARN and 'waiting' in waiting.message
        assert '/odom' not in waiting.message
        # the first complete set is answered
        feeder.send(sample_set(40))
        wait_until(lambda: feeder.commands(), what='the first command')
        assert [t for t, _ in feeder.commands()] == [40 * PERIOD_NS]


def test_answers_each_complete_set_once_with_its_stamp():
    """Sets in any topic order are answered once each, with their stamp; repeats ignored."""
    orders = [(0, 1, 2), (2, 1, 0), (1, 2, 0), (2, 0, 1)]
    with controller({'stale_timeout': 60.0, 'diagnostics_period': 0.05}) as (node, feeder):
        sent = []
        for k in range(60):
            msgs = sample_set(k)
            if k == 30:               # incomplete: its odometry never comes
                feeder.send(msgs, (0, 2))
                continue
            feeder.send(msgs, orders[k % len(orders)])
            sent.append(k)
            if k in (10, 20, 45):      # a repeated set (as a lockstep re-publication)
                feeder.send(msgs, (1, 0, 2))
            if k == 50:                # a late odometry for the incomplete set 30
                feeder.send((None, sample_set(30)[1], None))
        wait_until(lambda: len(feeder.commands()) >= len(sent), what='the commands')

        def ignored():
            return [kv.value for s in feeder.statuses() for kv in s.values
                    if kv.key == 'ignored_stamps']
        # 3 repeated sets of 3 messages and the late odometry: at least the last copy of
        # each repeat and the late odometry come after their set was answered (a copy that
        # comes before only replaces the pending message)
        wait_until(lambda: any(int(n) >= 4 for n in ignored()), 3.0,
                   f'the ignored count {ignored()[-3:]}')
        assert max(int(n) for n in ignored()) <= 10
        time.sleep(0.1)
        cmds = feeder.commands()
    assert [t for t, _ in cmds] == [k * PERIOD_NS for k in sent]   # once each, own stamp
    assert all(math.isfinite(c) for _, cmd in cmds for c in cmd)


def test_passive_front_model_commands_only_the_actuated_joints():
    """params_file pocket_bike (front_passive): commands name [steering, rear_wheel] only."""
    with controller({'params_file': 'pocket_bike', 'mode': 'tracking', 'stale_timeout': 60.0,
                     'reference': '{type: circle, radius: 10.0, speed: 4.0}'}) as (_, feeder):
        for k in range(5):
            feeder.send(sample_set(k, v=4.0, roll=0.0, y=0.0, nan='imu' if k == 3 else None))
        wait_until(lambda: len(feeder.commands()) >= 5, what='the commands')
        msgs = feeder.get('/moto/command')
    for m in msgs:                    # the safe command of the NaN sample 3 too
        assert list(m.name) == ['steering', 'rear_wheel']
        assert len(m.velocity) == 2 and all(math.isfinite(c) for c in m.velocity)
    assert all(m.velocity[1] > 0.0 for m in msgs)


def test_nan_sample_gives_safe_command_error_and_recovery():
    """Answer a NaN sample with zero steer rate, wheel speeds ramping down, ERROR; recover."""
    v = 6.0
    with controller({'brake_decel': 2.0}, sim_time=True) as (node, feeder):
        normal = [lockstep(feeder, k, sample_set(k, v)) for k in range(20)]
        safe = [lockstep(feeder, k, sample_set(k, v, nan='imu' if k % 2 else 'odom'))
                for k in range(20, 30)]
        after = [lockstep(feeder, k, sample_set(k, v)) for k in range(30, 40)]
        wait_until(lambda: any(s.level == DiagnosticStatus.ERROR for s in feeder.statuses()),
                   what='the ERROR diagnostic')
        errors = [s for s in feeder.statuses() if s.level == DiagnosticStatus.ERROR]
        state_stamps = {_ns(m.header.stamp) for m in feeder.get('/moto/controller_state')}
    assert any(c[0] != 0.0 for c in normal[5:])           # leaning: the EIC steers
    assert all(c[0] == 0.0 for c in safe)                 # steering held
    front = [c[1] for c in safe]
    assert all(c[1] == c[2] for c in safe)
    assert all(b <= a for a, b in zip(front, front[1:])) and front[-1] < front[0]
    # ramp from the last estimated speed at brake_decel (the node clock is the sim clock)
    assert front[0] == pytest.approx(v / P.r, abs=2.0 * 0.02 / P.r + 1e-9)
    assert front[0] - front[-1] == pytest.approx(2.0 * 0.09 / P.r, abs=2.0 * 0.02 / P.r)
    assert 'non-finite' in errors[0].message and 'safe command' in errors[0].message
    # recovered: the controller runs again from the next good sample
    assert all(math.isfinite(x) for c in after for x in c)
    assert all(k * PERIOD_NS in state_stamps for k in range(30, 40))
    assert not any(k * PERIOD_NS in state_stamps for k in range(20, 30))


def _moved(k, v, dx=0.0, dy=0.0):
    imu, odom, js = sample_set(k, v)
    odom.pose.pose.position.x += dx
    odom.pose.pose.position.y += dy
    return imu, odom, js


def test_position_jump_is_rejected_with_a_warning_and_a_lasting_one_rebased():
    """A 1e6 m jump on /odom: safe command, WARN naming it; a lasting jump becomes the track."""
    v = 6.0
    with controller({}, sim_time=True) as (node, feeder):
        for k in range(20):
            lockstep(feeder, k, sample_set(k, v))
        jump = lockstep(feeder, 20, _moved(20, v, dx=1e6))
        after = [lockstep(feeder, k, sample_set(k, v)) for k in range(21, 30)]
        wait_until(lambda: any('jumped' in s.message for s in feeder.statuses()),
                   what='the plausibility diagnostic')
        # the track itself moved 500 m (a sim ~/reset): five consistent samples re-base it
        moved = [lockstep(feeder, k, _moved(k, v, dy=500.0)) for k in range(30, 40)]
        state_stamps = {_ns(m.header.stamp) for m in feeder.get('/moto/controller_state')}
        warn = [s for s in feeder.statuses() if 'jumped' in s.message][0]
        implausible = node._counts['implausible_samples']
    assert jump[0] == 0.0 and jump[1] == jump[2]          # safe: steering held, braking
    assert 20 * PERIOD_NS not in state_stamps             # no control step on that set
    assert warn.level == DiagnosticStatus.WARN
    assert '/odom position jumped 1e+06 m in 0.01 s' in warn.message, warn.message
    assert 'safe command' in warn.message
    assert all(math.isfinite(x) for c in after for x in c)
    assert all(k * PERIOD_NS in state_stamps for k in range(21, 30))
    assert all(c[0] == 0.0 for c in moved[:4])            # rejected while unconfirmed
    assert not any(k * PERIOD_NS in state_stamps for k in range(30, 34))
    assert all(k * PERIOD_NS in state_stamps for k in range(34, 40))   # the new track
    assert implausible == 1 + 4
    assert 'implausible_samples' in {kv.key for kv in warn.values}


def test_stale_sensor_gives_safe_command_and_error():
    """/odom stops while sim time runs on: safe commands and an ERROR naming /odom."""
    with controller({'stale_timeout': 0.1}, sim_time=True) as (node, feeder):
        for k in range(20):
            lockstep(feeder, k, sample_set(k))
        n_normal = len(feeder.commands())
        for k in range(20, 60):               # 0.4 s of sim time without odometry
            imu, _, js = sample_set(k)
            feeder.clock(k)
            feeder.send((imu, None, js))
            time.sleep(0.003)
        wait_until(lambda: any(s.level == DiagnosticStatus.ERROR and 'stale' in s.message
                               for s in feeder.statuses()), what='the stale diagnostic')
        wait_until(lambda: len(feeder.commands()) > n_normal + 3, what='safe commands')
        stale = [s for s in feeder.statuses() if 'stale' in s.message][0]
        safe = feeder.commands()[n_normal:]
        # odometry back: the controller answers the next complete sets again
        for k in range(60, 63):
            feeder.clock(k)
            feeder.send(sample_set(k))
        wait_until(lambda: any(_ns(m.header.stamp) >= 61 * PERIOD_NS
                               for m in feeder.get('/moto/controller_state')),
                   what='the restarted controller')
        stamps = [t for t, _ in feeder.commands()]
    assert stale.level == DiagnosticStatus.ERROR
    assert '/odom' in stale.message and '/imu/data' not in stale.message
    assert all(c[0] == 0.0 and c[1] == c[2] for _, c in safe)
    assert all(20 * PERIOD_NS <= t < 60 * PERIOD_NS for t, _ in safe)   # latest IMU stamp
    assert safe[-1][1][1] < 6.0 / P.r
    assert len(stamps) == len(set(stamps))                  # never a stamp answered twice


def test_sync_latest_steps_on_its_timer_with_unsynchronised_sensors():
    """Step on the timer in sync latest (hardware): latest samples, IMU stamps; IMU stale: stop."""
    # the feed is no plant (its steering never follows): no actuator check
    with controller({'sync': 'latest', 'stale_timeout': 0.5, 'actuator_check': False}) as (
            node, feeder):
        k = 0
        end = time.monotonic() + 20.0

        def steering():
            return sum(1 for _, c in feeder.commands() if c[0] != 0.0)
        while steering() < 20 and time.monotonic() < end:   # odometry at half rate
            imu, odom, js = sample_set(k)
            imu.linear_acceleration.x = 1e-6 * (k % 5)      # a driver's noise: not frozen
            odom.header.stamp = _stamp(k + 1000)             # its own stamps
            feeder.send((imu, odom if k % 2 == 0 else None, js))
            k += 1
            time.sleep(0.01)
        running = feeder.commands()
        n_diag = len(feeder.statuses())
        # the sensors stop: the timer holds the latest samples, then they go stale
        wait_until(lambda: any(s.level == DiagnosticStatus.ERROR and 'stale' in s.message
                               for s in feeder.statuses()[n_diag:]), 5.0, 'the stale error')
        # no roll measurement: the steering centred (its angle 0 here) and braking
        wait_until(lambda: abs(feeder.commands()[-1][1][0]) < 1e-3, 2.0, 'a safe command')
        time.sleep(0.05)
        all_cmds = feeder.commands()
    imu_stamps = {i * PERIOD_NS for i in range(k)}
    assert sum(1 for _, c in running if c[0] != 0.0) >= 20
    assert all(t in imu_stamps for t, _ in all_cmds)       # stamped with the latest IMU
    assert all(abs(c[0]) < 1e-3 and c[1] == c[2] for _, c in all_cmds[-3:]), all_cmds[-5:]
    assert all_cmds[-1][1][2] < all_cmds[-30][1][2]        # the wheels brake


@pytest.mark.parametrize('reference,first', [
    ('eq68', (0.0, 40.0)),
    ('{type: circle, radius: 30.0, speed: 5.0, X_c: 10.0, Y_c: 20.0, theta_0: 0.5}',
     (10.0 + 30.0 * math.cos(0.5), 20.0 + 30.0 * math.sin(0.5))),
])
def test_reference_path_is_latched_in_odom_enu(reference, first):
    """A late subscriber gets /moto/reference_path: frame odom, first point = P(0) in ENU."""
    ctx = Context()
    rclpy.init(context=ctx)
    node = late = None
    try:
        node = ControllerNode(context=ctx, parameter_overrides=[
            Parameter('reference', value=reference),
            Parameter('params_file', value='table1_racing')])
        time.sleep(0.3)                       # published before anyone listens
        late = Node('late_viewer', context=ctx)
        got = []
        late.create_subscription(PathMsg, '/moto/reference_path', got.append, qos.LATCHED_QOS)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(late)
        end = time.monotonic() + 10.0
        while not got and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        executor.shutdown()
    finally:
        for n in (late, node):
            if n is not None:
                n.destroy_node()
        rclpy.try_shutdown(context=ctx)
    assert len(got) == 1
    path = got[0]
    assert path.header.frame_id == 'odom' and {p.header.frame_id for p in path.poses} == {'odom'}
    p0 = path.poses[0].pose.position
    assert (p0.x, p0.y) == pytest.approx(first, abs=1e-9)
    assert len(path.poses) >= 200


# ---------------------------------------------------------------------------- closed loop

class Recorder(Node):
    """Records ground truth, commands and the controller state of a closed-loop run."""

    RECORDED = ('/ground_truth/odom', '/ground_truth/state', '/moto/command',
                '/moto/controller_state')

    def __init__(self, context):
        """Subscribe to the recorded topics (sensor topics: see :meth:`arm`)."""
        super().__init__('test_recorder', context=context)
        self.lock = threading.Lock()
        self.gt, self.cmd, self.ctrl = [], [], []
        self.fallen = False
        self.create_subscription(Odometry, '/ground_truth/odom', self._on_gt,
                                 qos.GROUND_TRUTH_QOS)
        self.create_subscription(JointState, '/ground_truth/state', self._on_state,
                                 qos.GROUND_TRUTH_QOS)
        self.create_subscription(JointState, '/moto/command', self._on_cmd, qos.COMMAND_QOS)
        self.create_subscription(JointState, '/moto/controller_state', self._on_ctrl,
                                 qos.GROUND_TRUTH_QOS)

    def arm(self):
        """Subscribe to the sensor topics: the lockstep sim (2 subscribers) starts now."""
        for topic, typ in (('/imu/data', Imu), ('/odom', Odometry),
                           ('/joint_states', JointState)):
            self.create_subscription(typ, topic, lambda m: None, qos.SENSOR_QOS)

    def _on_gt(self, m):
        with self.lock:
            self.gt.append((_ns(m.header.stamp), m.pose.pose.position.x,
                            m.pose.pose.position.y))

    def _on_state(self, m):
        if m.position[list(m.name).index('fallen [1]')] > 0.5:
            self.fallen = True

    def _on_cmd(self, m):
        with self.lock:
            self.cmd.append((_ns(m.header.stamp), tuple(m.velocity)))

    def _on_ctrl(self, m):
        with self.lock:
            self.ctrl.append((_ns(m.header.stamp), list(m.position)))

    def t(self):
        """Return the last ground-truth stamp [s]."""
        with self.lock:
            return self.gt[-1][0] / NS if self.gt else 0.0


def _spawn(module, params, log):
    args = [sys.executable, '-m', f'moto_sim_node.{module}', '--ros-args']
    for k, v in params.items():
        v = ('true' if v else 'false') if isinstance(v, bool) else (
            json.dumps(v) if isinstance(v, str) else repr(v))
        args += ['-p', f'{k}:={v}']
    return subprocess.Popen(args, cwd=REPO, env=_env(), stdout=log.open('w'),
                            stderr=subprocess.STDOUT)


def _stop(p):
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    try:
        p.wait(timeout=10.0)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()


def closed_loop(sim, ctrl, duration, timeout=120.0):
    """Run sim_node (lockstep) + controller_node subprocesses for ``duration`` of sim time."""
    ctx = Context()
    rclpy.init(context=ctx)
    rec = Recorder(ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(rec)
    spin = threading.Thread(target=ex.spin, daemon=True)
    spin.start()
    tmp = Path(tempfile.mkdtemp(prefix='test_controller_node_'))
    procs = {}
    try:
        procs['sim'] = _spawn('sim_node', dict({**RACING, **sim}, mode='lockstep',
                                               lockstep_min_subscribers=2), tmp / 'sim.log')
        procs['ctrl'] = _spawn('controller_node', dict({**RACING_EQ68, **ctrl}, use_sim_time=True,
                                                       auto_arm=True, engage_speed=0.0),
                               tmp / 'ctrl.log')
        wait_until(lambda: all(rec.count_publishers(t) for t in Recorder.RECORDED), 60.0,
                   'the publishers of both nodes')
        time.sleep(0.5)                 # let both nodes match the recorder's readers
        rec.arm()
        end = time.monotonic() + timeout
        while rec.t() < duration and not rec.fallen and time.monotonic() < end:
            assert all(p.poll() is None for p in procs.values()), \
                {k: (tmp / f'{k}.log').read_text()[-2000:] for k in procs}
            time.sleep(0.02)
        _stop(procs['ctrl'])            # the lockstep sim stalls; let the recorder drain
        n, quiet = None, time.monotonic()
        while time.monotonic() - quiet < 0.3:
            if len(rec.cmd) + len(rec.gt) != n:
                n, quiet = len(rec.cmd) + len(rec.gt), time.monotonic()
            time.sleep(0.02)
    finally:
        for p in procs.values():
            _stop(p)
        ex.shutdown(timeout_sec=5.0)
        spin.join(5.0)
        rec.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return rec


EQ68_SIM = {'x0': 0.0, 'y0': 40.0, 'yaw0': 0.0, 'v0': 0.1, 'seed': 1}   # paper noise
EQ68_CTRL = {'mode': 'path_following', 'reference': 'eq68', 'beta1': 0.0025, 'beta2': 100.0,
             'eic_preset': 'paper', 'jerk_feedforward': 0.0}   # the paper's run


def test_closed_loop_eq68_path_following_converges():
    """Eq. (68) from (0, 40) at 0.1 m/s with the paper's noise: up, cross-track < 0.5 m."""
    t0 = time.monotonic()
    rec = closed_loop(EQ68_SIM, EQ68_CTRL, 28.0)
    wall = time.monotonic() - t0
    path = eq68()
    late = [(x, y) for t, x, y in rec.gt if t >= 18 * NS]
    cte = np.array([path.closest_point(x, y).distance for x, y in late])
    tau = rec.ctrl[-1][1][STATE_NAMES.index('tau [s]')]
    print(f'eq. (68) through the nodes: {rec.t():.1f} s sim in {wall:.1f} s wall, cross-track '
          f'over the last 10 s max {cte.max():.3f} m, tau {tau:.1f} s')
    assert not rec.fallen and rec.t() >= 28.0
    assert len(late) >= 990 and cte.max() < 0.5
    assert tau > 20.0                          # it follows the path, it does not wait
    # every sample answered, with the sample's stamp
    assert [t for t, _ in rec.cmd] == [t for t, *_ in rec.gt][:len(rec.cmd)]
    assert len(rec.cmd) >= len(rec.gt) - 1


def test_closed_loop_tracking_a_circle_converges():
    """EIC tracking of a 40 m circle at 8 m/s from on the circle: up, error -> a few cm."""
    rec = closed_loop({'x0': 40.0, 'y0': 0.0, 'yaw0': math.pi / 2, 'v0': 8.0, 'seed': 2},
                      {'mode': 'tracking',
                       'reference': '{type: circle, radius: 40.0, speed: 8.0}'}, 15.0)
    gt = {t: (x, y) for t, x, y in rec.gt}
    ix, iy = STATE_NAMES.index('ref_x [m]'), STATE_NAMES.index('ref_y [m]')
    err = [(t, math.hypot(gt[t][0] - s[ix], gt[t][1] - s[iy])) for t, s in rec.ctrl if t in gt]
    first = rec.ctrl[0][1]
    late = [e for t, e in err if t >= 10 * NS]
    print(f'circle tracking: max error {max(e for _, e in err):.3f} m, over the last 5 s '
          f'{max(late):.3f} m')
    assert not rec.fallen and rec.t() >= 15.0
    assert (first[ix], first[iy]) == pytest.approx((40.0, 0.0), abs=1e-9)   # tau = 0, ENU
    assert len(late) >= 490 and max(late) < 0.15


def _canonical(cmds):
    return {t: tuple(v.hex() for v in c) for t, c in cmds}


def test_lockstep_runs_are_repeatable_and_equal_the_offline_loop():
    """
    Two identical lockstep runs give identical commands; noise-free, the ROS loop is offline.

    The offline loop (moto_control.offline.loop, SAE, the ENU numbers used unchanged) is the mirror
    image of the ROS run in SAE, i.e. the same numbers in ENU: the frames adapter, the mirrored
    reference, the estimator period, tau and the stamps all agree to rounding.
    """
    a = closed_loop(EQ68_SIM, EQ68_CTRL, 4.0)
    b = closed_loop(EQ68_SIM, EQ68_CTRL, 4.0)
    ca, cb = _canonical(a.cmd), _canonical(b.cmd)
    common = sorted(set(ca) & set(cb))
    assert len(common) >= 400 and common[0] == 0
    differ = [t for t in common if ca[t] != cb[t]]
    assert not differ, f'first differing command at {differ[0] / NS:.2f} s: ' \
        f'{ca[differ[0]]} != {cb[differ[0]]}'
    assert any(float.fromhex(ca[t][0]) != 0.0 for t in common)

    zero = {f'noise_{k}': 0.0 for k in ('velocity', 'acceleration', 'roll', 'yaw')}
    ros = closed_loop(dict(EQ68_SIM, **zero), EQ68_CTRL, 8.0)
    log = run_closed_loop(P, EICConfig(params=P), initial_state(P, v0=0.1, X=0.0, Y=40.0), 8.0,
                          path=eq68(), vf_gains=VelocityFieldGains(),
                          noise=NoiseConfig.noiseless(), est_cfg=EstimatorConfig(dt=0.01))
    gt = {t: (x, y) for t, x, y in ros.gt}
    diffs = [math.hypot(gt[k * PERIOD_NS][0] - X, gt[k * PERIOD_NS][1] - Y)
             for k, (X, Y) in enumerate(zip(log.col('X'), log.col('Y'))) if k * PERIOD_NS in gt]
    print(f'ROS vs offline, noise-free, 8 s: max position difference {max(diffs):.2e} m')
    assert len(diffs) == 800 and max(diffs) < 1e-9
    assert math.hypot(*np.subtract(gt[799 * PERIOD_NS], (0.0, 40.0))) > 5.0   # it moved


def test_config_yaml_lists_every_parameter_with_its_default():
    """config/controller_node.yaml holds exactly the declared parameters, at their defaults."""
    from moto_sim_node.controller_node import _PARAMS
    import yaml
    path = REPO / 'config' / 'controller_node.yaml'
    # read as rcl reads a --params-file (YAML types; a quoted string stays a string: rclpy's
    # parameter_dict_from_yaml_file would re-read the default reference's mapping text)
    values = yaml.safe_load(path.read_text())['/**']['ros__parameters']
    table = {name: default for name, default, *_ in _PARAMS}
    assert set(values) == set(table)
    for name, default in table.items():
        assert values[name] == default and type(values[name]) is type(default), name
