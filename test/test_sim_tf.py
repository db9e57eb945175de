"""
sim_node's tf, tf_static and robot_description, received over real DDS.

One realtime run of the pocket bike, leaning (roll0 > 0: right side down) and rolling, with a
probe node in its own context (test/conftest.py gives the run its own domain). The latched
topics are subscribed only after the node has been publishing for a while, as a late viewer
would. Checked: the tree odom -> base_footprint -> base_link (-> imu_link static, joint links),
each transform against the ground truth of the same stamp (REP 103 roll sign), the joint links
against /joint_states through the URDF, the URDF is the shipped file, and the type hash of
TFMessage is Jazzy's.
"""

from collections import defaultdict
import math
from pathlib import Path
import sys
import threading
import time

from moto_dynamics.params import load_params
from moto_sim_node.msgs.robot_model import joint_transforms, RobotGeometry
from moto_sim_node.msgs.tf_publisher import ROBOT_DESCRIPTION_QOS, TF_QOS, TF_STATIC_QOS
from moto_sim_node.sim_node import SimNode
from nav_msgs.msg import Odometry
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / 'tools'))
from build_tf2_msgs import JAZZY_TFMESSAGE_RIHS01  # noqa: E402,I100

NS = 1_000_000_000
ANY = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def _ns(stamp):
    return stamp.sec * NS + stamp.nanosec


class _Probe(Node):
    def __init__(self, context):
        super().__init__('tf_probe', context=context)
        self.lock = threading.Lock()
        self.msgs = defaultdict(list)
        for topic, typ, qos in (('tf', TFMessage, TF_QOS),
                                ('ground_truth/state', JointState, ANY),
                                ('ground_truth/odom', Odometry, ANY),
                                ('joint_states', JointState, ANY)):
            self.sub(topic, typ, qos)

    def sub(self, topic, typ, qos):
        self.create_subscription(typ, topic, lambda m, t=topic: self._cb(t, m), qos)

    def _cb(self, topic, msg):
        with self.lock:
            self.msgs[topic].append(msg)

    def get(self, topic):
        with self.lock:
            return list(self.msgs[topic])


def _wait(pred, timeout, what):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return
        time.sleep(0.01)
    raise AssertionError(f'timed out waiting for {what}')


def _by_stamp(msgs):
    return {_ns(m.header.stamp): m for m in msgs}


def _quat(t):
    r = t.transform.rotation
    return np.array([r.x, r.y, r.z, r.w])


def _same_rotation(q1, q2, atol=1e-9):
    assert min(np.abs(q1 - q2).max(), np.abs(q1 + q2).max()) < atol, (q1, q2)


def test_tf_tf_static_and_robot_description_from_sim_node():
    """The TF tree and the robot model of a leaning, rolling pocket bike, as a viewer sees it."""
    roll0 = 0.1
    ctx = Context()
    rclpy.init(context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    node = probe = thread = None
    try:
        node = SimNode(context=ctx, parameter_overrides=[
            Parameter('params_file', value='pocket_bike'), Parameter('roll0', value=roll0),
            Parameter('v0', value=3.0), Parameter('command_timeout', value=100.0)])
        probe = _Probe(ctx)
        executor.add_node(node)
        executor.add_node(probe)
        thread = threading.Thread(target=executor.spin, daemon=True)
        thread.start()
        _wait(lambda: len(probe.get('tf')) >= 30, 60.0, '30 tf messages')
        # late joiners of the latched topics
        probe.sub('tf_static', TFMessage, TF_STATIC_QOS)
        probe.sub('robot_description', String, ROBOT_DESCRIPTION_QOS)
        _wait(lambda: probe.get('tf_static') and probe.get('robot_description'), 10.0,
              'the latched tf_static and robot_description')
        info = node.get_publishers_info_by_topic('/tf')
        time.sleep(0.2)
    finally:
        executor.shutdown(timeout_sec=5.0)
        if thread is not None:
            thread.join(5.0)
        for n in (probe, node):
            if n is not None:
                n.destroy_node()
        rclpy.try_shutdown(context=ctx)

    assert [str(i.topic_type_hash) for i in info] == [JAZZY_TFMESSAGE_RIHS01]
    p = load_params('pocket_bike')
    (static,) = probe.get('tf_static')
    (imu,) = static.transforms
    assert (imu.header.frame_id, imu.child_frame_id) == ('base_link', 'imu_link')
    tr = imu.transform.translation
    assert (tr.x, tr.y, tr.z) == pytest.approx((p.imu_x, 0.0, p.imu_z))
    (desc,) = probe.get('robot_description')
    assert desc.data == (REPO / 'urdf' / 'pocket_bike.urdf').read_text()

    truth = _by_stamp(probe.get('ground_truth/state'))
    gt_odom = _by_stamp(probe.get('ground_truth/odom'))
    joints = _by_stamp(probe.get('joint_states'))
    geometry = RobotGeometry.from_params(p, 'pocket_bike')
    checked = 0
    rolls = []
    for msg in probe.get('tf'):
        tfs = {(t.header.frame_id, t.child_frame_id): t for t in msg.transforms}
        assert set(tfs) == {('odom', 'base_footprint'), ('base_footprint', 'base_link'),
                            ('base_link', 'steering_link'),
                            ('steering_link', 'front_wheel_link'),
                            ('base_link', 'rear_wheel_link')}
        stamp = {_ns(t.header.stamp) for t in msg.transforms}
        assert len(stamp) == 1
        stamp = stamp.pop()
        if stamp not in truth or stamp not in gt_odom or stamp not in joints:
            continue
        d = dict(zip(truth[stamp].name, truth[stamp].position))
        odom = tfs[('odom', 'base_footprint')]
        pos = gt_odom[stamp].pose.pose.position
        t = odom.transform.translation
        assert (t.x, t.y, t.z) == pytest.approx((pos.x, pos.y, 0.0), abs=1e-12)
        assert (t.x, t.y) == pytest.approx((d['x [m]'], d['y [m]']), abs=1e-9)
        yaw = d['yaw [rad]']
        _same_rotation(_quat(odom), np.array([0, 0, math.sin(yaw / 2), math.cos(yaw / 2)]))
        base = tfs[('base_footprint', 'base_link')]
        t = base.transform.translation
        assert (t.x, t.y, t.z) == (0.0, 0.0, 0.0)
        roll = d['roll [rad]']       # REP 103: positive right side down, about x forward
        _same_rotation(_quat(base), np.array([math.sin(roll / 2), 0, 0, math.cos(roll / 2)]))
        rolls.append(roll)
        # joint links: the URDF's kinematics at this sample's /joint_states
        js = joints[stamp]
        for parent, child, xyz, q in joint_transforms(geometry, dict(zip(js.name,
                                                                         js.position))):
            t = tfs[(parent, child)]
            tr = t.transform.translation
            assert (tr.x, tr.y, tr.z) == pytest.approx(xyz, abs=1e-12)
            _same_rotation(_quat(t), np.asarray(q))
        checked += 1
    assert checked >= 20
    assert rolls[0] == pytest.approx(roll0, abs=0.05)     # leaning right: roll > 0
    assert all(r > 0.0 for r in rolls[:10])


def test_without_tf2_msgs_the_sim_warns_and_keeps_running(monkeypatch):
    """A venv without tf2_msgs: no tf publishers, the description and the samples still go."""
    from moto_sim_node.msgs import tf_publisher
    monkeypatch.setattr(tf_publisher, 'TFMessage', None)
    ctx = Context()
    rclpy.init(context=ctx)
    node = None
    try:
        node = SimNode(context=ctx)
        node._publish_sample()
        topics = {name for name, _ in node.get_topic_names_and_types()}
        assert '/robot_description' in topics and '/odom' in topics
        assert '/tf' not in topics and '/tf_static' not in topics
        # the default bike's robot model
        assert node._tf.description.data == (REPO / 'urdf' / 'pocket_bike.urdf').read_text()
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
