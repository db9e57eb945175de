"""
The controller's safety supervisor: arming, the stop, the fall, and the faults (no ROS).

A riderless bike has one safe state while it moves: balancing. Steering held or centred on a
moving bike capsizes it within a second (the capsize time constant of the pocket bike is
about 0.2 s), so every stop here keeps balancing while it brakes, and only a bike that cannot
balance any more (no roll measurement, below the balancing speed) has its steering centred.

States (:data:`STATES`; ``/diagnostics`` key ``state``, a terminal line on each change):

- ``disarmed``: nothing is commanded (the drivers' own watchdog holds the bike). The start
  state; a stop that has come to rest ends here.
- ``armed``: the operator armed it and the bike is below the engage speed (on its stand,
  being launched): steering centred, the rear wheel driven at the engage speed (faster when a
  push is faster), so the bike, steadied upright by a person or pushed off, comes up to the
  speed it balances at in a straight line. At ``v_engage`` (ground speed, from the odometry:
  a wheel spinning on the stand is no speed) it engages.
- ``engaged``: riding the reference (the EIC, the velocity field). Below ``v_drop`` (the
  controller cannot balance there) it goes back to ``armed``: steering centred, no fight.
- ``degraded``: riding on what is left: odometry lost (dead reckoning from the IMU yaw and
  the rear-wheel speed; after ``odom_loss_timeout`` straight and slow on a line from where
  the bike is, until odometry returns and it re-joins the reference), or encoders lost
  (the steer angle carried by the commanded rate; after ``encoder_loss_timeout`` a stop).
- ``stopping``: the e-stop, a disarm while moving, an actuator that does not follow, or
  encoders lost for long: balancing on the stop line (straight, braking to the lowest
  balancing speed ``v_end``), ``stop_hold_time`` at ``v_end`` for the person or the stand
  that catches the bike, then steering centred and braking to rest (``disarmed``). Without
  a roll measurement (IMU lost, frozen or inconsistent) it cannot balance: steering centred
  and braking at once.
- ``fallen``: ``|roll| > fall_roll`` (past the recoverable lean: the envelope's lean cap plus
  a margin): zero commands until disarmed.

An e-stop latches until it is released and the controller armed again. :func:`arm` and
:func:`estop` are the operator's inputs; :func:`supervise` runs once per control step and
returns the :class:`Decision` (what to command). Pure functions on frozen dataclasses.
"""

from dataclasses import dataclass, replace
import math
from typing import Optional, Tuple

__all__ = ['ACTIONS', 'arm', 'Decision', 'estop', 'Inputs', 'STATES', 'supervise',
           'SupervisorConfig', 'SupervisorState']

DISARMED, ARMED, ENGAGED, DEGRADED, STOPPING, FALLEN = (
    'disarmed', 'armed', 'engaged', 'degraded', 'stopping', 'fallen')
#: the controller's states, in the order of the docs
STATES = (DISARMED, ARMED, ENGAGED, DEGRADED, STOPPING, FALLEN)

#: what the controller commands (:attr:`Decision.action`):
#: ``idle`` nothing; ``straight`` steering centred, the wheel follows the measured speed;
#: ``brake`` steering centred, wheels braking to rest; ``ride`` the reference; ``stop`` the
#: stop line (balancing, braking to v_end); ``slow`` a straight line at v_end (odometry lost
#: for long, not latched); ``zero`` zero steer rate and wheel speed (fallen)
IDLE, STRAIGHT, BRAKE, RIDE, STOP, SLOW, ZERO = (
    'idle', 'straight', 'brake', 'ride', 'stop', 'slow', 'zero')
ACTIONS = (IDLE, STRAIGHT, BRAKE, RIDE, STOP, SLOW, ZERO)
#: the roll under which a bike counts as upright enough to be armed [rad]
ARM_ROLL = math.radians(20.0)


@dataclass(frozen=True)
class SupervisorConfig:
    """Thresholds of the supervisor (SI units)."""

    v_engage: float                 #: engage at this speed or above [m/s]; 0: at once
    v_drop: float                   #: below this while riding: steering centred [m/s]
    v_end: float                    #: the stop's lowest balancing speed [m/s]
    fall_roll: float                #: |roll| past this: fallen [rad]
    stop_hold_time: float = 5.0     #: time at v_end before braking to rest [s]
    odom_loss_timeout: float = 2.0  #: dead reckoning this long, then straight and slow [s]
    encoder_loss_timeout: float = 0.5  #: carried steer angle this long, then a stop [s]
    v_rest: float = 0.3             #: below this the bike is at rest [m/s]
    auto_arm: bool = False          #: arm at the first good sample set (simulation)

    def __post_init__(self):
        """Refuse inconsistent thresholds (each named)."""
        checks = (('v_engage', self.v_engage >= 0.0), ('v_drop', 0.0 <= self.v_drop),
                  ('v_end', self.v_end > 0.0), ('fall_roll', 0.0 < self.fall_roll < 1.6),
                  ('stop_hold_time', self.stop_hold_time >= 0.0),
                  ('odom_loss_timeout', self.odom_loss_timeout >= 0.0),
                  ('encoder_loss_timeout', self.encoder_loss_timeout >= 0.0),
                  ('v_rest', self.v_rest >= 0.0))
        for name, ok in checks:
            if not ok:
                raise ValueError(f'{name} = {getattr(self, name)!r} is out of range')


@dataclass(frozen=True)
class Inputs:
    """What the supervisor reads each step (the node's estimate and sensor health)."""

    t: float                    #: node clock [s]
    speed: float                #: estimated forward speed [m/s]
    roll: float                 #: estimated roll [rad] (either sign convention)
    imu_fault: str = ''         #: why the IMU cannot be used ('' ok)
    odom_lost: bool = False     #: odometry stale
    encoders_lost: bool = False  #: encoders stale
    actuator_fault: str = ''    #: why an actuator does not follow ('' ok)


@dataclass(frozen=True)
class SupervisorState:
    """The supervisor's memory between steps."""

    state: str = DISARMED
    reason: str = 'not armed'
    since: float = math.nan             #: node clock of the last state change [s]
    estop: bool = False                 #: an e-stop is latched
    auto_armed: bool = False            #: the auto-arm was used (once only)
    stop_latched: str = ''              #: why a stop is under way ('' none)
    stop_at_end: Optional[float] = None  #: when the stop reached v_end [s]
    braking: bool = False               #: the stop's last phase (steering centred)
    lost_since: Optional[float] = None  #: odometry or encoders stale since [s]
    disarm_requested: bool = False      #: the operator disarmed a moving bike
    action: str = 'idle'                #: the last step's action


@dataclass(frozen=True)
class Decision:
    """What to command this step."""

    action: str                 #: one of :data:`ACTIONS`
    state: str                  #: one of :data:`STATES`
    reason: str                 #: why (for the diagnostics and the terminal)
    changed: bool               #: the state, the action or the reason changed this step


def _moving(cfg: SupervisorConfig, inp: Inputs) -> bool:
    return inp.speed > cfg.v_rest


def arm(cfg: SupervisorConfig, s: SupervisorState, on: bool, inp: Optional[Inputs],
        check_lean: bool = True) -> Tuple[SupervisorState, bool, str]:
    """
    Answer an arming (``on``) or disarming request: ``(state, success, message)``.

    Arming needs sensors (``inp`` not None), a working IMU, an upright bike and no latched
    e-stop. Disarming a bike at rest disarms it; a moving one stops first (``stopping``).

    :param inp: the latest :class:`Inputs` (None: no sensor sample set yet)
    :param check_lean: refuse a bike leaning more than :data:`ARM_ROLL` (the operator's
        arm; the auto-arm of a simulated bike, which may start leaning, does not check)
    """
    t = inp.t if inp is not None else s.since
    if on:
        if s.estop:
            return s, False, 'refused: the e-stop is latched (release it, then arm)'
        if s.state in (ARMED, ENGAGED, DEGRADED):
            return s, True, f'already armed ({s.state})'
        if s.state == STOPPING:
            return s, False, f'refused: stopping ({s.reason}); arm again once disarmed'
        if inp is None:
            return s, False, 'refused: no sensor data yet (imu/data, odom, joint_states)'
        if inp.imu_fault:
            return s, False, f'refused: {inp.imu_fault}'
        if check_lean and abs(inp.roll) > ARM_ROLL:
            return s, False, (f'refused: the bike leans {math.degrees(abs(inp.roll)):.0f} deg '
                              f'(stand it up: at most {math.degrees(ARM_ROLL):.0f} deg)')
        return (replace(s, state=ARMED, reason='armed by the operator', since=t,
                        stop_latched='', stop_at_end=None, braking=False,
                        disarm_requested=False),
                True, 'armed')
    if s.state == DISARMED:
        return s, True, 'already disarmed'
    if s.state == FALLEN or inp is None or not _moving(cfg, inp):
        return replace(s, state=DISARMED, reason='disarmed by the operator', since=t,
                       stop_latched='', disarm_requested=False), True, 'disarmed'
    return (replace(s, disarm_requested=True), True,
            'disarmed: stopping (balancing while braking), then disarmed at rest')


def estop(s: SupervisorState, on: bool) -> SupervisorState:
    """Return the state after an e-stop input (``on`` latches it; off releases the latch)."""
    return replace(s, estop=bool(on))


def _to(s: SupervisorState, state: str, reason: str, t: float, **kw) -> SupervisorState:
    return replace(s, state=state, reason=reason, since=t, **kw)


def supervise(cfg: SupervisorConfig, s: SupervisorState,
              inp: Inputs) -> Tuple[SupervisorState, Decision]:
    """
    Return the new state and the :class:`Decision` of one control step.

    :param cfg: thresholds
    :param s: the state after the last step (and any operator input since)
    :param inp: this step's estimate and sensor health
    """
    n, action = _next(cfg, s, inp)
    changed = n.state != s.state or action != s.action or n.reason != s.reason
    if action != n.action:
        n = replace(n, action=action)
    return n, Decision(action, n.state, n.reason, changed)


def _next(cfg: SupervisorConfig, s: SupervisorState,
          inp: Inputs) -> Tuple[SupervisorState, str]:
    t = inp.t
    if s.state == DISARMED and cfg.auto_arm and not s.auto_armed and not s.estop:
        s2, ok, _ = arm(cfg, s, True, inp, check_lean=False)
        if ok:
            s = replace(s2, reason='armed at start (auto_arm)', auto_armed=True)
    if s.state == DISARMED:
        return s, IDLE
    if s.state == FALLEN:
        return s, ZERO
    if abs(inp.roll) > cfg.fall_roll and not inp.imu_fault:
        return _to(s, FALLEN, f'fallen: |roll| {math.degrees(abs(inp.roll)):.0f} deg past '
                              f'{math.degrees(cfg.fall_roll):.0f} deg; zero commands', t), ZERO
    # --- the causes of a latched stop
    cause = ''
    if inp.imu_fault:
        cause = inp.imu_fault + ': cannot balance without roll'
    elif s.estop:
        cause = 'e-stop'
    elif inp.actuator_fault:
        cause = inp.actuator_fault
    elif s.disarm_requested:
        cause = 'disarmed while moving'
    lost = inp.odom_lost or inp.encoders_lost
    lost_since = (s.lost_since if s.lost_since is not None else t) if lost else None
    if (inp.encoders_lost and not cause and s.state in (ENGAGED, DEGRADED)
            and t - lost_since >= cfg.encoder_loss_timeout):
        cause = f'encoders lost for {t - lost_since:.1f} s'
    if cause and not s.stop_latched:
        s = _to(s, STOPPING, cause, t, stop_latched=cause, stop_at_end=None, braking=False)
    if s.stop_latched:
        if s.state != STOPPING:
            s = _to(s, STOPPING, s.stop_latched, t)
        if inp.imu_fault or s.state == ARMED:
            s = replace(s, braking=True)
        if not _moving(cfg, inp):                   # at rest: the stop is over
            return _to(s, DISARMED, f'stopped ({s.stop_latched}); disarmed', t,
                       stop_latched='', braking=False, disarm_requested=False,
                       lost_since=None), IDLE
        if s.braking or inp.speed < cfg.v_drop:
            if not s.braking:
                s = replace(s, braking=True, reason=s.stop_latched + '; below the balancing '
                            'speed: steering centred, braking to rest')
            return s, BRAKE
        at_end = s.stop_at_end
        if at_end is None and inp.speed <= 1.05 * cfg.v_end:
            s = replace(s, stop_at_end=t, reason=s.stop_latched + f'; at {cfg.v_end:.2f} m/s, '
                        f'straight, for {cfg.stop_hold_time:g} s (catch the bike)')
            at_end = t
        if at_end is not None and t - at_end >= cfg.stop_hold_time:
            return replace(s, braking=True, reason=s.stop_latched + '; steering centred, '
                           'braking to rest'), BRAKE
        return s, STOP
    # --- no stop: armed, engaged or degraded
    if s.state == ARMED:
        if inp.speed >= cfg.v_engage:
            s = _to(s, ENGAGED, f'engaged at {inp.speed:.2f} m/s', t)
        else:
            return s, STRAIGHT
    elif inp.speed < cfg.v_drop:
        return _to(s, ARMED, f'below the balancing speed ({inp.speed:.2f} < '
                             f'{cfg.v_drop:.2f} m/s): steering centred', t,
                   lost_since=None), STRAIGHT
    if lost:
        what = ' and '.join(w for w, f in (('odometry', inp.odom_lost),
                                           ('encoders', inp.encoders_lost)) if f)
        if inp.odom_lost and not inp.encoders_lost and t - lost_since >= cfg.odom_loss_timeout:
            reason = (f'{what} lost for {t - lost_since:.1f} s: straight and slow, re-joins '
                      'when it returns')
            if s.state != DEGRADED or not s.reason.startswith(f'{what} lost for'):
                s = _to(s, DEGRADED, reason, t)
            return replace(s, lost_since=lost_since), SLOW
        if s.state != DEGRADED:
            how = ('dead reckoning on the IMU and the rear wheel' if inp.odom_lost
                   else 'steer angle carried by the command')
            s = _to(s, DEGRADED, f'{what} lost: balancing, {how}', t)
        return replace(s, lost_since=lost_since), RIDE
    if s.state == DEGRADED:
        s = _to(s, ENGAGED, 'sensors back: re-joined the reference', t)
    return (replace(s, lost_since=None) if s.lost_since is not None else s), RIDE
