"""
The probe of the sim_node tests: collects every sim output, optionally answers each sample.

A :class:`Probe` subscribes to every sim_node output (:data:`TOPICS`, with the package's QoS
by role) and, given ``respond``, answers each complete sensor sample (:data:`SENSORS`, one
stamp) with a command on ``/moto/command``, as a lockstep controller does.
"""

from collections import defaultdict
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from moto_sim_node.runtime import qos
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

NAMES = ['steering', 'front_wheel', 'rear_wheel']
NS = 1_000_000_000
TOPICS = {
    '/imu/data': (Imu, qos.SENSOR_QOS), '/odom': (Odometry, qos.SENSOR_QOS),
    '/joint_states': (JointState, qos.SENSOR_QOS), '/clock': (Clock, qos.CLOCK_QOS),
    '/ground_truth/odom': (Odometry, qos.GROUND_TRUTH_QOS),
    '/ground_truth/state': (JointState, qos.GROUND_TRUTH_QOS),
    '/diagnostics': (DiagnosticArray, qos.DIAGNOSTICS_QOS),
}
SENSORS = ('/imu/data', '/odom', '/joint_states')


def stamp_ns(stamp) -> int:
    """Return a builtin_interfaces/Time in nanoseconds."""
    return stamp.sec * NS + stamp.nanosec


class Probe(Node):
    """Collects every sim output; optionally answers each sensor sample with a command."""

    def __init__(self, context, respond=None, period_ns=10_000_000):
        """Subscribe to everything; ``respond(k, probe) -> velocity list or (names, vel)``."""
        super().__init__('probe', context=context)
        self.lock = threading.Lock()
        self.msgs = defaultdict(list)
        self.wall = defaultdict(list)
        self.respond = respond
        self.period_ns = period_ns
        self._seen = defaultdict(set)
        self._answered = set()
        for topic, (typ, profile) in TOPICS.items():
            self.create_subscription(typ, topic, lambda m, t=topic: self._cb(t, m), profile)
        self.pub = self.create_publisher(JointState, '/moto/command', qos.COMMAND_QOS)

    def _cb(self, topic, msg):
        with self.lock:
            self.msgs[topic].append(msg)
            self.wall[topic].append(time.monotonic())
        if self.respond is None or topic not in SENSORS:
            return
        stamp = stamp_ns(msg.header.stamp)
        self._seen[stamp].add(topic)
        if len(self._seen[stamp]) == 3 and stamp not in self._answered:
            self._answered.add(stamp)
            answer = self.respond(stamp // self.period_ns, self)
            if answer is not None:
                self.command(answer, msg.header.stamp)

    def command(self, answer, stamp=None):
        """Publish a command: a velocity list for NAMES or a (names, velocity) pair."""
        names, vel = (NAMES, answer) if not isinstance(answer, tuple) else answer
        cmd = JointState()
        if stamp is not None:
            cmd.header.stamp = stamp
        cmd.name = list(names)
        cmd.velocity = [float(v) for v in vel]
        self.pub.publish(cmd)

    def get(self, topic):
        """Return a copy of the messages received on ``topic``."""
        with self.lock:
            return list(self.msgs[topic])

    def count(self, topic):
        """Return how many messages arrived on ``topic``."""
        with self.lock:
            return len(self.msgs[topic])

    def statuses(self, name='sim_node: command'):
        """Return every received DiagnosticStatus called ``name``."""
        return [s for a in self.get('/diagnostics') for s in a.status if s.name == name]
