"""Sampled simulator core: commands, clamping, failsafe, fall, reset and the contract's signs."""

import math

from moto_control.balance import lean_steer_rate
from moto_dynamics import frames
from moto_dynamics.lagrangian.model import S
from moto_dynamics.params import LagrangianParams
from moto_dynamics.sensors import NoiseConfig
from moto_dynamics.simulator import (check_command, COMMAND_NAMES, FailsafeConfig,
                                     InitialState, Simulator, steps_per_period, TRUTH_NAMES)
from moto_dynamics.units import G_STANDARD
import numpy as np
import pytest

P = LagrangianParams()
NAMES = list(COMMAND_NAMES)


def _truth(sample):
    return dict(zip(TRUTH_NAMES, sample.truth))


def test_check_command_maps_by_name_and_rejects_bad_input():
    """Names in any order; wrong length, unknown, missing, repeated names and NaN/Inf fail."""
    r = check_command(['rear_wheel', 'steering', 'front_wheel'], [3.0, 0.5, 2.0], P)
    assert r.accepted and not r.clamped
    np.testing.assert_array_equal(r.command, [0.5, 2.0, 3.0])
    for names, vel, word in [
            (NAMES, [0.0, 1.0], 'velocity'),
            (NAMES[:2], [0.0, 1.0], 'missing'),
            (['steering', 'front_wheel', 'rear'], [0.0, 1.0, 1.0], 'unknown'),
            (['steering', 'steering', 'rear_wheel'], [0.0, 1.0, 1.0], 'repeated'),
            (NAMES, [float('nan'), 1.0, 1.0], 'non-finite'),
            (NAMES, [0.0, float('inf'), 1.0], 'non-finite')]:
        r = check_command(names, vel, P)
        assert not r.accepted and word in r.reason, (names, vel, r.reason)


def test_check_command_clamps_to_actuator_limits():
    """|steer rate| <= steer_rate_max, wheel speeds in [0, omega_max]; the reason says so."""
    r = check_command(NAMES, [10.0, -1.0, 1e4], P)
    assert r.accepted and r.clamped
    np.testing.assert_array_equal(r.command, [P.steer_rate_max, 0.0, P.omega_max])
    assert 'steering' in r.reason and 'front_wheel' in r.reason and 'rear_wheel' in r.reason


def test_steps_per_period_must_be_whole():
    """100 Hz at 1 ms is 10 steps; 300 Hz is not a whole number of steps."""
    assert steps_per_period(100.0, 0.001) == 10
    assert steps_per_period(1000.0, 0.001) == 1
    for bad in (300.0, 2000.0, -1.0, 0.0):
        with pytest.raises(ValueError):
            steps_per_period(bad, 0.001)


def test_time_is_integer_nanoseconds():
    """t_k = t0 + k * period exactly."""
    sim = Simulator(P, InitialState(v0=3.0), rate_hz=100.0, t0_ns=5)
    for _ in range(1000):
        sim.advance()
    assert sim.t_ns == 5 + 1000 * 10_000_000 and sim.sample().t_ns == sim.t_ns
    assert math.isclose(sim.plant.t, 10.0, abs_tol=1e-9)


def test_upright_at_rest_reads_plus_g_and_holds_still():
    """REP 145 gravity reading through the whole chain, with the paper's noise."""
    sim = Simulator(P, InitialState(v0=0.0), seed=1)
    acc = []
    for _ in range(200):
        sim.command(NAMES, [0.0, 0.0, 0.0])
        sim.advance()
        acc.append(sim.sample().imu.linear_acceleration)
    acc = np.array(acc)
    np.testing.assert_allclose(acc.mean(axis=0), [0.0, 0.0, G_STANDARD], atol=0.002)
    assert abs(acc[:, 2].std() - 0.005) < 0.001


def test_steady_left_turn_signs_follow_the_contract():
    """Balanced in a left lean: yaw rate > 0, roll < 0, steer > 0 (ROS), y grows."""
    sim = Simulator(P, InitialState(v0=6.0), noise=NoiseConfig.noiseless())
    for _ in range(1500):
        x = sim.plant.x
        rate_sae = lean_steer_rate(x[S.phi] + 0.15, x[S.phi_dot], x[S.steer])
        sim.command(NAMES, [frames.steer_to_ros(rate_sae), 6.0 / P.r, 6.0 / P.r])
        sim.advance()
    s = sim.sample()
    assert not s.fallen
    assert s.odom.yaw_rate > 0.1 and s.imu.angular_velocity[2] > 0.1
    assert s.imu.roll < -0.1 and s.truth_odom.roll < -0.1
    assert s.encoders.steer > 0.01
    d = _truth(s)
    assert d['yaw_rate [rad/s]'] > 0.1 and d['roll [rad]'] < -0.1 and d['steer [rad]'] > 0.01
    # steady: centripetal acceleration ~ g tan|roll| (trail-corrected, within 10 %)
    v, w = s.truth_odom.v_x, s.truth_odom.yaw_rate
    assert math.isclose(v * w, G_STANDARD * math.tan(abs(s.truth_odom.roll)), rel_tol=0.1)


def test_held_command_and_failsafe_after_timeout():
    """No command for > timeout: steering held, wheel speeds ramp down at brake_decel / r."""
    fs = FailsafeConfig(timeout=0.5, brake_decel=1.0)
    sim = Simulator(P, InitialState(v0=8.0), noise=NoiseConfig.noiseless(), failsafe=fs)
    sim.command(NAMES, [0.0, 8.0 / P.r, 8.0 / P.r])
    for _ in range(50):
        sim.advance()
    assert not sim.failsafe
    sim.advance()   # 0.51 s since the last command
    assert sim.failsafe and sim.sample().failsafe and _truth(sim.sample())['failsafe [1]'] == 1
    u0 = sim.applied_command()
    for _ in range(100):
        sim.advance()
    u1 = sim.applied_command()
    assert u0[0] == u1[0] == 0.0
    assert math.isclose(u0[2] - u1[2], 1.0 / P.r * 1.0, rel_tol=1e-9)
    assert sim.sample().odom.v_x < 8.0 - 0.8
    sim.command(NAMES, [0.0, 5.0, 5.0])
    assert not sim.failsafe and sim.applied_command()[2] == 5.0


def test_rejected_command_keeps_the_last_good_one():
    """A NaN command is refused; the held command stays."""
    sim = Simulator(P, InitialState(v0=3.0))
    sim.command(NAMES, [0.1, 10.0, 10.0])
    r = sim.command(NAMES, [float('nan'), 1.0, 1.0])
    assert not r.accepted
    np.testing.assert_array_equal(sim.applied_command(), [0.1, 10.0, 10.0])


def test_fall_then_lying_still_while_time_runs():
    """Uncontrolled at low speed the bike falls; samples then show it at rest, time goes on."""
    sim = Simulator(P, InitialState(v0=1.0, roll=0.05), noise=NoiseConfig.noiseless())
    for _ in range(1000):
        sim.command(NAMES, [0.0, 1.0 / P.r, 1.0 / P.r])
        sim.advance()
        if sim.fallen:
            break
    assert sim.fallen
    k_fall = sim.k
    s0 = sim.sample()
    for _ in range(20):
        sim.advance()
    s1 = sim.sample()
    assert s1.k == k_fall + 20 and s1.t_ns > s0.t_ns
    assert s1.fallen and s1.status == 1 and _truth(s1)['fallen [1]'] == 1.0
    assert abs(s1.truth_odom.roll) > P.roll_limit
    assert s1.odom.v_x == 0.0 and s1.odom.yaw_rate == 0.0 and s1.encoders.rear_rate == 0.0
    np.testing.assert_array_equal(s1.truth, s0.truth)
    # the accelerometer of a bike lying still measures gravity only
    f = s1.imu.linear_acceleration
    assert math.isclose(np.linalg.norm(f), G_STANDARD, rel_tol=1e-12)
    assert f[1] * s1.truth_odom.roll > 0.0   # lying on its right side: +y points up
    sim.reset(InitialState(v0=2.0))
    assert not sim.fallen and sim.sample().odom.v_x == 2.0 and sim.t_ns == s1.t_ns


def test_same_seed_is_bit_identical():
    """Two simulators with the same seed and inputs give identical samples."""
    def run(seed):
        sim = Simulator(P, InitialState(v0=5.0, roll=0.01), seed=seed)
        out = []
        for k in range(300):
            sim.command(NAMES, [0.2 * math.sin(0.05 * k), 5.0 / P.r, 5.0 / P.r])
            sim.advance()
            s = sim.sample()
            out.append(s.imu.linear_acceleration.tobytes() + s.truth.tobytes())
        return out
    assert run(3) == run(3)
    assert run(3) != run(4)


def test_initial_roll_beyond_the_limit_is_refused():
    """An initial state that is already fallen is a configuration error."""
    with pytest.raises(ValueError, match='roll'):
        Simulator(P, InitialState(roll=1.3))


def test_check_command_accepts_the_two_joint_form_by_name():
    """[rear_wheel, steering] (either order) is accepted; the front brake is then released."""
    r = check_command(['rear_wheel', 'steering'], [3.0, 0.5], P)
    assert r.accepted and not r.clamped and r.ignored == ()
    np.testing.assert_array_equal(r.command, [0.5, P.omega_max, 3.0])
    for names, vel, word in [
            (['steering'], [0.0], 'missing'),
            (['front_wheel', 'rear_wheel'], [1.0, 1.0], 'missing'),
            (['steering', 'rear'], [0.0, 1.0], 'unknown'),
            (['rear_wheel', 'steering'], [float('nan'), 0.0], 'non-finite')]:
        r = check_command(names, vel, P)
        assert not r.accepted and word in r.reason, (names, vel, r.reason)


def test_check_command_ignores_the_front_of_a_passive_plant():
    """A passive front: a front_wheel entry (even NaN) is ignored and reported."""
    pp = LagrangianParams(front_passive=True)
    r = check_command(['front_wheel', 'rear_wheel', 'steering'], [float('nan'), 3.0, 0.5], pp)
    assert r.accepted and r.ignored == ('front_wheel',)
    np.testing.assert_array_equal(r.command, [0.5, 0.0, 3.0])
    r = check_command(['rear_wheel', 'steering'], [3.0, 0.5], pp)
    assert r.accepted and r.ignored == ()
    np.testing.assert_array_equal(r.command, [0.5, 0.0, 3.0])


def test_passive_front_ignores_failsafe_and_held_front_commands():
    """With a passive front the held and failsafe front commands are 0 and change nothing."""
    pp = LagrangianParams(front_passive=True)
    sim = Simulator(pp, InitialState(v0=5.0), failsafe=FailsafeConfig(timeout=0.05))
    assert sim.applied_command()[1] == 0.0
    for _ in range(30):
        sim.advance()
    assert sim.failsafe and sim.applied_command()[1] == 0.0
    x = sim.plant.x
    assert x[S.omega_f] * pp.r == pytest.approx(x[S.v_rx], rel=1e-3)   # rolling freely


def test_warm_up_leaves_the_simulator_as_it_was():
    """warm_up (sim_node builds the compiled step before sample 0) changes nothing of the run."""
    def run(warm):
        sim = Simulator(P, InitialState(v0=5.0, roll=0.01), seed=2)
        if warm:
            sim.warm_up()
        out = []
        for k in range(50):
            sim.command(NAMES, [0.1, 5.0 / P.r, 5.0 / P.r])
            sim.advance()
            s = sim.sample()
            out.append(s.imu.linear_acceleration.tobytes() + s.truth.tobytes())
        return sim.k, out
    assert run(True) == run(False)
