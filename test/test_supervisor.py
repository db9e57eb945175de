"""
The controller's safety supervisor (moto_sim_node.logic.supervisor), without ROS.

Sequences of steps as a ride produces them: arming is refused without sensors, with the
e-stop latched, or on a leaning bike; an armed bike below the engage speed is held straight
and engages at it; the e-stop keeps balancing down to v_end, holds for the catch, brakes to
rest and disarms, and stays latched until released and re-armed; odometry lost degrades,
then goes straight and slow, and re-joins; encoders lost for long stop; an IMU fault brakes
at once (no roll to balance on); a fall past fall_roll zeroes the commands until disarmed;
below the balancing speed while riding: steering centred. Randomised sequences check the
invariants: a fallen bike is never commanded, nothing is commanded while disarmed, a latched
e-stop never rides.
"""

import math
import random

from moto_sim_node.logic import supervisor as sv
import pytest

CFG = sv.SupervisorConfig(v_engage=1.25, v_drop=0.83, v_end=1.25, fall_roll=math.radians(45),
                          stop_hold_time=2.0, odom_loss_timeout=1.0, encoder_loss_timeout=0.5)


def _inp(t, v=3.0, roll=0.0, **kw):
    return sv.Inputs(t, v, roll, **kw)


def _run(s, steps, cfg=CFG):
    """Run (t, Inputs kwargs) steps; return the state and the list of decisions."""
    out = []
    for t, kw in steps:
        s, d = sv.supervise(cfg, s, _inp(t, **kw))
        out.append(d)
    return s, out


def _armed(t=0.0, v=2.0):
    s, ok, msg = sv.arm(CFG, sv.SupervisorState(), True, _inp(t, v))
    assert ok, msg
    return s


def test_disarmed_commands_nothing_and_arming_is_refused_when_unsafe():
    s = sv.SupervisorState()
    s, ds = _run(s, [(0.01 * k, {}) for k in range(10)])
    assert {d.action for d in ds} == {sv.IDLE} and s.state == sv.DISARMED
    _, ok, msg = sv.arm(CFG, s, True, None)
    assert not ok and 'no sensor data' in msg
    _, ok, msg = sv.arm(CFG, s, True, _inp(0.1, roll=0.6))
    assert not ok and 'leans' in msg
    _, ok, msg = sv.arm(CFG, s, True, _inp(0.1, imu_fault='imu/data frozen'))
    assert not ok and 'frozen' in msg
    _, ok, msg = sv.arm(CFG, sv.estop(s, True), True, _inp(0.1))
    assert not ok and 'e-stop' in msg


def test_armed_holds_straight_below_the_engage_speed_and_engages_at_it():
    s = _armed(v=0.0)
    s, ds = _run(s, [(0.01 * k, {'v': 0.02 * k}) for k in range(100)])
    acts = [d.action for d in ds]
    k_engage = acts.index(sv.RIDE)
    assert set(acts[:k_engage]) == {sv.STRAIGHT}
    assert 0.02 * k_engage >= CFG.v_engage and 0.02 * (k_engage - 1) < CFG.v_engage
    assert ds[k_engage].changed and ds[k_engage].state == sv.ENGAGED
    # below the balancing speed while riding: steering centred (back to armed), no fight
    s, ds = _run(s, [(2.0, {'v': 0.7})])
    assert ds[0].action == sv.STRAIGHT and s.state == sv.ARMED


def test_estop_balances_down_to_v_end_holds_for_the_catch_then_brakes_to_rest():
    s = _armed()
    s, _ = _run(s, [(0.0, {'v': 4.0})])
    s = sv.estop(s, True)
    steps, t, v = [], 0.01, 4.0
    while t < 12.0:
        steps.append((t, {'v': v}))
        v = max(v - 0.01 * 1.0, 1.25) if t < 6.0 else max(v - 0.02, 0.0)
        t += 0.01
    s, ds = _run(s, steps)
    acts = [d.action for d in ds]
    assert acts[0] == sv.STOP and ds[0].state == sv.STOPPING and 'e-stop' in ds[0].reason
    k_brake = acts.index(sv.BRAKE)
    # at v_end (reached at 2.75 s) it holds straight for stop_hold_time before braking
    t_end = next(t for t, kw in steps if kw['v'] <= 1.05 * CFG.v_end)
    assert steps[k_brake][0] == pytest.approx(t_end + CFG.stop_hold_time, abs=0.02)
    assert set(acts[:k_brake]) == {sv.STOP}
    assert acts[-1] == sv.IDLE and s.state == sv.DISARMED
    # latched: no auto re-arm, arming refused until released
    _, ok, _ = sv.arm(CFG, s, True, _inp(12.0, 0.0))
    assert not ok
    s = sv.estop(s, False)
    s, ok, _ = sv.arm(CFG, s, True, _inp(12.1, 0.0))
    assert ok and s.state == sv.ARMED


def test_disarm_of_a_moving_bike_is_a_balancing_stop_at_rest_at_once():
    s = _armed()
    s, _ = _run(s, [(0.0, {'v': 3.0})])
    s, ok, msg = sv.arm(CFG, s, False, _inp(0.0, 3.0))
    assert ok and 'stopping' in msg
    s, ds = _run(s, [(0.01, {'v': 3.0})])
    assert ds[0].action == sv.STOP and 'disarmed while moving' in ds[0].reason
    s2, ok, _ = sv.arm(CFG, _armed(v=0.0), False, _inp(0.0, 0.0))
    assert ok and s2.state == sv.DISARMED


def test_odometry_lost_degrades_goes_straight_and_slow_and_rejoins():
    s = _armed()
    s, _ = _run(s, [(0.0, {})])
    steps = [(0.01 * k, {'odom_lost': 0.5 <= 0.01 * k < 3.0}) for k in range(1, 400)]
    s, ds = _run(s, steps)
    by_t = {round(t, 2): d for (t, _), d in zip(steps, ds)}
    assert by_t[0.4].state == sv.ENGAGED and by_t[0.4].action == sv.RIDE
    assert by_t[0.6].state == sv.DEGRADED and by_t[0.6].action == sv.RIDE
    assert 'dead reckoning' in by_t[0.6].reason
    assert by_t[1.6].state == sv.DEGRADED and by_t[1.6].action == sv.SLOW
    assert by_t[3.1].state == sv.ENGAGED and by_t[3.1].action == sv.RIDE
    assert 're-joined' in by_t[3.1].reason
    assert not any(d.action in (sv.BRAKE, sv.IDLE, sv.ZERO) for d in ds)


def test_encoders_lost_for_long_stop_and_say_so():
    s = _armed()
    s, ds = _run(s, [(0.01 * k, {'encoders_lost': k >= 10}) for k in range(100)])
    acts = [d.action for d in ds]
    assert acts[20] == sv.RIDE and ds[20].state == sv.DEGRADED and 'encoders' in ds[20].reason
    assert ds[-1].state == sv.STOPPING and 'encoders lost' in ds[-1].reason
    assert acts[-1] == sv.STOP


def test_imu_fault_brakes_at_once_and_an_actuator_fault_stops_balancing():
    s = _armed()
    s, ds = _run(s, [(0.0, {}), (0.01, {'imu_fault': 'imu/data frozen: 5 identical'})])
    assert ds[1].action == sv.BRAKE and ds[1].state == sv.STOPPING
    assert 'frozen' in ds[1].reason
    s = _armed()
    s, ds = _run(s, [(0.0, {}), (0.01, {'actuator_fault': 'the steering does not follow'})])
    assert ds[1].action == sv.STOP and 'steering' in ds[1].reason


def test_a_fall_zeroes_the_commands_until_disarmed():
    s = _armed()
    s, ds = _run(s, [(0.0, {}), (0.01, {'roll': -0.9}), (0.02, {'roll': 0.0})])
    assert ds[1].state == sv.FALLEN and ds[1].action == sv.ZERO and ds[1].changed
    assert ds[2].action == sv.ZERO              # latched, even if the roll reads upright
    s, ok, _ = sv.arm(CFG, s, False, _inp(0.03, 0.0, -0.9))
    assert ok and s.state == sv.DISARMED


def test_auto_arm_arms_once():
    cfg = sv.SupervisorConfig(**{**CFG.__dict__, 'auto_arm': True, 'v_engage': 0.0,
                                 'v_drop': 0.0})
    s, ds = _run(sv.SupervisorState(), [(0.0, {'v': 0.1})], cfg)
    assert ds[0].action == sv.RIDE and s.state == sv.ENGAGED
    s = sv.estop(s, True)
    s, ds = _run(s, [(0.01 * k, {'v': 0.0}) for k in range(1, 5)], cfg)
    s = sv.estop(s, False)
    s, ds = _run(s, [(0.1, {'v': 0.0})], cfg)
    assert s.state == sv.DISARMED and ds[0].action == sv.IDLE     # no second auto-arm


@pytest.mark.parametrize('seed', range(20))
def test_random_sequences_keep_the_invariants(seed):
    rng = random.Random(seed)
    s = sv.SupervisorState()
    t = 0.0
    for _ in range(3000):
        t += 0.01
        r = rng.random()
        if r < 0.01:
            s, _, _ = sv.arm(CFG, s, rng.random() < 0.7, _inp(t, rng.uniform(0, 5)))
        elif r < 0.015:
            s = sv.estop(s, rng.random() < 0.5)
        inp = _inp(t, rng.uniform(0.0, 5.0), rng.gauss(0.0, 0.3),
                   imu_fault='bad' if rng.random() < 0.002 else '',
                   odom_lost=rng.random() < 0.2, encoders_lost=rng.random() < 0.05,
                   actuator_fault='stuck' if rng.random() < 0.001 else '')
        before = s
        s, d = sv.supervise(CFG, s, inp)
        assert d.state in sv.STATES and d.action in sv.ACTIONS
        if d.state == sv.FALLEN:
            assert d.action == sv.ZERO
        if d.state == sv.DISARMED:
            assert d.action == sv.IDLE
        if before.estop or s.estop:
            assert d.action != sv.RIDE and d.action != sv.SLOW
        if abs(inp.roll) > CFG.fall_roll and before.state != sv.DISARMED and not inp.imu_fault:
            assert d.state == sv.FALLEN
