"""
Namespaces: every topic name is relative, so ``-r __ns:=/bikeN`` moves a bike.

- Two complete bikes, ``/bike1`` and ``/bike2`` (sim_node lockstep + controller_node each, as
  four processes) in one graph on one ROS domain: each controller answers only its own sim
  (one command per own sample, with the own stamps), each bike drives its own scenario from
  its own start, and no topic of a bike is left in the root namespace. ``/clock`` is global
  by convention; each bike's is remapped (``-r /clock:=/bikeN/clock``), as two simulated
  bikes in one graph need.
- A ``/**`` parameter file applies under a namespace.
- bag_recorder resolves relative topic names in its namespace; bag_report finds a bike's
  namespace in a bag.
"""

import math
import os
import signal
import threading
import time

from helpers.ros import (ros_context, spinning, start_node as _start, stop_group as _kill_group,
                         wait_until)
from moto_control.references import eq68
from moto_sim_node.bag.metadata import normalise_topic
from moto_sim_node.bag.report import find_namespace, in_namespace
from moto_sim_node.runtime import qos
from moto_sim_node.sim_node import SimNode
from nav_msgs.msg import Odometry
import pytest
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

NS = 1_000_000_000
BIKES = {
    # EIC tracking of a 40 m circle from on the circle (test_controller_node's circle run)
    '/bike1': ({'x0': 40.0, 'y0': 0.0, 'yaw0': math.pi / 2, 'v0': 8.0, 'seed': 2},
               {'mode': 'tracking', 'reference': '"{type: circle, radius: 40.0, speed: 8.0}"'}),
    # eq. (68) path following from (0, 40) at 0.1 m/s (the paper's run)
    '/bike2': ({'x0': 0.0, 'y0': 40.0, 'yaw0': 0.0, 'v0': 0.1, 'seed': 1},
               {'mode': 'path_following', 'reference': 'eq68', 'eic_preset': 'paper'}),
}
DURATION = 4.0      # sim seconds per bike


class _Watcher(Node):
    """Per bike: ground truth and commands (stamps), and a gate on the sensor topics."""

    def __init__(self, context):
        super().__init__('watcher', context=context)
        self.lock = threading.Lock()
        self.gt = {ns: [] for ns in BIKES}
        self.cmd = {ns: [] for ns in BIKES}
        for ns in BIKES:
            self.create_subscription(Odometry, f'{ns}/ground_truth/odom',
                                     lambda m, ns=ns: self._on_gt(ns, m), qos.GROUND_TRUTH_QOS)
            self.create_subscription(JointState, f'{ns}/moto/command',
                                     lambda m, ns=ns: self._on_cmd(ns, m), qos.COMMAND_QOS)

    def _on_gt(self, ns, m):
        with self.lock:
            self.gt[ns].append((m.header.stamp.sec * NS + m.header.stamp.nanosec,
                                m.pose.pose.position.x, m.pose.pose.position.y))

    def _on_cmd(self, ns, m):
        with self.lock:
            self.cmd[ns].append(m.header.stamp.sec * NS + m.header.stamp.nanosec)

    def open_gate(self):
        """Subscribe each bike's sensor topics: its lockstep sim (2 subscribers) starts."""
        for ns in BIKES:
            for typ, topic in ((Imu, 'imu/data'), (Odometry, 'odom'),
                               (JointState, 'joint_states')):
                self.create_subscription(typ, f'{ns}/{topic}', lambda _m: None, qos.SENSOR_QOS)

    def t(self, ns):
        """Return the last ground-truth stamp of bike ``ns`` [s]."""
        with self.lock:
            return self.gt[ns][-1][0] / NS if self.gt[ns] else 0.0


def test_two_bikes_in_one_graph_without_cross_talk(tmp_path):
    """/bike1 and /bike2 (sim + controller each) close their own loops, nothing crosses."""
    procs = []
    try:
        for ns, (sim, ctrl) in BIKES.items():
            name = ns.strip('/')
            # /clock is global by convention: two sims in one graph each get their own, or
            # each controller's clock would jump between the two sims' times (stale sensors)
            ros_args = ('-r', f'__ns:={ns}', '-r', f'/clock:={ns}/clock')
            # both bikes ride the racing bike of Table 1 (the nodes' default: the pocket bike)
            procs.append(_start('sim_node', dict(sim, mode='lockstep', params_file='table1_racing',
                                                 lockstep_min_subscribers=2),
                                tmp_path / f'{name}_sim.log', ros_args))
            procs.append(_start('controller_node', dict(ctrl, use_sim_time='true',
                                                        params_file='table1_racing',
                                                        auto_arm='true', engage_speed=0.0),
                                tmp_path / f'{name}_ctrl.log', ros_args))
        with ros_context() as ctx:
            w = _Watcher(ctx)
            with spinning(ctx, w):
                wait_until(lambda: all(w.count_publishers(f'{ns}/{t}') == 1 for ns in BIKES
                                       for t in ('ground_truth/odom', 'moto/command')), 60.0,
                           'both bikes')
                time.sleep(0.5)             # let both nodes match the watcher's readers
                w.open_gate()
                end = time.monotonic() + 60.0
                while min(w.t(ns) for ns in BIKES) < DURATION and time.monotonic() < end:
                    assert all(p.poll() is None for p in procs), [
                        (f.name, f.read_text()[-1500:]) for f in tmp_path.glob('*.log')]
                    time.sleep(0.05)
                topics = {t for t, _ in w.get_topic_names_and_types()}
                graph = {ns: (w.count_publishers(f'{ns}/moto/command'),
                              w.count_subscribers(f'{ns}/moto/command'),
                              w.count_publishers(f'{ns}/imu/data')) for ns in BIKES}
                with w.lock:
                    gt = {ns: list(v) for ns, v in w.gt.items()}
                # the loops run on while the watcher reads, and the watcher (one executor, ten
                # topics) can lag the two loops by hundreds of commands: stop the controllers
                # (their sims then wait), and let the watcher take what was delivered
                for p in procs[1::2]:
                    os.killpg(p.pid, signal.SIGINT)
                for p in procs[1::2]:
                    p.wait(timeout=20)
                last, end = None, time.monotonic() + 10.0
                while time.monotonic() < end:
                    with w.lock:
                        counts = tuple(len(v) for v in w.cmd.values())
                    if counts == last:
                        break
                    last = counts
                    time.sleep(0.3)
                with w.lock:
                    cmd = {ns: list(v) for ns, v in w.cmd.items()}
    finally:
        for p in procs:
            _kill_group(p)
    # nothing of a bike in the root namespace (the graph's own topics aside)
    bike_topics = ('/imu/data', '/odom', '/joint_states', '/moto/command', '/ground_truth/odom',
                   '/moto/reference_path', '/diagnostics')
    assert not topics & set(bike_topics), sorted(topics)
    assert {f'/bike1{t}' for t in bike_topics} <= topics, sorted(topics)
    for ns in BIKES:
        # one command publisher (its controller), two readers (its sim and the watcher)
        assert graph[ns] == (1, 2, 1), (ns, graph[ns])
        stamps = [t for t, *_ in gt[ns]]
        assert stamps[-1] >= DURATION * NS, ns
        # lockstep: each own sample answered once with its own stamp, nothing else arrives
        # (commands answer samples after the ground-truth snapshot too; a command or two in
        # flight when its controller stopped may be missing)
        n = min(len(cmd[ns]), len(stamps))
        assert cmd[ns][:n] == stamps[:n] and n >= len(stamps) - 3, (ns, n, len(stamps))
        assert len(set(cmd[ns])) == len(cmd[ns]), ns
    for log in tmp_path.glob('*_ctrl.log'):       # never a stale sensor, never a safe command
        text = log.read_text()
        assert 'restarted' not in text and 'stale' not in text, (log.name, text[-2000:])
    assert {'/bike1/clock', '/bike2/clock'} <= topics and '/clock' not in topics
    # each bike drove its own scenario from its own start
    r = [math.hypot(x, y) for _, x, y in gt['/bike1']]
    assert gt['/bike1'][0][1:] == pytest.approx((40.0, 0.0), abs=1e-6)
    assert max(abs(v - 40.0) for v in r) < 1.0       # the transient is ~0.6 m
    path = eq68()
    assert gt['/bike2'][0][1:] == pytest.approx((0.0, 40.0), abs=1e-6)
    assert max(path.closest_point(x, y).distance for _, x, y in gt['/bike2']) < 1.0
    assert gt['/bike2'][-1][1] > 1.0          # it moved (0.1 m/s start, accelerating)


def test_parameter_file_under_wildcard_applies_in_a_namespace(tmp_path):
    """A '/**' file (as config/*.yaml) sets the parameters of sim_node under /bike1."""
    f = tmp_path / 'sim.yaml'
    f.write_text('/**:\n  ros__parameters:\n    rate_hz: 50.0\n    seed: 7\n')
    with ros_context() as ctx:
        node = SimNode(context=ctx, cli_args=['--ros-args', '-r', '__ns:=/bike1',
                                              '--params-file', str(f)])
        try:
            assert node.get_namespace() == '/bike1'
            assert (node.config.rate_hz, node.config.seed) == (50.0, 7)
            assert node.resolve_topic_name('odom') == '/bike1/odom'
            assert node._pub_imu.topic_name == '/bike1/imu/data'
            assert node._pub_clock.topic_name == '/clock'
        finally:
            node.destroy_node()


def test_recorder_and_report_names_in_a_namespace():
    """Relative recorder topics resolve in its namespace; the report finds a bike's namespace."""
    assert normalise_topic('odom', '/bike1', 'bag_recorder') == '/bike1/odom'
    assert normalise_topic('/clock', '/bike1', 'bag_recorder') == '/clock'
    assert normalise_topic('~/status', '/bike1', 'bag_recorder') == '/bike1/bag_recorder/status'
    assert normalise_topic('odom') == '/odom'
    assert in_namespace('/odom', '/bike1') == '/bike1/odom'
    assert in_namespace('/clock', '/bike1') == '/clock'
    assert find_namespace(['/clock', '/odom', '/imu/data']) == '/'
    assert find_namespace(['/clock', '/bike1/odom', '/bike1/ground_truth/odom']) == '/bike1'
    with pytest.raises(Exception, match='--namespace'):
        find_namespace(['/bike1/odom', '/bike2/odom'])
