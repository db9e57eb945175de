"""
Sensor sample sets a controller_node takes: a bike riding east at a known speed and lean.

Sample ``k`` is stamped ``k`` periods of :data:`PERIOD_NS` (100 Hz); the wheel speeds are the
racing bike's (Table 1 set, config/params/table1_racing.yaml).
"""

import math

from builtin_interfaces.msg import Time
from moto_dynamics import frames
from moto_dynamics.params import LagrangianParams
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu, JointState

P = LagrangianParams()       # the Table 1 set (config/params/table1_racing.yaml)
NS = 1_000_000_000
PERIOD_NS = 10_000_000
NAMES = ['steering', 'front_wheel', 'rear_wheel']


def sample_stamp(k: int) -> Time:
    """Return the stamp of sample ``k``."""
    sec, nanosec = divmod(k * PERIOD_NS, NS)
    return Time(sec=sec, nanosec=nanosec)


def sample_set(k, v=6.0, roll=0.03, y=40.0, nan=None):
    """Return (imu, odom, joints) of a bike at ``x = v t`` heading east, leaning ``roll``."""
    stamp = sample_stamp(k)
    imu = Imu()
    imu.header.stamp, imu.header.frame_id = stamp, 'imu_link'
    q = frames.quaternion_from_roll_yaw(roll, 0.0)
    imu.orientation.x, imu.orientation.y, imu.orientation.z, imu.orientation.w = (
        float(c) for c in q)
    imu.linear_acceleration.z = 9.81
    odom = Odometry()
    odom.header.stamp, odom.header.frame_id = stamp, 'odom'
    odom.child_frame_id = 'base_footprint'
    odom.pose.pose.position.x = v * k * PERIOD_NS / NS
    odom.pose.pose.position.y = y
    odom.pose.pose.orientation.w = 1.0
    odom.twist.twist.linear.x = v
    js = JointState()
    js.header.stamp = stamp
    js.name = list(NAMES)
    js.position = [0.0, 0.0, 0.0]
    js.velocity = [0.0, v / P.r, v / P.r]
    if nan == 'imu':
        imu.angular_velocity.x = math.nan
    elif nan == 'odom':
        odom.twist.twist.linear.x = math.nan
    return imu, odom, js
