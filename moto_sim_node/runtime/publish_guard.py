"""
Publishing that no reader can stop: a failed ``publish()`` is counted and reported, not raised.

A reliable KEEP_ALL writer (the lossless profiles of :mod:`moto_sim_node.runtime.qos`) with one
KEEP_ALL reader that does not take (a suspended recorder, a hung driver) fills its history;
after about 10 000 messages ``publish()`` blocks for Fast DDS's ``max_blocking_time``
(0.1 s) and raises ``RCLError: cannot publish data``, and from then on every publication
fails, for every reader: the writer's history is shared. Uncaught, that ends the node, and
with the controller nothing then stops the bike.

Every publish path of every node (sim_node, controller_node, lean_steer_node, bag_player)
goes through :meth:`PublishGuard.publish`. On a failure it

- counts it per topic, logs it once per topic, and reports a WARN naming the topic in
  ``/diagnostics`` (:meth:`PublishGuard.conditions`);
- replaces a KEEP_ALL publisher by a reliable KEEP_LAST :data:`FALLBACK_DEPTH` one on the
  same topic (same reliability and durability, so every reader still matches), waits up to
  :data:`FALLBACK_MATCH_TIMEOUT` for the readers to match it, and publishes the message
  again there. A KEEP_LAST writer overwrites what the stalled reader never acknowledged
  instead of blocking, so the readers that keep up (the controller of a lockstep sim, the
  sim of a lockstep controller) get every message, and the loop goes on, still lossless and
  repeatable for them; the stalled reader loses what it did not take.

An error after the context was shut down (Ctrl-C racing a callback) is raised as before.
"""

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import HistoryPolicy, QoSProfile

from .start import rcl_message

__all__ = ['FALLBACK_DEPTH', 'FALLBACK_MATCH_TIMEOUT', 'PublishGuard', 'RCLError',
           'fallback_qos']

#: History depth of the KEEP_LAST publisher that replaces a failing KEEP_ALL one [messages].
FALLBACK_DEPTH = 1000
#: Longest wait for the readers to match the replacement publisher [s wall].
FALLBACK_MATCH_TIMEOUT = 1.0

#: rclpy's error type of a failed rcl call (not exported under a public name).
RCLError = _rclpy.RCLError
_WARN = DiagnosticStatus.WARN
_OK = DiagnosticStatus.OK


def fallback_qos(profile: QoSProfile) -> QoSProfile:
    """Return ``profile`` with history KEEP_LAST :data:`FALLBACK_DEPTH` (same reliability)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=FALLBACK_DEPTH,
                      reliability=profile.reliability, durability=profile.durability)


class PublishGuard:
    """Publish through rclpy publishers; count and report the failures per topic."""

    def __init__(self, node):
        """
        Guard the publishers of ``node``.

        :param node: the rclpy node (its context and logger are used)
        """
        self._node = node
        #: failed publications per topic (fully qualified name)
        self.failures = {}
        #: the first error of each failing topic, one line
        self.errors = {}
        #: a topic failed for the first time since the last :meth:`reported`
        self.fresh = False
        #: topics whose KEEP_ALL publisher was replaced by a KEEP_LAST one
        self.replaced = set()
        self._last_report_ns = None
        self._replacement = {}      # original publisher -> its KEEP_LAST replacement

    def publish(self, pub, msg) -> bool:
        """
        Publish ``msg`` on ``pub``; return False (counted, logged once) if rcl refused it.

        :raises RCLError: the node's context is shut down (the node is ending anyway)
        """
        pub = self._replacement.get(pub, pub)
        try:
            pub.publish(msg)
            return True
        except RCLError as exc:
            if not self._node.context.ok():
                raise
            topic = pub.topic_name
            n = self.failures.get(topic, 0) + 1
            self.failures[topic] = n
            replace = pub.qos_profile.history == HistoryPolicy.KEEP_ALL
            if n == 1:
                self.errors[topic] = rcl_message(exc)
                self.fresh = True
                self._node.get_logger().warning(
                    f'publishing {topic} failed ({self.errors[topic]}): a reader does not take '
                    'its messages; ' + (f'going on with KEEP_LAST {FALLBACK_DEPTH}' if replace
                                        else 'counted in /diagnostics') + ', the node keeps '
                    'running')
            if not replace:
                return False
            return self._replace(pub, msg)

    def _replace(self, pub, msg) -> bool:
        """Swap ``pub`` (KEEP_ALL, failing) for a KEEP_LAST publisher; publish ``msg`` there."""
        node = self._node
        readers = pub.get_subscription_count()
        new = node.create_publisher(pub.msg_type, pub.topic_name, fallback_qos(pub.qos_profile))
        end = time.monotonic() + FALLBACK_MATCH_TIMEOUT
        while new.get_subscription_count() < readers and time.monotonic() < end:
            time.sleep(0.001)
        for old, rep in list(self._replacement.items()):
            if rep is pub:
                self._replacement[old] = new
        self._replacement[pub] = new
        self.replaced.add(pub.topic_name)
        node.destroy_publisher(pub)
        try:
            new.publish(msg)
            return True
        except RCLError:
            if not node.context.ok():
                raise
            self.failures[new.topic_name] += 1
            return False

    def publisher(self, pub):
        """Return the publisher that now stands for ``pub`` (itself unless replaced)."""
        return self._replacement.get(pub, pub)

    @property
    def total(self) -> int:
        """Return the failed publications over all topics."""
        return sum(self.failures.values())

    def conditions(self) -> list:
        """Return one ``(WARN, message)`` per failing topic; the message names the topic."""
        return [(_WARN, f'publishing {topic} failed ({self.errors[topic]}): a reader does not '
                        'take its messages; ' + (
                            f'now KEEP_LAST {FALLBACK_DEPTH}, lossless only for the readers '
                            'that keep up' if topic in self.replaced else 'messages lost')
                 + '; the node keeps running')
                for topic in sorted(self.failures)]

    def values(self) -> list:
        """Return ``(key, value)`` pairs: the total and the count of each failing topic."""
        return [('publish_failures', str(self.total))] + [
            (f'publish_failures {topic}', str(n)) for topic, n in sorted(self.failures.items())]

    def reported(self) -> None:
        """Note that the current failures were published."""
        self.fresh = False

    def report(self, diag_pub, name: str, now_ns: int, period_ns: int) -> None:
        """
        Publish a ``name`` status: at once on a new failing topic, then once per period.

        For nodes without diagnostics of their own (lean_steer_node, bag_player); nothing is
        published while no publication has failed.

        :param now_ns: the node's time now [ns]
        :param period_ns: least time between two reports of the same failures [ns]
        """
        if not self.failures:
            return
        if not self.fresh and self._last_report_ns is not None \
                and now_ns - self._last_report_ns < period_ns:
            return
        st = DiagnosticStatus(name=name, hardware_id='moto_sim_node')
        conditions = self.conditions()
        st.level = max((lv for lv, _ in conditions), default=_OK)
        st.message = '; '.join(m for _, m in conditions)
        st.values = [KeyValue(key=k, value=v) for k, v in self.values()]
        msg = DiagnosticArray(status=[st])
        sec, nanosec = divmod(int(now_ns), 1_000_000_000)
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        self._last_report_ns = now_ns
        self.reported()
        self.publish(diag_pub, msg)
