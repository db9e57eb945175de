"""
sim_node on real DDS: rates, frames, REP 145 gravity, signs, lockstep repeatability, bad input.

Each test runs the node and a probe node (subscribes to every output, answers commands) in its
own ``rclpy.context.Context`` with ``parameter_overrides`` (CONVENTIONS.md item 14), spun by an
executor thread; one test starts the node as a subprocess. test/conftest.py puts every run on
its own DDS domain.
"""

from contextlib import contextmanager
import math
import os
from pathlib import Path
import subprocess
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticStatus
from helpers.ros import wait_until
from helpers.sim import NAMES, NS, Probe, SENSORS, stamp_ns as _ns
from moto_dynamics.params import LagrangianParams
from moto_dynamics.units import G_STANDARD
from moto_sim_node.errors import StartupError
from moto_sim_node.sim_node import SimNode
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_srvs.srv import SetBool, Trigger

REPO = Path(__file__).resolve().parent.parent
P = LagrangianParams()       # the Table 1 set (same as config/params/table1_racing.yaml)
#: these tests run P, the racing bike; sim_node's default is the pocket bike
RACING = {'params_file': 'table1_racing'}
STREAMS = SENSORS + ('/ground_truth/odom', '/ground_truth/state')


@contextmanager
def running(overrides, respond=None):
    """Run sim_node and a probe in a fresh context; yield ``(node, probe)``."""
    ctx = Context()
    rclpy.init(context=ctx)
    node = probe = thread = None
    executor = SingleThreadedExecutor(context=ctx)
    try:
        node = SimNode(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in {**RACING, **overrides}.items()])
        probe = Probe(ctx, respond, node.sim.period_ns)
        executor.add_node(node)
        executor.add_node(probe)
        thread = threading.Thread(target=executor.spin, daemon=True)
        thread.start()
        yield node, probe
    finally:
        if probe is not None:
            probe.respond = None
        executor.shutdown(timeout_sec=5.0)
        if thread is not None:
            thread.join(5.0)
        for n in (probe, node):
            if n is not None:
                n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def call(probe, srv_type, name, request, timeout=5.0):
    """Call a service from the probe and return the response."""
    client = probe.create_client(srv_type, name)
    assert client.wait_for_service(timeout_sec=timeout), name
    future = client.call_async(request)
    wait_until(future.done, timeout, f'service {name}')
    return future.result()


def _truth(msg):
    return dict(zip(msg.name, msg.position))


def test_realtime_rates_frames_and_rep145_gravity():
    """100 Hz streams, 10 ms stamps, frames and names; upright at rest reads +g on imu z."""
    with running({'v0': 0.0, 'seed': 3}) as (node, probe):
        wait_until(lambda: probe.count('/imu/data') >= 5, what='first samples')
        k0, w0 = node.sim.k, time.monotonic()
        time.sleep(2.0)
        k1, w1 = node.sim.k, time.monotonic()
        # the probe shares this process's GIL: let it drain, then count by stamp
        wait_until(lambda: all(probe.count(t) and _ns(probe.get(t)[-1].header.stamp)
                               >= k1 * 10_000_000 for t in STREAMS), what='the probe')
        rates = {t: sum(k0 * 10_000_000 < _ns(m.header.stamp) <= k1 * 10_000_000
                        for m in probe.get(t)) / (w1 - w0) for t in STREAMS}
        rates['/clock'] = sum(k0 * 10_000_000 < _ns(m.clock) <= k1 * 10_000_000
                              for m in probe.get('/clock')) / (w1 - w0)
        imu = probe.get('/imu/data')
        odom = probe.get('/odom')
        joints = probe.get('/joint_states')
        gt = probe.get('/ground_truth/odom')
        gts = probe.get('/ground_truth/state')
        clock = probe.get('/clock')
    published = (k1 - k0) / (w1 - w0)
    print(f'published {published:.1f} samples/s; received [msg/s]:',
          {t: round(r, 1) for t, r in rates.items()})
    assert abs(published - 100.0) < 5.0, published
    for t, rate in rates.items():
        assert rate == pytest.approx(published, rel=1e-9), t    # every sample, on every topic
    stamps = [_ns(m.header.stamp) for m in imu]
    assert all(b - a == 10_000_000 for a, b in zip(stamps, stamps[1:]))
    ticks = [_ns(c.clock) for c in clock]
    start = max(ticks[0], stamps[0])     # the topics may have matched at different samples
    common = [t for t in ticks if t >= start]
    assert common[:100] == [t for t in stamps if t >= start][:100] and len(common) >= 100
    assert {m.header.frame_id for m in imu} == {'imu_link'}
    assert {(m.header.frame_id, m.child_frame_id) for m in odom} == {('odom', 'base_footprint')}
    assert {(m.header.frame_id, m.child_frame_id) for m in gt} == {('odom', 'base_link')}
    assert all(list(m.name) == NAMES and len(m.position) == len(m.velocity) == 3
               for m in joints)
    names = list(gts[0].name)
    assert all(n.endswith(']') and ' [' in n for n in names)
    for n in ('x [m]', 'roll [rad]', 'slip_ratio_rear [1]', 'slip_angle_front [rad]',
              'normal_load_front [N]', 'tyre_force_rear_y [N]', 'sigma [1]', 'fallen [1]'):
        assert n in names
    assert len(gts[0].position) == len(names)
    # REP 145: specific force +g up at rest upright, within the 0.005 m/s^2 noise
    az = [m.linear_acceleration.z for m in imu]
    mean_az = sum(az) / len(az)
    assert abs(mean_az - G_STANDARD) < 4 * 0.005 / math.sqrt(len(az)) + 1e-6, mean_az
    assert all(abs(m.linear_acceleration.x) < 0.03 for m in imu)
    assert all(abs(m.orientation.w - 1.0) < 1e-3 for m in imu)
    assert imu[0].linear_acceleration_covariance[0] == pytest.approx(0.005 ** 2)
    assert imu[0].orientation_covariance[0] == pytest.approx(math.radians(0.3) ** 2)
    assert odom[0].twist.covariance[0] == pytest.approx(0.02 ** 2)
    assert all(m.pose.pose.orientation.x == 0.0 for m in odom)    # yaw only


def test_realtime_rate_factor_scales_the_wall_rate():
    """Rate factor 3 at 50 Hz: 150 samples per wall second, 20 ms stamps, none lost."""
    with running({'rate_hz': 50.0, 'rate_factor': 3.0, 'v0': 2.0}) as (node, probe):
        wait_until(lambda: probe.count('/odom') >= 5, what='first samples')
        k0, w0 = node.sim.k, time.monotonic()
        time.sleep(1.5)
        k1, w1 = node.sim.k, time.monotonic()
        # the probe shares this process's GIL: let it drain before counting
        wait_until(lambda: _ns(probe.get('/odom')[-1].header.stamp) >= k1 * 20_000_000, 10.0,
                   'the probe to catch up')
        odom = probe.get('/odom')
    rate = (k1 - k0) / (w1 - w0)
    print(f'rate factor 3, 50 Hz: {rate:.1f} samples per wall second')
    # paced, never faster than asked; the lower bound is loose because a loaded 2-core CI
    # machine can lag (measured 133-150 here), and timing is the benchmarks' job
    assert 0.6 * 150.0 < rate < 1.05 * 150.0, rate
    stamps = [_ns(m.header.stamp) for m in odom]
    assert all(b - a == 20_000_000 for a, b in zip(stamps, stamps[1:]))   # none lost


def _left_pulse(k, probe):
    """Straight at 5 m/s, a positive (left) steer-rate pulse for samples 10..19."""
    omega = 5.0 / P.r
    return [1.0 if 10 <= k < 20 else 0.0, omega, omega]


def test_left_steer_signs_on_odom_and_joint_states():
    """A left steer (> 0 on /joint_states) gives a counter-clockwise yaw rate (> 0) on /odom."""
    with running({'mode': 'lockstep', 'v0': 5.0, 'noise_velocity': 0.0, 'noise_yaw': 0.0,
                  'noise_roll': 0.0, 'noise_acceleration': 0.0},
                 respond=_left_pulse) as (node, probe):
        topics = ('/joint_states', '/odom', '/imu/data', '/ground_truth/state')
        wait_until(lambda: all(probe.count(t) >= 60 for t in topics),
                   what='60 samples of each topic')
        joints = probe.get('/joint_states')[:60]
        odom = probe.get('/odom')[:60]
        imu = probe.get('/imu/data')[:60]
        gts = probe.get('/ground_truth/state')[:60]
    for k in range(30, 60):
        steer, yaw_rate = joints[k].position[0], odom[k].twist.twist.angular.z
        assert steer > 0.05 and yaw_rate > 0.1, (k, steer, yaw_rate)
        assert imu[k].angular_velocity.z > 0.0
        d = _truth(gts[k])
        assert d['steer [rad]'] > 0.05 and d['yaw_rate [rad/s]'] > 0.1
        # kinematic steering: yaw rate = v tan(steer) cos(xi) / (l cos(roll)), ROS signs
        expect = (d['v_rx [m/s]'] * math.tan(d['steer [rad]']) * math.cos(P.xi)
                  / (P.l * math.cos(d['roll [rad]'])))
        assert yaw_rate == pytest.approx(expect, rel=1e-9)
    assert odom[59].pose.pose.position.y > 0.0        # turned left: north of the start line
    # steering left throws the riderless bike to the right (roll > 0): counter-steering
    assert _truth(gts[59])['roll [rad]'] > 0.0


def _canonical(value):
    """
    Return the exact content of a message as nested tuples (floats as hex: -0.0 != 0.0).

    Serialized bytes are no good for this: Fast CDR leaves the alignment padding after strings
    uninitialised, so the same message serializes to different bytes from run to run.
    """
    if hasattr(value, 'get_fields_and_field_types'):
        return tuple((f, _canonical(getattr(value, f)))
                     for f in value.get_fields_and_field_types())
    if isinstance(value, float):
        return value.hex()
    if isinstance(value, (str, int, bytes)):
        return value
    return tuple(_canonical(v) for v in (value.tolist() if hasattr(value, 'tolist') else value))


def _scripted(k, probe):
    omega = 6.0 / P.r
    return [0.4 * math.sin(0.2 * k), omega, omega * (1.0 + 0.05 * math.sin(0.1 * k))]


def _lockstep_run(seed, n=250):
    topics = ('/imu/data', '/odom', '/joint_states', '/ground_truth/state', '/clock')
    with running({'mode': 'lockstep', 'v0': 6.0, 'seed': seed, 'roll0': 0.01},
                 respond=_scripted) as (node, probe):
        w0 = time.monotonic()
        wait_until(lambda: all(probe.count(t) >= n for t in topics), 30.0,
                   f'{n} lockstep samples of each topic')
        wall = time.monotonic() - w0
        out = {t: [_canonical(m) for m in probe.get(t)[:n]] for t in topics}
    return out, wall


def test_lockstep_is_bit_for_bit_repeatable():
    """Same seed: bit-identical streams; another seed: other sensors, same ground truth."""
    a, wall = _lockstep_run(7)
    b, _ = _lockstep_run(7)
    c, _ = _lockstep_run(8)
    print(f'lockstep: 250 samples in {wall:.2f} s wall (start-up included)')
    for t in a:
        assert len(a[t]) == 250
        assert a[t] == b[t], t
    assert a['/imu/data'] != c['/imu/data'] and a['/odom'] != c['/odom']
    assert a['/ground_truth/state'] == c['/ground_truth/state']   # noise never feeds back


def _bad_inputs(k, probe):
    omega = 4.0 / P.r
    if k == 5:
        return [float('nan'), omega, omega]
    if k == 6:
        return (NAMES, [0.0, omega])                          # wrong length
    if k == 7:
        return (['steering', 'front', 'rear_wheel'], [0.0, omega, omega])   # unknown name
    if k == 12:
        return [10.0, omega, omega]                           # beyond steer_rate_max
    return [0.25 if k < 12 else 0.0, omega, omega]


def test_bad_commands_rejected_held_and_clamped_with_diagnostics():
    """Reject NaN, wrong length, unknown names (ERROR, last good held); clamp too large (WARN)."""
    with running({'mode': 'lockstep', 'v0': 4.0}, respond=_bad_inputs) as (node, probe):
        wait_until(lambda: probe.count('/ground_truth/state') >= 20, what='20 samples')
        wait_until(lambda: len(probe.statuses()) >= 3, what='diagnostics')
        gts = probe.get('/ground_truth/state')
        statuses = probe.statuses()
    applied = [_truth(m)['applied_steer_rate_cmd [rad/s]'] for m in gts]
    # sample k+1 shows the command that answered sample k
    assert applied[5] == 0.25 and applied[6] == 0.25 and applied[7] == 0.25 \
        and applied[8] == 0.25
    assert applied[13] == P.steer_rate_max
    errors = [s for s in statuses if s.level == DiagnosticStatus.ERROR]
    text = ' | '.join(s.message for s in errors)
    assert 'rejected' in text and 'non-finite' in text and 'velocity values' in text \
        and 'unknown' in text, text
    clamped = [s for s in statuses if s.level == DiagnosticStatus.WARN
               and 'clamped' in s.message]
    assert clamped and 'steering 10 -> 3 rad/s' in clamped[0].message


def _two_joint(k, probe):
    """Answer in the actuated-joints form, rear first: [rear_wheel, steering]."""
    omega = 4.0 / P.r
    if k == 8:
        return (['steering', 'front_wheel'], [0.0, omega])       # rear_wheel missing
    return (['rear_wheel', 'steering'], [omega, 0.25 if k < 10 else 0.0])


def test_two_joint_command_is_matched_by_name():
    """[rear_wheel, steering] works (front brake released); without rear_wheel: rejected."""
    with running({'mode': 'lockstep', 'v0': 4.0}, respond=_two_joint) as (node, probe):
        wait_until(lambda: probe.count('/ground_truth/state') >= 20, what='20 samples')
        wait_until(lambda: any(s.level == DiagnosticStatus.ERROR for s in probe.statuses()),
                   what='the rejection')
        gts = [_truth(m) for m in probe.get('/ground_truth/state')[:20]]
        statuses = probe.statuses()
    omega = 4.0 / P.r
    for k in range(1, 20):              # sample k shows the command answering sample k - 1
        d = gts[k]
        assert d['applied_steer_rate_cmd [rad/s]'] == (0.25 if k - 1 < 10 else 0.0), k
        assert d['applied_rear_wheel_cmd [rad/s]'] == omega
        assert d['applied_front_wheel_cmd [rad/s]'] == P.omega_max    # released
    text = ' | '.join(s.message for s in statuses if s.level == DiagnosticStatus.ERROR)
    assert 'rejected' in text and "missing joint names ['rear_wheel']" in text, text
    # the front rolls freely: its spin follows the contact speed
    assert gts[19]['front_wheel_speed [rad/s]'] * P.r == pytest.approx(
        gts[19]['v_rx [m/s]'], rel=0.02)


def _three_joint_to_passive(k, probe):
    """Answer in the three-joint form, full front brake, names in another order."""
    omega = 4.0 / 0.141
    if k == 6:
        return (['steering', 'front_wheel', 'rear'], [0.0, 0.0, omega])   # unknown name
    return (['front_wheel', 'rear_wheel', 'steering'], [0.0, omega, 0.0])


def test_passive_front_ignores_a_front_wheel_entry_once_said():
    """pocket_bike (front_passive): a front_wheel entry is ignored, one WARN; no braking."""
    with running({'mode': 'lockstep', 'v0': 4.0, 'params_file': 'pocket_bike',
                  'diagnostics_period': 0.05},
                 respond=_three_joint_to_passive) as (node, probe):
        wait_until(lambda: probe.count('/ground_truth/state') >= 40, what='40 samples')
        wait_until(lambda: len(probe.statuses()) >= 3, what='diagnostics')
        gts = [_truth(m) for m in probe.get('/ground_truth/state')[:40]]
        statuses = probe.statuses()
    ignored = [s for s in statuses if 'front_wheel ignored' in s.message]
    assert len(ignored) == 1 and ignored[0].level == DiagnosticStatus.WARN
    counts = [kv.value for s in statuses for kv in s.values
              if kv.key == 'commands_front_ignored']
    assert int(counts[-1]) >= 30
    text = ' | '.join(s.message for s in statuses if s.level == DiagnosticStatus.ERROR)
    assert 'unknown joint names' in text, text
    for d in gts[1:]:
        assert d['applied_front_wheel_cmd [rad/s]'] == 0.0
        assert abs(d['slip_ratio_front [1]']) < 1e-3           # the "brake" does nothing
    assert gts[-1]['v_rx [m/s]'] == pytest.approx(4.0, abs=0.05)


def test_command_timeout_starts_the_failsafe_and_brakes():
    """No commands: after command_timeout a WARN names the failsafe and the speed falls."""
    with running({'v0': 6.0, 'rate_factor': 4.0, 'command_timeout': 0.3,
                  'failsafe_brake_decel': 2.0}) as (node, probe):
        wait_until(lambda: any('failsafe active' in s.message for s in probe.statuses()),
                   10.0, 'failsafe diagnostic')
        wait_until(lambda: probe.count('/ground_truth/odom') >= 150, 30.0, '1.5 s of sim')
        gt = probe.get('/ground_truth/odom')
        states = probe.get('/ground_truth/state')
    fs = [s for s in probe.statuses() if 'failsafe active' in s.message][0]
    assert fs.level == DiagnosticStatus.WARN and 'command timeout' in fs.message
    # the failsafe is on exactly in the samples more than 0.3 s of sim time after the start
    # (realtime does not wait for subscribers, so the first few samples may be missing here)
    for m in states:
        late = _ns(m.header.stamp) > 300_000_000
        assert _truth(m)['failsafe [1]'] == (1.0 if late else 0.0), _ns(m.header.stamp)
        if late:
            assert _truth(m)['applied_steer_rate_cmd [rad/s]'] == 0.0
    v = {_ns(m.header.stamp): m.twist.twist.linear.x for m in gt}
    t_a = min(t for t in v if t > 300_000_000)
    t_b = t_a + 900_000_000
    assert v[t_b] < v[t_a] - 1.0, (v[t_a], v[t_b])
    # ramp: the rear wheel-speed command falls at brake_decel / r
    cmd = {_ns(m.header.stamp): _truth(m)['applied_rear_wheel_cmd [rad/s]'] for m in states}
    assert cmd[t_a] - cmd[t_b] == pytest.approx(2.0 / P.r * 0.9, rel=1e-9)


def _hold(k, probe):
    return [0.0, 1.0 / P.r, 1.0 / P.r]


def test_fallen_keeps_publishing_with_an_error_diagnostic():
    """Slow and leaning, the bike falls; lockstep time goes on, the state lies still."""
    with running({'mode': 'lockstep', 'v0': 1.0, 'roll0': 0.1}, respond=_hold) as (node, probe):
        wait_until(lambda: any(_truth(m)['fallen [1]'] == 1.0
                               for m in probe.get('/ground_truth/state')), 20.0, 'the fall')
        n_fall = probe.count('/imu/data')
        wait_until(lambda: probe.count('/imu/data') >= n_fall + 50, what='samples after fall')
        wait_until(lambda: any('fallen' in s.message
                               for s in probe.statuses('sim_node: plant')), what='fallen diag')
        imu = probe.get('/imu/data')
        gts = probe.get('/ground_truth/state')
        plant = probe.statuses('sim_node: plant')
    err = [s for s in plant if 'fallen' in s.message]
    assert err[0].level == DiagnosticStatus.ERROR
    stamps = [_ns(m.header.stamp) for m in imu]
    assert all(b - a == 10_000_000 for a, b in zip(stamps, stamps[1:]))
    after = [_truth(m) for m in gts[n_fall:n_fall + 50]]
    assert all(d['fallen [1]'] == 1.0 and d['v_rx [m/s]'] == 0.0 for d in after)
    assert abs(after[-1]['roll [rad]']) > P.roll_limit - 0.2


def test_lockstep_waits_then_republishes_once():
    """No answer: after lockstep_wall_timeout the pending sample is re-sent once, with a WARN."""
    with running({'mode': 'lockstep', 'lockstep_wall_timeout': 0.3}) as (node, probe):
        wait_until(lambda: probe.count('/imu/data') >= 1, what='sample 0')
        wait_until(lambda: probe.count('/imu/data') >= 2, 3.0, 're-published sample')
        time.sleep(0.8)
        imu = probe.get('/imu/data')
        warn = [s for s in probe.statuses() if s.level == DiagnosticStatus.WARN]
        # an answer now advances the simulation
        probe.command([0.0, 0.0, 0.0], imu[0].header.stamp)
        wait_until(lambda: probe.count('/imu/data') >= 3, what='sample 1')
        stamps = [_ns(m.header.stamp) for m in probe.get('/imu/data')]
    assert len(imu) == 2 and imu[0] == imu[1]
    assert warn and 're-published' in warn[0].message
    assert stamps[2] == stamps[0] + 10_000_000


def test_reset_and_pause_services():
    """~/pause stops and resumes; ~/reset goes to the (changed) initial-state parameters."""
    with running({'v0': 3.0}) as (node, probe):
        wait_until(lambda: probe.count('/odom') >= 10, what='samples')
        r = call(probe, SetBool, '/sim_node/pause', SetBool.Request(data=True))
        assert r.success and 'paused' in r.message
        k = node.sim.k
        time.sleep(0.4)
        assert node.sim.k == k                                   # no sim time passes
        wait_until(lambda: _ns(probe.get('/odom')[-1].header.stamp) == k * 10_000_000,
                   what='the last sample before the pause')
        n = probe.count('/odom')
        time.sleep(0.2)
        assert probe.count('/odom') == n                          # and nothing is published
        assert any(s.message == 'paused' for s in probe.statuses('sim_node: plant'))
        r = call(probe, SetBool, '/sim_node/pause', SetBool.Request(data=False))
        assert r.success
        wait_until(lambda: probe.count('/odom') >= n + 10, what='resumed')

        params = AsyncParameterClient(probe, 'sim_node')
        assert params.wait_for_services(5.0)
        fut = params.set_parameters([Parameter('x0', value=10.0), Parameter('y0', value=-4.0),
                                     Parameter('yaw0', value=1.0)])
        wait_until(fut.done, what='set_parameters')
        assert all(res.successful for res in fut.result().results)
        fut = params.set_parameters([Parameter('rate_hz', value=50.0)])
        wait_until(fut.done, what='set_parameters')
        assert not fut.result().results[0].successful        # read-only after start-up
        t_before = _ns(probe.get('/odom')[-1].header.stamp)
        r = call(probe, Trigger, '/sim_node/reset', Trigger.Request())
        assert r.success and 'x0=10' in r.message
        t_reset = round(float(r.message.split('t = ')[1].split(' s')[0]) * NS)

        def after_reset():
            return [m for m in probe.get('/ground_truth/odom') if _ns(m.header.stamp) > t_reset]
        wait_until(lambda: len(after_reset()) >= 5, what='samples after the reset')
        gt = after_reset()[0]
        odom = probe.get('/odom')[-1]
    assert _ns(gt.header.stamp) == t_reset + 10_000_000
    assert gt.pose.pose.position.x == pytest.approx(10.0 + 0.03 * math.cos(1.0), abs=1e-3)
    assert gt.pose.pose.position.y == pytest.approx(-4.0 + 0.03 * math.sin(1.0), abs=1e-3)
    assert 2.0 * math.atan2(gt.pose.pose.orientation.z, gt.pose.pose.orientation.w) \
        == pytest.approx(1.0, abs=1e-3)
    assert _ns(odom.header.stamp) > t_before    # time never runs backwards


@pytest.mark.parametrize('overrides,name', [
    ({'rate_hz': -1.0}, 'rate_hz'),
    ({'rate_hz': 300.0}, 'rate_hz'),               # not whole plant steps
    ({'mode': 'foo'}, 'mode'),
    ({'model': 'wheelbarrow'}, 'model'),
    ({'params_file': 'no_such_set'}, 'params_file'),
    ({'roll0': 1.4}, 'roll0'),                      # beyond the 70 deg roll limit
    ({'curvature0': 2.0, 'v0': 1.0}, 'curvature0'),   # R = 0.5 m: beyond the steering lock
    ({'curvature0': 0.025, 'v0': 8.0, 'roll0': 0.1}, 'curvature0'),   # roll0 and a turn
    ({'curvature0': 0.025, 'v0': 5.0, 'model': 'multibody'}, 'curvature0'),
    ({'noise_roll': -0.1}, 'noise_roll'),
    ({'seed': -3}, 'seed'),
])
def test_bad_parameter_refuses_to_start(overrides, name):
    """A bad value stops the node at start-up with a message naming the parameter."""
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        with pytest.raises(StartupError) as info:
            SimNode(context=ctx, parameter_overrides=[   # the racing bike's limits
                Parameter(k, value=v) for k, v in
                (overrides if 'model' in overrides else {**RACING, **overrides}).items()])
        assert info.value.parameter == name and name in str(info.value)
        if name == 'model':
            assert 'multibody' in str(info.value)     # the message lists the models
    finally:
        rclpy.try_shutdown(context=ctx)


def test_main_exits_with_a_message_naming_the_parameter():
    """``python -m moto_sim_node.sim_node`` with a bad parameter exits 1 and names it."""
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get('PYTHONPATH', ''))
    r = subprocess.run([sys.executable, '-m', 'moto_sim_node.sim_node', '--ros-args', '-p',
                        'rate_hz:=-1.0'], cwd=REPO, env=env, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 1, r.stderr
    assert "parameter 'rate_hz'" in r.stderr + r.stdout


def test_config_yaml_lists_every_parameter_with_its_default():
    """config/sim_node.yaml holds exactly the declared parameters, at their defaults."""
    from moto_sim_node.sim_node import SimNode
    from rclpy.parameter import parameter_dict_from_yaml_file
    path = REPO / 'config' / 'sim_node.yaml'
    params = parameter_dict_from_yaml_file(str(path), use_wildcard=True)
    table = {name: default for name, default, *_ in SimNode.PARAMETERS}
    values = {n: Parameter.from_parameter_msg(m).value for n, m in params.items()}
    assert set(values) == set(table)
    for name, default in table.items():
        assert values[name] == default and type(values[name]) is type(default), name


def _hold_the_turn(k, probe):
    """No steering, front released, the rear at its measured spin (noise-free)."""
    js = probe.get('/joint_states')[-1]
    return [0.0, P.omega_max, js.velocity[list(js.name).index('rear_wheel')]]


def test_curvature0_starts_in_the_plants_steady_left_turn():
    """curvature0 = 1/40 1/m at 8 m/s: roll < 0, steer > 0, yaw rate 0.2 rad/s, and it holds."""
    noiseless = {f'noise_{n}': 0.0 for n in ('velocity', 'acceleration', 'roll', 'yaw')}
    with running(dict(noiseless, mode='lockstep', v0=8.0, curvature0=1.0 / 40.0, x0=40.0,
                      yaw0=math.pi / 2), respond=_hold_the_turn) as (node, probe):
        wait_until(lambda: probe.count('/ground_truth/state') >= 30, what='30 samples')
        gts = [_truth(m) for m in probe.get('/ground_truth/state')[:30]]
        odom = probe.get('/odom')[:30]
    d0 = gts[0]
    assert d0['roll [rad]'] < -0.1 and d0['steer [rad]'] > 0.0
    assert d0['yaw_rate [rad/s]'] == pytest.approx(0.2, rel=1e-9)
    assert odom[0].twist.twist.angular.z == pytest.approx(0.2, rel=1e-9)
    assert d0['roll_rate [rad/s]'] == 0.0 and abs(d0['roll_accel [rad/s^2]']) < 1e-9
    assert max(abs(d['roll [rad]'] - d0['roll [rad]']) for d in gts[:21]) < 1e-3
    # counter-clockwise at 0.2 rad/s for 0.29 s
    assert gts[-1]['yaw [rad]'] - d0['yaw [rad]'] == pytest.approx(0.2 * 0.29, rel=1e-3)


def _lock_rear(k, probe):
    return [0.0, 40.0, 0.0]     # the front wheel rolls freely (it can only brake)


def test_tyre_saturation_is_reported():
    """Locking the rear wheel at 10 m/s saturates its tyre: a WARN on the plant status."""
    with running({'mode': 'lockstep', 'v0': 10.0}, respond=_lock_rear) as (node, probe):
        wait_until(lambda: any('tyre saturation' in s.message
                               for s in probe.statuses('sim_node: plant')), 10.0,
                   'saturation diagnostic')
        wait_until(lambda: probe.count('/ground_truth/state') >= 40, what='samples')
        gts = probe.get('/ground_truth/state')
    sat = [s for s in probe.statuses('sim_node: plant') if 'tyre saturation' in s.message][0]
    assert sat.level == DiagnosticStatus.WARN and 'rear' in sat.message
    d = _truth(gts[39])
    assert d['slip_ratio_rear [1]'] > P.lam_sm and d['tyre_saturated_rear [1]'] == 1.0


def _reset_responder(k, probe):
    omega = 3.0 / P.r
    return [0.0, omega, omega]


def test_lockstep_reset_keeps_stamps_unique_and_moving_on():
    """~/reset in lockstep: the next sample is the reset state, one period later."""
    with running({'mode': 'lockstep', 'v0': 3.0, 'x0': 5.0},
                 respond=_reset_responder) as (node, probe):
        wait_until(lambda: probe.count('/ground_truth/odom') >= 100, what='samples')
        call(probe, SetBool, '/sim_node/pause', SetBool.Request(data=True))
        time.sleep(0.1)
        n = probe.count('/ground_truth/odom')
        r = call(probe, Trigger, '/sim_node/reset', Trigger.Request())
        assert r.success
        call(probe, SetBool, '/sim_node/pause', SetBool.Request(data=False))
        wait_until(lambda: probe.count('/ground_truth/odom') >= n + 20, what='after reset')
        gt = probe.get('/ground_truth/odom')
    stamps = [_ns(m.header.stamp) for m in gt]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert gt[n - 1].pose.pose.position.x > 7.0
    assert gt[n].pose.pose.position.x == 5.0
    assert gt[n + 10].pose.pose.position.x == pytest.approx(5.0 + 0.3, abs=0.01)


class _FakeSteady:
    """A steady clock the test sets: ``now()`` as rclpy's Clock, in ns."""

    def __init__(self):
        self.ns = 0

    def now(self):
        return rclpy.time.Time(nanoseconds=self.ns)


class _FakeTimer:
    """The realtime timer's grid as rcl keeps it: start + n periods, the next one pending."""

    def __init__(self, clock, start_ns, period_ns):
        self.clock, self.start, self.timer_period_ns = clock, start_ns, period_ns

    def time_until_next_call(self):
        n = (self.clock.ns - self.start) // self.timer_period_ns + 1
        return self.start + n * self.timer_period_ns - self.clock.ns

    def cancel(self):
        pass


def test_realtime_pacing_counts_from_the_timer_grid_not_the_wake_up():
    """
    Each tick publishes the sample due at its grid point, lateness = the wake-up latency.

    Ticks wake 0.5-2 ms after their grid points. Paced from the first wake-up (2 ms late)
    instead, a tick that woke sooner floored to the previous sample: from then on each sample
    went out one period late and the deadline read ~10 ms (WARN, 100 of 100 steps past the
    5 ms budget, measured in realtime).
    """
    ctx = Context()
    rclpy.init(context=ctx)
    node = None
    try:
        node = SimNode(context=ctx, parameter_overrides=[
            Parameter('rate_hz', value=100.0), Parameter('params_file', value='table1_racing')])
        node._timer.cancel()
        period = node.sim.period_ns
        clock = _FakeSteady()
        node._steady = clock
        node._timer = _FakeTimer(clock, start_ns=7_000_000, period_ns=period)
        latencies = []
        for n in range(1, 60):
            # the first wake-up 2 ms late, the others 0.5-1.9 ms
            latency = 2_000_000 if n == 1 else 500_000 + 150_000 * ((7 * n) % 10)
            latencies.append(latency)
            clock.ns = 7_000_000 + n * period + latency
            node._on_realtime_tick()
            assert node.sim.k == n - 1, (n, node.sim.k)     # sample 0 at the first tick
        median = node._deadline.run.quantile(0.5)
        expected = sorted(latencies)[len(latencies) // 2] * 1e-9
        assert abs(median - expected) < 2e-4, (median, expected)
        assert node._deadline.run.max < 2.5e-3, node._deadline.run.max
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
