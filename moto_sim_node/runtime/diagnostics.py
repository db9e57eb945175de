"""
ROS glue of :mod:`~.deadlines`: a node's monitor from its parameters, its status.

Both ``sim_node`` and ``controller_node`` declare ``deadline_budget`` and
``deadline_behind_limit`` (ranges in :mod:`moto_sim_node.runtime.parameters`) and publish a
``<node>: deadline`` status beside their others on ``/diagnostics``: level (OK, WARN past the
budget in the period, ERROR while behind by more than the limit), message, and the period's and
the run's median, p99, max and overruns [ms] (the run's figures are what ``bag_report`` puts in
``summary.json``). :func:`log_deadline` also logs the condition when it rises to ERROR.
"""

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from .deadlines import DeadlineConfig, DeadlineMonitor, ERROR

__all__ = ['deadline_monitor', 'deadline_status', 'log_deadline']

_LEVELS = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR)


def deadline_monitor(node, enforce: bool = True) -> DeadlineMonitor:
    """
    Return a monitor built from ``node``'s ``deadline_budget`` and ``deadline_behind_limit``.

    :param enforce: False: measure only, the status stays OK (a lockstep sim)
    """
    return DeadlineMonitor(DeadlineConfig(
        budget=float(node.get_parameter('deadline_budget').value),
        behind_limit=float(node.get_parameter('deadline_behind_limit').value),
        enforce=enforce))


def deadline_status(name: str, monitor: DeadlineMonitor) -> DiagnosticStatus:
    """Return the ``DiagnosticStatus`` called ``name`` of ``monitor``'s current period."""
    level, message = monitor.condition()
    st = DiagnosticStatus()
    st.name = name
    st.hardware_id = 'moto'
    st.level = _LEVELS[level]
    st.message = message
    st.values = [KeyValue(key=k, value=v) for k, v in monitor.values()]
    return st


def log_deadline(node, name: str, monitor: DeadlineMonitor) -> None:
    """Log ``name``'s condition once it rose to ERROR since the last publication (throttled)."""
    if monitor.level == ERROR and monitor.fresh:
        node.get_logger().error(f'{name}: {monitor.condition()[1]}', throttle_duration_sec=5.0)
