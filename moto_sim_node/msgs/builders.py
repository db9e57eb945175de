"""
Message builders the nodes share: vectors, quaternions and nav_msgs/Odometry from the cores.

``sim_node`` and ``driver_emulator`` fill their messages through these, so the simulator and
the emulated drivers publish the same fields the same way (the contract's frames,
:mod:`~moto_sim_node.msgs.contract`).
"""

from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry

from .contract import FRAME_ODOM

__all__ = ['fill_odometry', 'new_odometry', 'set_quat', 'set_vec']


def set_quat(q, xyzw) -> None:
    """Copy a quaternion (x, y, z, w) into a geometry_msgs/Quaternion."""
    q.x, q.y, q.z, q.w = (float(c) for c in xyzw)


def set_vec(v, xyz) -> None:
    """Copy a 3-vector into a geometry_msgs/Vector3."""
    v.x, v.y, v.z = (float(c) for c in xyz)


def new_odometry(child_frame: str) -> Odometry:
    """Return an Odometry message from ``odom`` to ``child_frame``."""
    msg = Odometry()
    msg.header.frame_id = FRAME_ODOM
    msg.child_frame_id = child_frame
    return msg


def fill_odometry(msg: Odometry, o, stamp: Time) -> None:
    """Copy an OdomSample and its stamp into ``msg``."""
    msg.header.stamp = stamp
    pose = msg.pose.pose
    pose.position.x = float(o.x)
    pose.position.y = float(o.y)
    set_quat(pose.orientation, o.orientation)
    msg.pose.covariance = o.pose_covariance
    twist = msg.twist.twist
    twist.linear.x = float(o.v_x)
    twist.linear.y = float(o.v_y)
    twist.angular.x = float(o.roll_rate)
    twist.angular.z = float(o.yaw_rate)
    msg.twist.covariance = o.twist_covariance
