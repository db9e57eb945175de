"""
rosbag2 metadata of the bag tools: the Jazzy version, topic names, QoS profiles and times.

Plain Python on rosbags and mcap, no rclpy. Time is integer nanoseconds.
"""

from rosbags.interfaces import Qos, QosTime

__all__ = ['INT64_MAX', 'JAZZY_METADATA_VERSION', 'normalise_topic', 'qos_list', 'qos_time']


#: rosbag2 metadata version written by Jazzy (rosbag2 0.26).
JAZZY_METADATA_VERSION = 9
#: Largest rosbag2 time (int64) [ns].
INT64_MAX = 2 ** 63 - 1


def normalise_topic(name, namespace='/', node_name=''):
    """
    Return ``name`` stripped and made absolute, resolved in ``namespace`` as ROS resolves it.

    A relative name (``odom``) is put in ``namespace`` (``/bike1/odom``), a private one
    (``~/state``) under ``namespace/node_name``; an absolute one (``/clock``) is kept.

    :param name: topic name
    :param namespace: the namespace relative names resolve in (a node's namespace)
    :param node_name: the node's name, for private names
    """
    name = name.strip()
    if name.startswith('/'):
        return name
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    if name.startswith('~'):
        if not node_name:
            raise ValueError(f'{name}: a private name needs a node name')
        return f'{ns}/{node_name}{name[1:]}'
    return f'{ns}/{name}'


def qos_time(nanoseconds):
    """
    Return a rosbags ``QosTime`` for a duration, INT64_MAX meaning infinite.

    :param nanoseconds: duration [ns]
    """
    nanoseconds = min(int(nanoseconds), INT64_MAX)
    return QosTime(nanoseconds // 1_000_000_000, nanoseconds % 1_000_000_000)


def qos_list(conn):
    """
    Return the offered QoS profiles of a reader connection (empty when not recorded).

    :param conn: rosbags connection
    """
    ext = conn.ext
    profiles = getattr(ext, 'offered_qos_profiles', []) or []
    return [q for q in profiles if isinstance(q, Qos)]
