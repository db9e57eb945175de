"""
The driver emulator's fault schedule: parse it, say what is active, apply it (no ROS).

``driver_emulator`` injects the faults of a real bike's drivers and actuators from one string
parameter, ``faults``: a YAML flow list of mappings, one fault each, for example::

    faults: "[{kind: dropout, topic: odom, at: 3.0, duration: 3.0},
              {kind: freeze, topic: imu, at: 4.0, duration: 1.0},
              {kind: bias, topic: imu, field: gyro_z, value: 0.05, at: 2.0},
              {kind: stuck, actuator: steering, at: 4.0, duration: 1.0},
              {kind: slow, actuator: rear_wheel, tau: 0.5, at: 2.0, duration: 5.0}]"

Every entry has ``kind``, ``at`` [s] (plant time since the stand released the bike, >= 0)
and optionally ``duration`` [s] (> 0; absent: to the end of the run). A fault is active for
``at <= t < at + duration``. The kinds and their own keys (all required):

- ``dropout``, ``topic``: the driver publishes nothing on that topic.
- ``freeze``, ``topic``: a hung driver: the payload of the last sample before the fault is
  republished at the topic's rate with fresh, advancing stamps.
- ``bias``, ``topic``, ``field``, ``value``: a constant offset ``value`` added to one field
  of the topic's samples (:data:`BIAS_FIELDS`, units :data:`FIELD_UNITS`).
- ``stuck``, ``actuator``: the actuator ignores the commands: the steering rate is 0 (the
  steering stays where it is), a wheel-speed command is held at the wheel's spin rate when
  the fault starts.
- ``slow``, ``actuator``, ``tau``: the actuator follows the command through an extra
  first-order lag of time constant ``tau`` [s] (> 0), exact for a command held over each
  plant step (:func:`lag_step`).

Topics (:data:`TOPICS`): ``imu`` (``imu/data``), ``odom``, ``encoders`` (``joint_states``);
the ``ground_truth/*`` topics are never faulted. Actuators (:data:`ACTUATORS`, the
``moto/command`` joint names): ``steering``, ``front_wheel``, ``rear_wheel``. Overlapping
faults: a dropout hides a freeze, biases on one field add up, a stuck actuator ignores a lag
(the lag restarts from the held value when the stuck fault ends), of two lags the slower acts.

Bad input (a YAML error, an entry that is not a mapping, an unknown kind, topic, actuator,
field or key, a missing key, a negative or non-finite time) raises :class:`FaultScheduleError`,
one line naming the entry (``entry 2 {kind: bias, ...}: ...``; entries count from 1).

Everything here is a pure function of frozen dataclasses: :func:`parse_faults`,
:func:`active_faults`, :func:`sensor_mode`, :func:`bias_offsets`, :func:`apply_bias`,
:func:`actuate` (with its memory :class:`ActuatorState`), :func:`lag_step`.
"""

from dataclasses import dataclass, replace
import math

from moto_dynamics import frames
from moto_dynamics.sensors import EncoderSample, ImuSample, OdomSample
import numpy as np
import yaml

__all__ = ['ACTUATORS', 'ActuatorState', 'actuate', 'active_faults', 'apply_bias',
           'BIAS_FIELDS', 'bias_offsets', 'Fault', 'FaultScheduleError', 'FIELD_UNITS', 'KINDS',
           'lag_step', 'parse_faults', 'sensor_mode', 'TOPICS']

#: Fault kinds: sensor faults (``topic``), then actuator faults (``actuator``).
KINDS = ('dropout', 'freeze', 'bias', 'stuck', 'slow')
#: Sensor topics a fault can name (the emulator's sensor names).
TOPICS = ('imu', 'odom', 'encoders')
#: Actuators, in the order of the command triple (``moto_dynamics.simulator.COMMAND_NAMES``).
ACTUATORS = ('steering', 'front_wheel', 'rear_wheel')
#: Fields a ``bias`` can offset, per topic.
BIAS_FIELDS = {
    'imu': ('roll', 'yaw', 'gyro_x', 'gyro_y', 'gyro_z', 'accel_x', 'accel_y', 'accel_z'),
    'odom': ('x', 'y', 'yaw', 'v', 'yaw_rate'),
    'encoders': ('steer', 'steer_rate', 'front_rate', 'rear_rate'),
}
#: Unit of each bias field (of its ``value``).
FIELD_UNITS = {'roll': 'rad', 'yaw': 'rad', 'gyro_x': 'rad/s', 'gyro_y': 'rad/s',
               'gyro_z': 'rad/s', 'accel_x': 'm/s^2', 'accel_y': 'm/s^2', 'accel_z': 'm/s^2',
               'x': 'm', 'y': 'm', 'v': 'm/s', 'yaw_rate': 'rad/s', 'steer': 'rad',
               'steer_rate': 'rad/s', 'front_rate': 'rad/s', 'rear_rate': 'rad/s'}

_COMMON_KEYS = ('kind', 'at', 'duration')
#: the keys of each kind besides kind, at and duration (all required)
_KIND_KEYS = {'dropout': ('topic',), 'freeze': ('topic',), 'bias': ('topic', 'field', 'value'),
              'stuck': ('actuator',), 'slow': ('actuator', 'tau')}
_SENSOR_KINDS = ('dropout', 'freeze', 'bias')


class FaultScheduleError(ValueError):
    """The ``faults`` schedule is invalid; the one-line message names the entry."""


@dataclass(frozen=True)
class Fault:
    """One scheduled fault (see the module docstring for the kinds)."""

    kind: str                       #: one of :data:`KINDS`
    target: str                     #: the topic (:data:`TOPICS`) or actuator (:data:`ACTUATORS`)
    at: float                       #: start, plant time since the stand released the bike [s]
    duration: float = math.inf      #: how long it lasts [s]; inf: to the end
    field: str = ''                 #: bias: the field offset (:data:`BIAS_FIELDS`)
    value: float = 0.0              #: bias: the offset [unit of the field, FIELD_UNITS]
    tau: float = 0.0                #: slow: time constant of the extra lag [s]

    @property
    def end(self) -> float:
        """Return the plant time since release at which the fault ends [s] (inf: never)."""
        return self.at + self.duration

    def active(self, t) -> bool:
        """
        Return True while the fault acts.

        :param t: plant time since the stand released the bike [s]; None: not released
        """
        return t is not None and self.at <= t < self.end

    @property
    def label(self) -> str:
        """Return a short name, e.g. ``bias imu gyro_z +0.05 rad/s``, ``stuck steering``."""
        if self.kind == 'bias':
            return f'bias {self.target} {self.field} {self.value:+g} {FIELD_UNITS[self.field]}'
        if self.kind == 'slow':
            return f'slow {self.target} (tau {self.tau:g} s)'
        return f'{self.kind} {self.target}'

    def describe(self) -> str:
        """Return the label with its window, e.g. ``dropout odom from 3 s for 3 s``."""
        span = f'for {self.duration:g} s' if math.isfinite(self.duration) else 'to the end'
        return f'{self.label} from {self.at:g} s {span}'


def _render(entry) -> str:
    """Return an entry as it would be written in the flow list (for messages)."""
    if isinstance(entry, dict):
        return '{' + ', '.join(f'{k}: {v}' for k, v in entry.items()) + '}'
    return repr(entry)


def _yaml_problem(exc: yaml.YAMLError) -> str:
    """Return a YAML error in one line: the problem and where (column of the one line)."""
    problem, mark = getattr(exc, 'problem', None), getattr(exc, 'problem_mark', None)
    if not problem:
        return ' '.join(str(exc).split())
    where = f' (line {mark.line + 1}, column {mark.column + 1})' if mark is not None else ''
    return f'{problem}{where}'


def _number(entry: dict, key: str, where: str, positive: bool) -> float:
    """Return ``entry[key]`` as a finite float, >= 0 (``positive``: > 0)."""
    value = entry[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise FaultScheduleError(f'{where}: {key} must be a number, got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise FaultScheduleError(f'{where}: {key} must be finite, got {value!r}')
    if positive and not value > 0.0:
        raise FaultScheduleError(f'{where}: {key} must be > 0 s, got {value:g}')
    if value < 0.0:
        raise FaultScheduleError(f'{where}: {key} must be >= 0 s, got {value:g}')
    return value


def _choice(entry: dict, key: str, choices, where: str, of: str = '') -> str:
    """Return ``entry[key]`` if it is one of ``choices`` (``of``: whose, for the message)."""
    value = entry[key]
    if value not in choices:
        raise FaultScheduleError(f'{where}: unknown {key} {value!r}{of} (expected one of '
                                 f'{", ".join(choices)})')
    return value


def _parse_entry(entry, number: int) -> Fault:
    """Return the :class:`Fault` of one schedule entry (``number`` counts from 1)."""
    where = f'entry {number} {_render(entry)}'
    if not isinstance(entry, dict):
        raise FaultScheduleError(f'{where}: not a mapping {{kind: ..., at: ..., ...}}')
    if 'kind' not in entry:
        raise FaultScheduleError(f'{where}: no kind (one of {", ".join(KINDS)})')
    kind = _choice(entry, 'kind', KINDS, where)
    allowed = _COMMON_KEYS + _KIND_KEYS[kind]
    unknown = [str(k) for k in entry if k not in allowed]
    if unknown:
        raise FaultScheduleError(f'{where}: unknown key {unknown[0]!r} for a {kind} (keys: '
                                 f'{", ".join(allowed)})')
    missing = [k for k in ('at',) + _KIND_KEYS[kind] if k not in entry]
    if missing:
        raise FaultScheduleError(f'{where}: missing {", ".join(missing)}')
    at = _number(entry, 'at', where, positive=False)
    duration = _number(entry, 'duration', where, positive=True) if 'duration' in entry \
        else math.inf
    if kind in _SENSOR_KINDS:
        target = _choice(entry, 'topic', TOPICS, where)
    else:
        target = _choice(entry, 'actuator', ACTUATORS, where)
    if kind == 'bias':
        field = _choice(entry, 'field', BIAS_FIELDS[target], where, f' of {target}')
        value = entry['value']
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise FaultScheduleError(f'{where}: value must be a finite number, got {value!r}')
        return Fault(kind, target, at, duration, field=field, value=float(value))
    if kind == 'slow':
        return Fault(kind, target, at, duration, tau=_number(entry, 'tau', where, True))
    return Fault(kind, target, at, duration)


def parse_faults(text: str) -> tuple:
    """
    Return the :class:`Fault` tuple of a ``faults`` schedule, in its order.

    :param text: a YAML flow list of mappings; empty (or ``[]``): no faults
    :raises FaultScheduleError: one line naming the bad entry (or the YAML problem)
    """
    if not text.strip():
        return ()
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise FaultScheduleError(f'not YAML: {_yaml_problem(exc)}') from None
    if data is None:
        return ()
    if not isinstance(data, list):
        raise FaultScheduleError(f'not a list [{{kind: ..., at: ...}}, ...]: {_render(data)}')
    return tuple(_parse_entry(entry, i) for i, entry in enumerate(data, start=1))


def active_faults(faults, t) -> tuple:
    """
    Return the faults of ``faults`` active at ``t``, in schedule order.

    :param faults: :class:`Fault` sequence
    :param t: plant time since the stand released the bike [s]; None (on the stand): none
    """
    if t is None:
        return ()
    return tuple(f for f in faults if f.active(t))


def sensor_mode(active, topic: str) -> str:
    """
    Return what the active faults do to a topic's publication.

    :param active: the active faults (:func:`active_faults`)
    :param topic: one of :data:`TOPICS`
    :returns: ``'dropout'`` (publish nothing), ``'freeze'`` (republish the last payload), or
        ``''`` (publish the new sample, with :func:`bias_offsets`)
    """
    kinds = {f.kind for f in active if f.target == topic}
    if 'dropout' in kinds:
        return 'dropout'
    if 'freeze' in kinds:
        return 'freeze'
    return ''


def bias_offsets(active, topic: str) -> dict:
    """Return ``{field: offset}`` of the active biases on ``topic`` (summed per field)."""
    out = {}
    for f in active:
        if f.kind == 'bias' and f.target == topic:
            out[f.field] = out.get(f.field, 0.0) + f.value
    return out


def apply_bias(topic: str, sample, offsets: dict):
    """
    Return ``sample`` with the offsets added (a new sample; no offsets: ``sample`` itself).

    Orientation biases (``roll``, ``yaw``) also rotate the quaternion, which is rebuilt from
    the biased angles as the sensor model builds it (:mod:`moto_dynamics.sensors`).

    :param topic: one of :data:`TOPICS`
    :param sample: :class:`~moto_dynamics.sensors.ImuSample` (``imu``),
        :class:`~moto_dynamics.sensors.OdomSample` (``odom``) or
        :class:`~moto_dynamics.sensors.EncoderSample` (``encoders``)
    :param offsets: ``{field: offset}`` (:func:`bias_offsets`)
    """
    if not offsets:
        return sample
    o = offsets.get
    if topic == 'imu':
        s: ImuSample = sample
        roll, yaw = s.roll + o('roll', 0.0), s.yaw + o('yaw', 0.0)
        gyro = np.array([o('gyro_x', 0.0), o('gyro_y', 0.0), o('gyro_z', 0.0)])
        accel = np.array([o('accel_x', 0.0), o('accel_y', 0.0), o('accel_z', 0.0)])
        return replace(s, roll=roll, yaw=yaw,
                       orientation=frames.quaternion_from_roll_pitch_yaw(roll, s.pitch, yaw),
                       angular_velocity=np.asarray(s.angular_velocity) + gyro,
                       linear_acceleration=np.asarray(s.linear_acceleration) + accel)
    if topic == 'odom':
        s: OdomSample = sample
        yaw = s.yaw + o('yaw', 0.0)
        return replace(s, x=s.x + o('x', 0.0), y=s.y + o('y', 0.0), yaw=yaw,
                       orientation=frames.quaternion_from_roll_yaw(s.roll, yaw),
                       v_x=s.v_x + o('v', 0.0), yaw_rate=s.yaw_rate + o('yaw_rate', 0.0))
    s: EncoderSample = sample
    return replace(s, steer=s.steer + o('steer', 0.0),
                   steer_rate=s.steer_rate + o('steer_rate', 0.0),
                   front_rate=s.front_rate + o('front_rate', 0.0),
                   rear_rate=s.rear_rate + o('rear_rate', 0.0))


def lag_step(y: float, u: float, dt: float, tau: float) -> float:
    """
    Return the first-order lag ``tau y' = u - y`` after ``dt`` with ``u`` held.

    ``y(t + dt) = y + (1 - exp(-dt / tau)) (u - y)``: exact for a command held over the
    step, so a unit step from 0 gives ``1 - exp(-n dt / tau)`` after ``n`` steps.

    :param y: lag output now [unit of u]
    :param u: command held over the step
    :param dt: step [s]
    :param tau: time constant [s], > 0
    """
    return y + (1.0 - math.exp(-dt / tau)) * (u - y)


@dataclass(frozen=True)
class ActuatorState:
    """What the actuator faults remember between plant steps (one entry per actuator)."""

    #: the command triple the actuators got in the last step (None: none yet)
    output: tuple = None
    #: per actuator: the value a stuck fault holds (None: not stuck)
    stuck: tuple = (None, None, None)
    #: per actuator: the lag output at the start of the next step (None: no lag)
    lag: tuple = (None, None, None)


def actuate(active, dt: float, command, state: ActuatorState = ActuatorState(),
            wheel_rates=(0.0, 0.0)) -> tuple:
    """
    Return what the actuators do with ``command`` over one plant step, and the new memory.

    Per actuator (:data:`ACTUATORS` order): stuck (the steering rate 0; a wheel-speed command
    held at the wheel's spin rate when the fault started), else slow (the lag output at the
    start of the step, which then moves towards the command by :func:`lag_step`; a lag starts
    from the last output), else the command itself.

    :param active: the faults active during the step (:func:`active_faults`)
    :param dt: plant step [s]
    :param command: command triple ``(steer rate [rad/s], front, rear wheel speed [rad/s])``
    :param state: the memory returned by the previous call
    :param wheel_rates: wheel spin rates ``(front, rear)`` now [rad/s] (held by a new stuck
        wheel fault)
    :returns: ``(output triple as a numpy array, new ActuatorState)``
    """
    u = [float(c) for c in command]
    last = state.output if state.output is not None else tuple(u)
    out, stuck, lag = list(u), [None] * 3, [None] * 3
    for i, name in enumerate(ACTUATORS):
        kinds = [f for f in active if f.target == name and f.kind in ('stuck', 'slow')]
        if any(f.kind == 'stuck' for f in kinds):
            held = state.stuck[i]
            if held is None:
                held = 0.0 if i == 0 else float(wheel_rates[i - 1])
            out[i] = stuck[i] = held
        elif kinds:
            tau = max(f.tau for f in kinds)
            y = state.lag[i] if state.lag[i] is not None else last[i]
            out[i] = y
            lag[i] = lag_step(y, u[i], dt, tau)
    return np.array(out), ActuatorState(tuple(out), tuple(stuck), tuple(lag))
