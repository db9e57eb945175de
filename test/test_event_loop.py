"""
runtime.event_loop on real DDS: lockstep lossless, sim-time timers, services, stop, signals.

The sim runs in an :class:`EventLoop` beside the probe of the sim_node tests
(:class:`helpers.sim.Probe`; each test in its own ``Context``, CONVENTIONS.md item 14); the
signal tests start ``sim_node`` as a process, whose ``main()`` spins the event loop
(``event_loop`` defaults to ``waitset``).
"""

from contextlib import contextmanager
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from helpers.ros import wait_until
from helpers.sim import NS, Probe, SENSORS, stamp_ns as _ns
from moto_sim_node.runtime.event_loop import EventLoop
from moto_sim_node.sim_node import SimNode
import pytest
import rclpy
from rclpy.clock import ClockType
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool

REPO = Path(__file__).resolve().parent.parent


@contextmanager
def looping(overrides, respond=None):
    """Run sim_node and the probe in one EventLoop thread; yield ``(node, probe, loop)``."""
    ctx = Context()
    rclpy.init(context=ctx)
    node = probe = thread = None
    loop = EventLoop(context=ctx)
    try:
        node = SimNode(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
        probe = Probe(ctx, respond, node.sim.period_ns)
        loop.add_node(node)
        loop.add_node(probe)
        thread = threading.Thread(target=loop.spin, daemon=True)
        thread.start()
        yield node, probe, loop
    finally:
        if probe is not None:
            probe.respond = None
        loop.stop()
        if thread is not None:
            thread.join(5.0)
            assert not thread.is_alive(), 'stop() did not end spin()'
        loop.shutdown()
        for n in (probe, node):
            if n is not None:
                n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_lockstep_is_lossless_in_the_event_loop():
    """Every sample answered: the sim advances one period per command, nothing lost or doubled."""
    n = 300
    with looping({'mode': 'lockstep', 'v0': 5.0},
                 respond=lambda k, p: [0.0, 50.0, 50.0]) as (node, probe, loop):
        wait_until(lambda: all(probe.count(t) >= n for t in SENSORS), 60.0, f'{n} samples')
        assert loop.wakeups > 0 and loop.callbacks >= loop.wakeups
    for topic in SENSORS + ('/clock',):
        msgs = probe.get(topic)
        stamps = [_ns(m.clock) if topic == '/clock' else _ns(m.header.stamp) for m in msgs]
        assert stamps == [k * node.sim.period_ns for k in range(len(stamps))], topic


def test_ros_clock_timer_under_sim_time_fires_without_busy_looping():
    """A node-clock timer follows /clock; while /clock stands still the loop sleeps."""
    ctx = Context()
    rclpy.init(context=ctx)
    loop = EventLoop(context=ctx)
    node = Node('timed', context=ctx, parameter_overrides=[Parameter('use_sim_time', value=True)])
    feeder = Node('feeder', context=ctx)
    pub = feeder.create_publisher(Clock, '/clock', 10)
    fired = []
    try:
        assert node.get_clock().clock_type == ClockType.ROS_TIME
        node.create_timer(0.1, lambda: fired.append(node.get_clock().now().nanoseconds))
        loop.add_node(node)
        wait_until(lambda: pub.get_subscription_count() >= 1, 10.0, 'the /clock subscription')
        for k in range(1, 11):              # 1 s of sim time in 0.1 s steps
            pub.publish(Clock(clock=rclpy.time.Time(nanoseconds=k * NS // 10).to_msg()))
            end = time.monotonic() + 0.2
            while time.monotonic() < end:
                loop.spin_once(timeout_sec=0.05)
        assert 8 <= len(fired) <= 11, fired
        assert all(b > a for a, b in zip(fired, fired[1:]))
        before, end = loop.wakeups, time.monotonic() + 0.5
        while time.monotonic() < end:       # /clock stands still: only the 50 ms timeouts
            loop.spin_once(timeout_sec=0.05)
        assert loop.wakeups - before <= 15, loop.wakeups - before
        assert len(fired) <= 11
    finally:
        loop.shutdown()
        for n in (feeder, node):
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_services_are_served_and_futures_complete():
    """~/pause answered through the loop (the client lives in the same loop)."""
    with looping({'mode': 'lockstep'}) as (node, probe, loop):
        loop.stop()
        time.sleep(0.2)                     # the spin thread ends; drive the loop here
        client = probe.create_client(SetBool, '/sim_node/pause')
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(SetBool.Request(data=True))
        loop.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.done() and future.result().success
        assert future.result().message.startswith('paused')


def test_subscriptions_destroyed_and_created_between_wake_ups():
    """A destroyed subscription is dropped at once; a new one is waited on within 0.1 s."""
    ctx = Context()
    rclpy.init(context=ctx)
    loop = EventLoop(context=ctx)
    node = Node('subs', context=ctx)
    pub = node.create_publisher(Clock, 'ticks', 10)
    got = []
    try:
        old = node.create_subscription(Clock, 'ticks', lambda m: got.append('old'), 10)
        loop.add_node(node)
        loop.spin_once(timeout_sec=0)
        node.destroy_subscription(old)
        loop.spin_once(timeout_sec=0)           # no error for the destroyed handle
        node.create_subscription(Clock, 'ticks', lambda m: got.append('new'), 10)
        wait_until(lambda: pub.get_subscription_count() == 1, 10.0, 'one subscription')
        end = time.monotonic() + 10.0
        while 'new' not in got and time.monotonic() < end:
            pub.publish(Clock())
            loop.spin_once(timeout_sec=0.05)
        assert 'new' in got and 'old' not in got
    finally:
        loop.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_sim_node_process_stops_cleanly_on_a_signal(sig):
    """The node's main() in the event loop: exit 0, no traceback, within a second or two."""
    proc = subprocess.Popen([sys.executable, '-m', 'moto_sim_node.sim_node', '--ros-args',
                             '-p', 'mode:=realtime'], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED='1'))
    try:
        end = time.monotonic() + 60.0
        lines = []
        while time.monotonic() < end:
            line = proc.stdout.readline()
            lines.append(line)
            if 'realtime at' in line or not line:
                break
        time.sleep(1.0)                     # a second of realtime ticks in the loop
        t0 = time.monotonic()
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=20.0)
        assert proc.returncode == 0, ''.join(lines) + out
        assert 'Traceback' not in out, out
        assert time.monotonic() - t0 < 10.0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
