"""
moto_sim_node.logic.fault_injection: the driver emulator's fault schedule, without ROS.

Parsing (the documented example, empty schedules), refusals (one line naming the entry),
which faults are active at a time (windows ``[at, at + duration)``), the sensor actions
(dropout over freeze, biases on the samples of moto_dynamics.sensors) and the actuator
actions: stuck (steering rate 0, a wheel held at its spin rate) and the lag, whose step
response is the analytic ``1 - exp(-t / tau)``.
"""

import math

from moto_dynamics import frames
from moto_dynamics.sensors import EncoderSample, ImuSample, OdomSample
from moto_sim_node.logic.fault_injection import (active_faults, actuate, ACTUATORS,
                                                 ActuatorState, apply_bias, BIAS_FIELDS,
                                                 bias_offsets, Fault, FaultScheduleError,
                                                 lag_step, parse_faults, sensor_mode, TOPICS)
import numpy as np
import pytest

EXAMPLE = ('[{kind: dropout, topic: odom, at: 3.0, duration: 3.0}, '
           '{kind: freeze, topic: imu, at: 4.0, duration: 1.0}, '
           '{kind: bias, topic: imu, field: gyro_z, value: 0.05, at: 2.0}, '
           '{kind: stuck, actuator: steering, at: 4.0, duration: 1.0}, '
           '{kind: slow, actuator: rear_wheel, tau: 0.5, at: 2.0, duration: 5.0}]')


def test_the_documented_example_parses():
    """The module docstring's example: five faults, in order."""
    faults = parse_faults(EXAMPLE)
    assert faults == (
        Fault('dropout', 'odom', 3.0, 3.0),
        Fault('freeze', 'imu', 4.0, 1.0),
        Fault('bias', 'imu', 2.0, math.inf, field='gyro_z', value=0.05),
        Fault('stuck', 'steering', 4.0, 1.0),
        Fault('slow', 'rear_wheel', 2.0, 5.0, tau=0.5))
    assert [f.label for f in faults] == ['dropout odom', 'freeze imu',
                                         'bias imu gyro_z +0.05 rad/s', 'stuck steering',
                                         'slow rear_wheel (tau 0.5 s)']
    assert faults[0].describe() == 'dropout odom from 3 s for 3 s'
    assert faults[2].describe() == 'bias imu gyro_z +0.05 rad/s from 2 s to the end'
    assert faults[0].end == 6.0 and faults[2].end == math.inf


@pytest.mark.parametrize('text', ['', '   ', '[]', 'null', '~'])
def test_an_empty_schedule_has_no_faults(text):
    """Empty text, an empty list or YAML null: no faults."""
    assert parse_faults(text) == ()


def test_integers_and_every_field_are_accepted():
    """Whole numbers are numbers; every documented bias field of every topic parses."""
    assert parse_faults('[{kind: stuck, actuator: front_wheel, at: 0}]') == (
        Fault('stuck', 'front_wheel', 0.0),)
    for topic, names in BIAS_FIELDS.items():
        for name in names:
            (f,) = parse_faults(f'[{{kind: bias, topic: {topic}, field: {name}, value: -1, '
                                'at: 1, duration: 2}]')
            assert (f.target, f.field, f.value) == (topic, name, -1.0)
            assert (f.at, f.duration) == (1.0, 2.0)
    assert set(BIAS_FIELDS) == set(TOPICS)
    assert {'roll', 'gyro_x', 'gyro_y', 'gyro_z'} <= set(BIAS_FIELDS['imu'])
    assert {'x', 'y', 'yaw', 'v'} <= set(BIAS_FIELDS['odom'])
    assert 'steer' in BIAS_FIELDS['encoders']


REFUSED = {
    'yaml': ('[{kind: dropout, topic: odom, at: 1.0', 'not YAML: expected'),
    'not a list': ('{kind: dropout, topic: odom, at: 1.0}', 'not a list'),
    'scalar entry': ('[dropout]', "entry 1 'dropout': not a mapping"),
    'no kind': ('[{topic: odom, at: 1.0}]', 'entry 1 {topic: odom, at: 1.0}: no kind'),
    'unknown kind': ('[{kind: dropout, topic: odom, at: 1}, {kind: jam, at: 2}]',
                     "entry 2 {kind: jam, at: 2}: unknown kind 'jam' (expected one of dropout"),
    'unknown topic': ('[{kind: freeze, topic: gps, at: 1}]',
                      "entry 1 {kind: freeze, topic: gps, at: 1}: unknown topic 'gps' "
                      '(expected one of imu, odom, encoders)'),
    'unknown actuator': ('[{kind: stuck, actuator: brake, at: 1}]',
                         "unknown actuator 'brake' (expected one of steering, front_wheel, "
                         'rear_wheel)'),
    'unknown field': ('[{kind: bias, topic: odom, field: roll, value: 1, at: 1}]',
                      "unknown field 'roll' of odom (expected one of x, y, yaw, v"),
    'key of another kind': ('[{kind: stuck, actuator: steering, at: 1, tau: 0.5}]',
                            "unknown key 'tau' for a stuck"),
    'typo': ('[{kind: dropout, topic: imu, at: 1, durtion: 2}]', "unknown key 'durtion'"),
    'missing at': ('[{kind: dropout, topic: imu}]', 'missing at'),
    'missing tau': ('[{kind: slow, actuator: steering, at: 1}]', 'missing tau'),
    'missing value': ('[{kind: bias, topic: imu, field: roll, at: 1}]', 'missing value'),
    'negative at': ('[{kind: dropout, topic: odom, at: -1.0}]', 'at must be >= 0 s, got -1'),
    'negative duration': ('[{kind: dropout, topic: odom, at: 1, duration: -2}]',
                          'duration must be > 0 s, got -2'),
    'zero duration': ('[{kind: dropout, topic: odom, at: 1, duration: 0}]',
                      'duration must be > 0 s'),
    'zero tau': ('[{kind: slow, actuator: steering, at: 1, tau: 0}]', 'tau must be > 0 s'),
    'infinite at': ('[{kind: dropout, topic: odom, at: .inf}]', 'at must be finite'),
    'text time': ('[{kind: dropout, topic: odom, at: soon}]', "at must be a number, got 'soon'"),
    'bool time': ('[{kind: dropout, topic: odom, at: true}]', 'at must be a number'),
    'nan value': ('[{kind: bias, topic: imu, field: roll, value: .nan, at: 1}]',
                  'value must be a finite number'),
}


@pytest.mark.parametrize('case', sorted(REFUSED))
def test_bad_schedules_are_refused_in_one_line_naming_the_entry(case):
    """Each bad schedule raises FaultScheduleError: one line, the entry, the problem."""
    text, words = REFUSED[case]
    with pytest.raises(FaultScheduleError) as info:
        parse_faults(text)
    message = str(info.value)
    assert '\n' not in message, message
    assert words in message, message
    assert isinstance(info.value, ValueError)


def test_which_faults_are_active_at_a_time():
    """Windows are [at, at + duration); no duration: to the end; on the stand (None): none."""
    faults = parse_faults(EXAMPLE)
    dropout, freeze, bias, stuck, slow = faults

    def at(t):
        return active_faults(faults, t)

    assert at(None) == ()
    assert at(0.0) == () and at(1.999) == ()
    assert at(2.0) == (bias, slow)
    assert at(3.0) == (dropout, bias, slow)
    assert at(4.5) == faults
    assert at(5.0) == (dropout, bias, slow)       # freeze and stuck end at 5 s
    assert at(6.0) == (bias, slow)                # the dropout's end is exclusive
    assert at(7.0) == (bias,) and at(1e6) == (bias,)
    assert not stuck.active(None) and stuck.active(4.0) and not stuck.active(5.0)


def test_sensor_mode_and_bias_offsets():
    """A dropout hides a freeze; biases add up per field; other topics are untouched."""
    faults = parse_faults('[{kind: freeze, topic: imu, at: 0}, {kind: dropout, topic: imu, '
                          'at: 1, duration: 1}, {kind: bias, topic: imu, field: gyro_z, '
                          'value: 0.05, at: 0}, {kind: bias, topic: imu, field: gyro_z, '
                          'value: 0.01, at: 0}, {kind: bias, topic: odom, field: v, '
                          'value: 0.5, at: 0}]')
    assert sensor_mode(active_faults(faults, 0.5), 'imu') == 'freeze'
    assert sensor_mode(active_faults(faults, 1.5), 'imu') == 'dropout'
    assert sensor_mode(active_faults(faults, 1.5), 'odom') == ''
    assert sensor_mode(active_faults(faults, 1.5), 'encoders') == ''
    np.testing.assert_allclose(bias_offsets(faults, 'imu')['gyro_z'], 0.06, rtol=1e-15)
    assert bias_offsets(faults, 'odom') == {'v': 0.5}
    assert bias_offsets(faults, 'encoders') == {}


def _imu(roll=0.1, pitch=0.02, yaw=0.3):
    return ImuSample(roll=roll, yaw=yaw,
                     orientation=frames.quaternion_from_roll_pitch_yaw(roll, pitch, yaw),
                     angular_velocity=np.array([0.1, 0.2, 0.3]),
                     linear_acceleration=np.array([0.0, 0.5, 9.81]),
                     orientation_covariance=(0.0,) * 9, angular_velocity_covariance=(0.0,) * 9,
                     linear_acceleration_covariance=(0.0,) * 9, pitch=pitch)


def test_biases_on_the_samples():
    """Offsets land on their field only; orientation biases rotate the quaternion too."""
    s = _imu()
    assert apply_bias('imu', s, {}) is s
    b = apply_bias('imu', s, {'gyro_z': 0.05, 'roll': 0.2, 'accel_x': -1.0})
    np.testing.assert_allclose(b.angular_velocity, [0.1, 0.2, 0.35], rtol=1e-15)
    np.testing.assert_allclose(b.linear_acceleration, [-1.0, 0.5, 9.81], rtol=1e-15)
    np.testing.assert_allclose(frames.quaternion_to_roll_pitch_yaw(b.orientation),
                               (0.3, 0.02, 0.3), atol=1e-12)
    np.testing.assert_allclose(s.angular_velocity, [0.1, 0.2, 0.3])     # a new sample
    o = OdomSample(x=1.0, y=2.0, yaw=0.5, roll=0.0, orientation=frames.quaternion_from_yaw(0.5),
                   v_x=3.0, v_y=0.1, yaw_rate=0.2, roll_rate=0.0, pose_covariance=(0.0,) * 36,
                   twist_covariance=(0.0,) * 36)
    ob = apply_bias('odom', o, {'x': 0.5, 'y': -0.5, 'yaw': 0.1, 'v': 0.25})
    assert (ob.x, ob.y, ob.v_x, ob.v_y, ob.yaw_rate) == (1.5, 1.5, 3.25, 0.1, 0.2)
    np.testing.assert_allclose(ob.orientation, frames.quaternion_from_yaw(0.6), atol=1e-15)
    e = EncoderSample(steer=0.1, steer_rate=0.0, front_angle=1.0, rear_angle=2.0,
                      front_rate=10.0, rear_rate=11.0)
    eb = apply_bias('encoders', e, {'steer': 0.02})
    np.testing.assert_allclose(eb.steer, 0.12, rtol=1e-15)
    assert (eb.front_rate, eb.rear_rate, eb.front_angle) == (10.0, 11.0, 1.0)


@pytest.mark.parametrize('tau', [0.05, 0.5, 2.0])
def test_the_lag_step_response_is_one_minus_exp(tau):
    """A unit step into a slow actuator from rest: y(n dt) = 1 - exp(-n dt / tau), exactly."""
    dt = 0.001
    (slow,) = parse_faults(f'[{{kind: slow, actuator: rear_wheel, tau: {tau}, at: 0}}]')
    state = ActuatorState(output=(0.0, 0.0, 0.0))       # at rest before the step
    n = int(round(3 * tau / dt)) + 1
    out = np.empty(n)
    for k in range(n):
        u, state = actuate((slow,), dt, (0.2, 5.0, 1.0), state)
        out[k] = u[2]
        assert u[0] == 0.2 and u[1] == 5.0              # the other actuators follow at once
    t = dt * np.arange(n)
    np.testing.assert_allclose(out, 1.0 - np.exp(-t / tau), rtol=1e-12, atol=1e-12)
    # the one-step form is the exact solution of tau y' = u - y with u held
    np.testing.assert_allclose(lag_step(0.3, 1.3, 0.1, 0.2), 1.3 - math.exp(-0.5),
                               rtol=1e-15)


def test_stuck_steering_and_wheel_then_free_then_lag_from_the_held_value():
    """Stuck: steering rate 0, a wheel at its spin rate at the start; then free; then a lag."""
    faults = parse_faults('[{kind: stuck, actuator: steering, at: 1, duration: 1}, '
                          '{kind: stuck, actuator: rear_wheel, at: 1, duration: 1}, '
                          '{kind: slow, actuator: rear_wheel, tau: 0.1, at: 1}]')
    assert ACTUATORS == ('steering', 'front_wheel', 'rear_wheel')
    dt = 0.01
    state = ActuatorState()
    u, state = actuate(active_faults(faults, 0.5), dt, (0.4, 30.0, 30.0), state, (28.0, 27.0))
    np.testing.assert_array_equal(u, [0.4, 30.0, 30.0])         # no fault: the command
    for k in range(100):                                         # [1, 2) s: stuck
        rates = (28.0, 27.0 - 0.1 * k)                           # the wheel spins down
        u, state = actuate(active_faults(faults, 1.0 + k * dt), dt, (0.4, 30.0, 35.0 + k),
                           state, rates)
        np.testing.assert_array_equal(u, [0.0, 30.0, 27.0])      # held at the first rate
    u, state = actuate(active_faults(faults, 2.0), dt, (0.4, 30.0, 40.0), state, (0.0, 0.0))
    np.testing.assert_array_equal(u, [0.4, 30.0, 27.0])         # the lag starts at 27
    u, state = actuate(active_faults(faults, 2.01), dt, (0.4, 30.0, 40.0), state)
    np.testing.assert_allclose(u[2], 27.0 + 13.0 * (1.0 - math.exp(-0.1)), rtol=1e-14)
