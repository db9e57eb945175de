"""
The demo's own node: progress figures and the start-up gate (:mod:`moto_sim_node.demo`).

Imported by ``demo.main`` once the command line is parsed, so that a Ctrl-C during the
imports of rclpy and the messages is a one-line exit, not a traceback.
"""

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from moto_dynamics import frames
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState

from .qos import DIAGNOSTICS_QOS, GROUND_TRUTH_QOS, SENSOR_QOS

#: the poll mode's ground-truth reader: best effort (the sim's reliable KEEP_ALL writer never
#: waits for it), the newest sample only
_LATEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                         history=HistoryPolicy.KEEP_LAST)

__all__ = ['Monitor', 'spin_until']


class Monitor(Node):
    """Progress figures from ground truth and the sim's diagnostics."""

    def __init__(self, poll: bool = False, **kwargs):
        """
        Subscribe to ``ground_truth/odom`` and ``diagnostics``.

        :param poll: take ``ground_truth/odom`` only when :meth:`poll` is called (best effort,
            depth 1, on a node of its own that no loop waits on), instead of a callback per
            sample: the demo then wakes for diagnostics and its 0.1 s timeout only, not once
            per 10 ms step (fewer wake-ups per step)
        """
        super().__init__('demo_monitor', **kwargs)
        self.t = 0.0
        self.n = 0
        self.max_roll = 0.0
        self.speed = 0.0
        self.fallen = False
        self._poll_node = self._poll_sub = None
        if poll:
            self._poll_node = Node('demo_monitor_poll', **kwargs)
            self._poll_sub = self._poll_node.create_subscription(
                Odometry, 'ground_truth/odom', self._on_odom, _LATEST_QOS)
        else:
            self.create_subscription(Odometry, 'ground_truth/odom', self._on_odom,
                                     GROUND_TRUTH_QOS)
        self.create_subscription(DiagnosticArray, 'diagnostics', self._on_diag, DIAGNOSTICS_QOS)

    def poll(self) -> None:
        """Take the newest ``ground_truth/odom`` sample (poll mode; no effect otherwise)."""
        sub = self._poll_sub
        if sub is None:
            return
        latest = None
        while True:
            taken = sub.handle.take_message(sub.msg_type, sub.raw)   # as the executor does
            if taken is None:
                break
            latest = taken[0]
        if latest is not None:
            self._on_odom(latest)

    def destroy_node(self):
        """Destroy the poll node too."""
        if self._poll_node is not None:
            self._poll_node.destroy_node()
            self._poll_node = None
        return super().destroy_node()

    def _on_odom(self, msg: Odometry) -> None:
        self.n += 1     # samples seen (poll mode: polls that found one)
        self.t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        q = msg.pose.pose.orientation
        roll, _ = frames.quaternion_to_roll_yaw((q.x, q.y, q.z, q.w))
        self.max_roll = max(self.max_roll, abs(roll))
        self.speed = msg.twist.twist.linear.x

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            if (st.name.startswith('sim_node') and st.level == DiagnosticStatus.ERROR
                    and 'fall' in st.message.lower()):
                self.fallen = True

    def recorder_has(self, topics) -> bool:
        """Return True once bag_recorder subscribes to every one of ``topics``."""
        for topic in topics:
            nodes = {i.node_name for i in self.get_subscriptions_info_by_topic(topic)}
            if 'bag_recorder' not in nodes:
                return False
        return True

    def open_gate(self) -> None:
        """Subscribe to the sensor topics: the sim's last awaited subscriber (see main)."""
        self._gate = [self.create_subscription(t, n, lambda _m: None, SENSOR_QOS)
                      for t, n in ((Imu, 'imu/data'), (Odometry, 'odom'),
                                   (JointState, 'joint_states'))]

    def close_gate(self) -> None:
        """Drop the gate subscriptions once the run is going."""
        for sub in getattr(self, '_gate', ()):
            self.destroy_subscription(sub)
        self._gate = []


def spin_until(loop, mon: Monitor, cond, timeout: float, procs) -> bool:
    """Spin ``loop`` (holding ``mon``) until ``cond()``; False on timeout or a dead process."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        loop.spin_once(timeout_sec=0.05)
        if cond():
            return True
        if any(p.poll() is not None for p in procs):
            return False
    return False
