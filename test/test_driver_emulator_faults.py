"""
driver_emulator's fault injection and push-off, in the real process over DDS.

One emulator process (pocket bike, ``push_off_speed`` 4 m/s, odometry and ground truth at
100 Hz, no random drops) with a ``faults`` schedule, in a process group of its own, and a
probe node in the test that answers each ``ground_truth/state`` sample with a constant
command (steer rate 0.3 rad/s, the rear wheel at the push-off speed). Its first command
releases the stand. Times are plant time since the release, found from the stamps: the
first ground-truth sample that moves (the bike stood still, v = 0, on its stand before). The
schedule:

- ``stuck steering`` [0, 0.4) s: the joint_states steering position stays put (the bike,
  pushed off upright, stays upright) while the steer rate 0.3 rad/s is commanded, and it
  moves as soon as the fault ends (then, steered open loop, the bike falls: logged once);
- ``freeze imu`` [0.5, 0.8) s: identical payloads (orientation, angular velocity, linear
  acceleration), the last one before the fault, with advancing stamps; new ones after it;
- ``dropout odom`` [0.9, 1.4) s: no odometry in the window, the IMU keeps coming.

No balancing loop is needed (none could be trusted on a loaded machine): only the stuck
steering needs the bike up, and it is up there. Also: a bad schedule is refused in one line
(exit 1), and the log names the release, each fault's start and end, and the fall.
"""

from diagnostic_msgs.msg import DiagnosticArray
from helpers.ros import param_args, RosNode, run_tool, start_tool, stop_group, wait_for
from moto_dynamics.params import load_params
from nav_msgs.msg import Odometry
import pytest
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState

pytestmark = [pytest.mark.timeout(180), pytest.mark.realtime]

TIMEOUT = 60.0
PUSH = 4.0                          # push-off speed [m/s]
END = 1.6                           # plant time since the release to record until [s]
STUCK = (0.0, 0.4)                  # stuck steering [s since release]
FREEZE = (0.5, 0.8)                 # freeze imu
DROPOUT = (0.9, 1.4)                # dropout odom
STEER_RATE = 0.3                    # the probe's steer-rate command [rad/s]
EDGE = 0.02                         # the release is known to one ground-truth period (10 ms)
SCHEDULE = (f'[{{kind: freeze, topic: imu, at: {FREEZE[0]}, duration: {FREEZE[1] - FREEZE[0]}}}, '
            f'{{kind: dropout, topic: odom, at: {DROPOUT[0]}, '
            f'duration: {DROPOUT[1] - DROPOUT[0]}}}, '
            f'{{kind: stuck, actuator: steering, at: {STUCK[0]}, '
            f'duration: {STUCK[1] - STUCK[0]}}}]')
_NS = 1_000_000_000


def _ns(stamp) -> int:
    return stamp.sec * _NS + stamp.nanosec


class _Probe:
    """Record the sensor topics; answer each ground-truth sample once ``go`` is set."""

    def __init__(self):
        self.ros = RosNode('fault_probe')
        node = self.ros.node
        deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=500,
                          reliability=ReliabilityPolicy.BEST_EFFORT)
        reliable = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=500,
                              reliability=ReliabilityPolicy.RELIABLE)
        self.imu, self.odom, self.joints, self.truth, self.commands = [], [], [], [], []
        self.diags = []
        self.names = None
        self.go = False
        self.omega = PUSH / load_params('pocket_bike').r
        node.create_subscription(Imu, '/imu/data', self._on_imu, deep)
        node.create_subscription(Odometry, '/odom',
                                 lambda m: self.odom.append(_ns(m.header.stamp)), deep)
        node.create_subscription(JointState, '/joint_states', self._on_joints, deep)
        node.create_subscription(JointState, '/ground_truth/state', self._on_truth, reliable)
        node.create_subscription(DiagnosticArray, '/diagnostics', self.diags.append, 100)
        self.pub = node.create_publisher(JointState, '/moto/command', 10)

    def _on_imu(self, m: Imu) -> None:
        o, w, a = m.orientation, m.angular_velocity, m.linear_acceleration
        self.imu.append((_ns(m.header.stamp), (o.x, o.y, o.z, o.w, w.x, w.y, w.z, a.x, a.y, a.z)))

    def _on_joints(self, m: JointState) -> None:
        self.joints.append((_ns(m.header.stamp), m.position[list(m.name).index('steering')]))

    def _on_truth(self, m: JointState) -> None:
        if self.names is None:
            self.names = {n: i for i, n in enumerate(m.name)}
        t = _ns(m.header.stamp)
        self.truth.append((t, m.position[self.names['v_rx [m/s]']],
                           m.position[self.names['fallen [1]']]))
        if not self.go:
            return
        cmd = JointState(name=['steering', 'rear_wheel'], velocity=[STEER_RATE, self.omega])
        cmd.header.stamp = m.header.stamp
        self.pub.publish(cmd)
        self.commands.append((t, STEER_RATE))

    def release_ns(self):
        """Return the stamp at which the bike left its stand (first moving ground truth)."""
        moving = [t for t, v, _ in self.truth if v > 1.0]
        return moving[0] if moving else None


def _window(samples, t0, lo, hi):
    """Return the samples whose stamp lies in [lo, hi) s after ``t0`` (shrunk by EDGE)."""
    return [s for s in samples if lo + EDGE <= (s[0] - t0) / _NS < hi - EDGE]


def test_stuck_steering_frozen_imu_and_odom_dropout_after_a_push_off(tmp_path):
    """Stuck steering, frozen IMU, odometry dropout, in their windows only; a push-off."""
    emu = {'push_off_speed': PUSH, 'odom_rate': 100.0, 'drop_probability': 0.0, 'seed': 3}
    probe = _Probe()
    log = tmp_path / 'emulator.log'
    emulator = start_tool('driver_emulator', '--ros-args', *param_args(emu), '-p',
                          f'faults:="{SCHEDULE}"', log=log, new_session=True)
    try:
        assert wait_for(lambda: probe.imu and probe.odom and probe.joints and probe.truth,
                        TIMEOUT), log.read_text()
        wait_for(lambda: False, 0.3)        # on the stand a while
        probe.go = True
        assert wait_for(lambda: probe.release_ns() is not None and probe.truth
                        and probe.truth[-1][0] - probe.release_ns() > END * _NS,
                        TIMEOUT), (probe.truth[-3:], log.read_text())
        probe.go = False
        wait_for(lambda: False, 0.2)        # the last delayed samples arrive
    finally:
        probe.ros.close()
        stop_group(emulator)
    text = log.read_text()
    t0 = probe.release_ns()
    stand = [v for t, v, _ in probe.truth if t < t0 - 15_000_000]
    assert stand and all(v == 0.0 for v in stand), stand[-5:]     # still on its stand
    moving = [v for t, v, _ in _window(probe.truth, t0, 0.0, 0.3)]
    assert moving and abs(moving[0] - PUSH) < 0.3, moving[:3]     # pushed off at 4 m/s
    # stuck steering: the position stays while 0.3 rad/s is commanded, the bike upright
    assert not any(f for t, _, f in probe.truth if (t - t0) / _NS < STUCK[1] + 0.2), text
    held = [p for _, p in _window(probe.joints, t0, *STUCK)]
    assert len(held) > 0.8 * 50 * (STUCK[1] - STUCK[0] - 2 * EDGE), len(held)
    assert max(held) - min(held) < 1e-4, (min(held), max(held))
    asked = [r for _, r in _window(probe.commands, t0, *STUCK)]
    assert asked and min(asked) == STEER_RATE, asked
    free = [p for _, p in _window(probe.joints, t0, STUCK[1], FREEZE[1])]
    assert free and max(free) - min(free) > 0.05, free       # ~0.3 rad/s x 0.4 s once free

    # freeze imu: the last payload before the fault, again and again, with advancing stamps
    imu = sorted(probe.imu)
    frozen = _window(imu, t0, *FREEZE)
    assert len(frozen) > 0.8 * 200 * (FREEZE[1] - FREEZE[0] - 2 * EDGE), len(frozen)
    assert len({p for _, p in frozen}) == 1, frozen[:3]
    stamps = [t for t, _ in frozen]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    payload = frozen[0][1]
    first = next(t for t, p in imu if p == payload)
    assert (first - t0) / _NS < FREEZE[0]                 # a sample from before the fault
    after = _window(imu, t0, FREEZE[1], FREEZE[1] + 0.2)
    assert after and all(p != payload for _, p in after)
    assert all(a[1] != b[1] for a, b in zip(after, after[1:]))   # new payloads again
    before = _window(imu, t0, STUCK[1], FREEZE[0])
    assert len({p for _, p in before}) == len(before)

    # dropout odom: nothing in the window, the IMU keeps coming; odometry before and after
    odom = [(t,) for t in probe.odom]
    assert not _window(odom, t0, *DROPOUT)
    assert _window(odom, t0, DROPOUT[0] - 0.1, DROPOUT[0])
    assert _window(odom, t0, DROPOUT[1], DROPOUT[1] + 0.1)
    assert len(_window(imu, t0, *DROPOUT)) > 0.8 * 200 * (DROPOUT[1] - DROPOUT[0] - 2 * EDGE)

    # the log: the release, each fault's start and end, the fall (once)
    assert 'the stand releases the bike' in text and 'pushed off at 4 m/s' in text, text
    assert text.count('the bike has fallen') == 1, text
    for label in ('freeze imu', 'dropout odom', 'stuck steering'):
        assert f'fault starts: {label}' in text, text
        assert f'fault ends: {label}' in text, text
    reported = [kv.value for msg in probe.diags for st in msg.status
                if st.name == 'driver_emulator: drivers' for kv in st.values
                if kv.key == 'faults_active']
    assert 'stuck steering' in reported and 'none' in reported, reported


def test_a_bad_fault_schedule_is_refused_in_one_line():
    """An unknown kind: one ``cannot start`` line naming the parameter and the entry; exit 1."""
    res = run_tool('driver_emulator', '--ros-args', '-p',
                   'faults:="[{kind: dropout, topic: odom, at: 1.0}, {kind: jam, at: 2.0}]"')
    lines = [ln for ln in (res.stdout + res.stderr).splitlines() if ln.strip()]
    assert res.returncode == 1, lines
    assert len(lines) == 1 and 'Traceback' not in lines[0], lines
    assert "cannot start: parameter 'faults': entry 2 {kind: jam, at: 2.0}: unknown kind 'jam'" \
        in lines[0], lines
