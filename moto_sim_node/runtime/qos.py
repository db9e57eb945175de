"""
QoS profiles of the simulator, the controller and the recorder, by role (REP 2003).

Two kinds of run need different things (docs/interface.md, "QoS, by role"; docs/qos.md has the
table of every topic per mode):

- **Lossless** (``sim_node mode: lockstep``, ``controller_node sync: exact``): every sample
  and every command must arrive, or the loop is neither lossless nor repeatable. Publishers
  and subscriptions are reliable with history KEEP_ALL. Measured on these machines with
  rclpy: KEEP_LAST with depth 1000 lost 85 % of a 60k msg/s burst, KEEP_ALL held 8000 msg/s
  with nothing lost. The price: a KEEP_ALL reader that stops taking fills the writer's
  history, and after about 10 000 messages ``publish()`` raises ``RCLError: cannot publish
  data``. Every publish path goes through :class:`~.publish_guard.PublishGuard`,
  which counts the failure and reports it in ``/diagnostics``; the node keeps running.
- **Realtime and hardware** (``sim_node mode: realtime``, ``controller_node sync: latest``):
  only the newest sample or command matters, and no reader, however slow, dead or
  incompatible, may hold a publisher up. Publishers are reliable KEEP_LAST (a reliable writer
  serves reliable and best-effort readers alike; a KEEP_LAST writer overwrites what a stalled
  reader has not acknowledged instead of blocking). Sensor subscriptions are best effort, so
  they match best-effort drivers (rclcpp's ``SensorDataQoS``) as well as reliable ones; the
  sim's command subscription is best effort, depth :data:`COMMAND_DRAIN_DEPTH`, and the sim
  drains it at each take, applying the newest command whose stamp is neither late nor in the
  future (with depth 1 a flood of bad commands overwrote the good one before it was taken:
  3 of 4 were lost at 1 kHz).

=============================  ===========  =========  =====  ===============  =============
profile                        reliability  history    depth  durability       used for
=============================  ===========  =========  =====  ===============  =============
``SENSOR_QOS``                 reliable     KEEP_ALL   --     volatile         lossless
``COMMAND_QOS``                reliable     KEEP_ALL   --     volatile         lossless
``CLOCK_QOS``                  reliable     KEEP_ALL   --     volatile         lossless
``GROUND_TRUTH_QOS``           reliable     KEEP_ALL   --     volatile         lossless
``STREAM_REALTIME_QOS``        reliable     KEEP_LAST  100    volatile         realtime pub.
``SENSOR_BEST_EFFORT_QOS``     best effort  KEEP_LAST  10     volatile         realtime sub.
``COMMAND_REALTIME_QOS``       reliable     KEEP_LAST  10     volatile         realtime pub.
``COMMAND_NEWEST_QOS``         best effort  KEEP_LAST  100    volatile         realtime sub.
``DIAGNOSTICS_QOS``            reliable     KEEP_LAST  100    volatile         both
``LATCHED_QOS``                reliable     KEEP_LAST  1      transient local  both
=============================  ===========  =========  =====  ===============  =============

The functions :func:`sensor_publisher`, :func:`sensor_subscription`,
:func:`command_publisher`, :func:`command_subscription` and :func:`stream_publisher` pick the
profile of a role for a run (``lossless`` True in lockstep / sync exact).
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ['SENSOR_QOS', 'COMMAND_QOS', 'CLOCK_QOS', 'GROUND_TRUTH_QOS', 'DIAGNOSTICS_QOS',
           'LATCHED_QOS', 'DIAGNOSTICS_DEPTH', 'STREAM_REALTIME_QOS', 'SENSOR_BEST_EFFORT_QOS',
           'COMMAND_REALTIME_QOS', 'COMMAND_NEWEST_QOS', 'STREAM_DEPTH', 'SENSOR_DEPTH',
           'COMMAND_DEPTH', 'COMMAND_DRAIN_DEPTH', 'sensor_publisher', 'sensor_subscription',
           'command_publisher',
           'command_subscription', 'stream_publisher']

#: Depth of the diagnostics history [messages].
DIAGNOSTICS_DEPTH = 100
#: Depth of a realtime publisher of samples (1 s at 100 Hz: a recorder may lag that much
#: without a loss) [messages].
STREAM_DEPTH = 100
#: Depth of a best-effort sensor subscription (rclcpp's SensorDataQoS has 5) [messages].
SENSOR_DEPTH = 10
#: Depth of a realtime command publisher [messages].
COMMAND_DEPTH = 10
#: Depth of the realtime sim's command subscription, drained at each take (1 s of a 100 Hz
#: controller; 0.1 s of a 1 kHz flood) [messages].
COMMAND_DRAIN_DEPTH = 100


def _keep_all() -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def _keep_last(depth: int, reliability=ReliabilityPolicy.RELIABLE) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                      durability=DurabilityPolicy.VOLATILE)


#: Sensor topics (plant -> controller), lossless runs.
SENSOR_QOS = _keep_all()
#: ``moto/command`` (controller -> plant), lossless runs.
COMMAND_QOS = _keep_all()
#: ``/clock``, one message per sample, lossless runs.
CLOCK_QOS = _keep_all()
#: Ground-truth and controller-output topics, lossless runs.
GROUND_TRUTH_QOS = _keep_all()
#: Any sample stream published in realtime / hardware runs.
STREAM_REALTIME_QOS = _keep_last(STREAM_DEPTH)
#: Sensor subscriptions in realtime / hardware runs: match reliable and best-effort drivers.
SENSOR_BEST_EFFORT_QOS = _keep_last(SENSOR_DEPTH, ReliabilityPolicy.BEST_EFFORT)
#: ``moto/command`` published in realtime / hardware runs.
COMMAND_REALTIME_QOS = _keep_last(COMMAND_DEPTH)
#: ``moto/command`` subscribed by a realtime plant: any publisher matches; drained at each
#: take, the newest command that is not late is applied (sim_node).
COMMAND_NEWEST_QOS = _keep_last(COMMAND_DRAIN_DEPTH, ReliabilityPolicy.BEST_EFFORT)
#: ``diagnostics``.
DIAGNOSTICS_QOS = _keep_last(DIAGNOSTICS_DEPTH)
#: Latched topics such as ``moto/reference_path``.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def sensor_publisher(lossless: bool) -> QoSProfile:
    """Return the QoS of a sensor publisher (``lossless``: lockstep)."""
    return SENSOR_QOS if lossless else STREAM_REALTIME_QOS


def sensor_subscription(lossless: bool) -> QoSProfile:
    """Return the QoS of a sensor subscription (``lossless``: sync exact)."""
    return SENSOR_QOS if lossless else SENSOR_BEST_EFFORT_QOS


def command_publisher(lossless: bool) -> QoSProfile:
    """Return the QoS of the command publisher (``lossless``: sync exact)."""
    return COMMAND_QOS if lossless else COMMAND_REALTIME_QOS


def command_subscription(lossless: bool) -> QoSProfile:
    """Return the QoS of the plant's command subscription (``lossless``: lockstep)."""
    return COMMAND_QOS if lossless else COMMAND_NEWEST_QOS


def stream_publisher(lossless: bool) -> QoSProfile:
    """Return the QoS of ``/clock``, ground truth and controller outputs."""
    return GROUND_TRUTH_QOS if lossless else STREAM_REALTIME_QOS
