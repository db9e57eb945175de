"""
Inner loops of the multibody plant: steering servo and wheel-speed loops (no ROS, pure).

``/moto/command`` carries a steering-rate command and two wheel-speed commands, as on the real
bike. The multibody plant (:mod:`moto_dynamics.multibody.model`) takes torques
``u = [tau_r, tau_D, tau_Bf, tau_Br]`` [N m]. These loops sit between the two, as the
embedded controllers of a real bike do. They run at the plant step ``dt`` (1 kHz by default)
with a zero-order hold: each plant step reads the measured steer angle and rate and the wheel
spin rates relative to their carriers (the encoders of the bike, noise-free: the inner loops
are not the subject of the sensor model), and holds the torques for that step.

Steering servo (a position servo on the integrated rate command, with rate feedback):

- reference ``delta_ref += rate_cmd dt``, clamped to ``[-steer_max, steer_max]`` and to
  ``delta +- steer_torque_max / steer_kp`` (anti-windup: the reference never runs further
  ahead of the steer than the servo can pull);
- ``tau_r = steer_kp (delta_ref - delta) + steer_kd (rate_cmd - delta_dot)``, limited to
  ``|tau_r| <= steer_torque_max``.

Wheel-speed loops (spin rates relative to the fork and the swing arm, positive rolling forward):

- rear: a PI loop on ``e = omega_r_cmd - omega_r``, ``T = wheel_kp e + wheel_ki I``. ``T >= 0``
  is a drive torque (limited to ``drive_torque_max``), ``T < 0`` a rear brake torque (limited to
  ``rear_brake_max``). The integrator stops while the output saturates in the direction of the
  error (conditional integration) and is limited to the torque range.
- front: brake only. ``tau_Bf = front_brake_kp max(omega_f - omega_f_cmd, 0)``, limited to
  ``front_brake_max``: commanding more than the free-rolling speed leaves the front wheel free.
  With ``front_passive`` (no front brake: the pocket bike) ``tau_Bf = 0`` always and the front
  command is ignored: the wheel spins freely on its own inertia, driven by its tyre's
  longitudinal force (the plant's wheel-spin DoF and tyre relaxation).

Signs are the plant's ISO ones, which coincide with ROS (REP 103) for these quantities: steer
and steer torque positive to the left (about the steering axis, up), wheel spin positive
rolling forward. Brake torques are magnitudes (the plant makes them oppose the spin).

The gains are documented estimates, not measurements (see :class:`ActuatorParams`).
"""

from dataclasses import dataclass, field, fields
import math

__all__ = ['ActuatorParams', 'ServoState', 'steering_servo', 'WheelLoopState',
           'wheel_speed_loops', 'InnerLoops']


def _p(default: float, unit: str, doc: str):
    """Return a dataclass field with the unit and meaning of a loop parameter."""
    return field(default=default, metadata={'unit': unit, 'doc': doc})


@dataclass(frozen=True)
class ActuatorParams:
    """
    Inner-loop gains and limits (documented estimates).

    Steering: the steer-axis inertia of the paper's front assembly is ``M[delta, delta]`` =
    0.763 kg m^2 (mass matrix at trim). ``steer_kp`` = 2000 N m/rad and the limit 60 N m are
    the Lagrangian plant's servo values (``K_servo_p``, ``tau_s_max`` of table1_racing);
    ``steer_kd`` = 75 N m s/rad makes the loop about critically damped on that inertia
    (``2 sqrt(kp J)`` = 78 N m s/rad, with the 6.9 N m s/rad steering damper on top):
    natural frequency 51 rad/s (8 Hz), comparable to the Lagrangian servo's 20 ms lag. The
    discrete loop is far from its stability limit (``kd dt / J`` = 0.1).

    Wheels: the loops must hold a wheel speed, i.e. a tyre slip, against the tyre: at the wheel
    the tyre acts as a damper of about ``C_kappa rho^2 / v`` = 260 N m s/rad at 8.5 m/s
    (``C_kappa`` = 25.9 F_z). ``wheel_kp`` = 300 N m s/rad (``kp dt / J_wheel`` = 0.47 on the
    0.638 kg m^2 rear wheel: well inside the discrete stability limit) and ``wheel_ki`` = 6000
    N m/rad (integral time 50 ms, the Lagrangian plant's ``tau_wheel``) reach 80 % of a 7 %
    braking slip command in 0.1 s and all of it in 0.3 s at 8 m/s (a first design with 60 N m
    s/rad, sized on the vehicle's inertia, reached only 20 % of the commanded slip: see
    docs/multibody.md, figure-8). Drive and brake limits: 600 N m drive (a litre bike's
    first-gear wheel torque is of order 1000 N m), 600 N m rear brake (Sec. 5.1's rear
    scenario), 1200 N m front brake (about 0.9 g on this bike). Front brake gain 300 N m s/rad
    of overspeed, as the rear.
    """

    dt: float = _p(0.001, 's', 'loop period (the plant step; zero-order hold)')
    steer_kp: float = _p(2000.0, 'N m/rad', 'servo torque per steer-angle error')
    steer_kd: float = _p(75.0, 'N m s/rad', 'servo torque per steer-rate error')
    steer_torque_max: float = _p(60.0, 'N m', 'servo torque limit')
    steer_max: float = _p(math.radians(35.0), 'rad', 'limit of the steer reference')
    steer_rate_max: float = _p(3.0, 'rad/s', 'steer-rate command limit')
    wheel_kp: float = _p(300.0, 'N m s/rad', 'rear loop torque per wheel-speed error')
    wheel_ki: float = _p(6000.0, 'N m/rad', 'rear loop integral gain')
    drive_torque_max: float = _p(600.0, 'N m', 'drive torque limit (rear)')
    rear_brake_max: float = _p(600.0, 'N m', 'rear brake torque limit')
    front_brake_kp: float = _p(300.0, 'N m s/rad', 'front brake torque per overspeed')
    front_brake_max: float = _p(1200.0, 'N m', 'front brake torque limit')
    omega_max: float = _p(250.0, 'rad/s', 'wheel-speed command limit')
    front_passive: bool = field(default=False, metadata={
        'unit': '1', 'doc': 'no front brake: the front wheel rolls freely', 'flag': True})

    def __post_init__(self):
        """Check that every value is finite and positive (the gains may not be negative)."""
        for f in fields(self):
            v = getattr(self, f.name)
            if f.metadata.get('flag'):
                if not isinstance(v, bool):
                    raise ValueError(f'{f.name}: expected true or false, got {v!r}')
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ValueError(f'{f.name}: expected a number, got {type(v).__name__}')
            v = float(v)
            if not math.isfinite(v) or v < 0.0 or (v == 0.0 and f.name in (
                    'dt', 'steer_kp', 'steer_torque_max', 'steer_max', 'omega_max')):
                raise ValueError(f'{f.name} = {v} [{f.metadata["unit"]}] must be finite and '
                                 'positive')
            object.__setattr__(self, f.name, v)


@dataclass(frozen=True)
class ServoState:
    """State of the steering servo: the integrated reference [rad]."""

    delta_ref: float = 0.0


def _clamp(v: float, lo: float, hi: float) -> float:
    """Return ``v`` limited to ``[lo, hi]``."""
    return min(max(v, lo), hi)


def steering_servo(state: ServoState, rate_cmd: float, delta: float, delta_dot: float,
                   ap: ActuatorParams) -> tuple:
    """
    Advance the servo one loop period; return ``(new_state, tau_r)``.

    :param state: servo state before the period
    :param rate_cmd: steer-rate command, positive left [rad/s]
    :param delta: measured steer angle [rad]
    :param delta_dot: measured steer rate [rad/s]
    :param ap: gains and limits
    :return: the new state and the steer torque for this period [N m]
    """
    rate_cmd = _clamp(rate_cmd, -ap.steer_rate_max, ap.steer_rate_max)
    window = ap.steer_torque_max / ap.steer_kp
    ref = state.delta_ref + rate_cmd * ap.dt
    ref = _clamp(ref, delta - window, delta + window)
    ref = _clamp(ref, -ap.steer_max, ap.steer_max)
    tau = ap.steer_kp * (ref - delta) + ap.steer_kd * (rate_cmd - delta_dot)
    tau = _clamp(tau, -ap.steer_torque_max, ap.steer_torque_max)
    return ServoState(ref), tau


@dataclass(frozen=True)
class WheelLoopState:
    """State of the rear wheel-speed loop: its integral term [N m]."""

    integral: float = 0.0


def wheel_speed_loops(state: WheelLoopState, omega_f_cmd: float, omega_r_cmd: float,
                      omega_f: float, omega_r: float, ap: ActuatorParams) -> tuple:
    """
    Advance the wheel-speed loops one period; return ``(new_state, tau_D, tau_Bf, tau_Br)``.

    :param state: loop state before the period
    :param omega_f_cmd: front wheel-speed command [rad/s] (brake only)
    :param omega_r_cmd: rear wheel-speed command [rad/s]
    :param omega_f: front spin relative to the fork [rad/s]
    :param omega_r: rear spin relative to the swing arm [rad/s]
    :param ap: gains and limits
    :return: the new state, the drive torque and the brake torque magnitudes [N m]
    """
    omega_f_cmd = _clamp(omega_f_cmd, 0.0, ap.omega_max)
    omega_r_cmd = _clamp(omega_r_cmd, 0.0, ap.omega_max)
    e = omega_r_cmd - omega_r
    lo, hi = -ap.rear_brake_max, ap.drive_torque_max
    raw = ap.wheel_kp * e + state.integral
    integral = state.integral
    if not ((raw >= hi and e > 0.0) or (raw <= lo and e < 0.0)):
        integral = _clamp(integral + ap.wheel_ki * e * ap.dt, lo, hi)
    t = _clamp(ap.wheel_kp * e + integral, lo, hi)
    tau_d = max(t, 0.0)
    tau_br = max(-t, 0.0)
    tau_bf = 0.0
    if not ap.front_passive:
        tau_bf = _clamp(ap.front_brake_kp * (omega_f - omega_f_cmd), 0.0, ap.front_brake_max)
    return WheelLoopState(integral), tau_d, tau_bf, tau_br


class InnerLoops:
    """Both loops with their state: one call per plant step."""

    def __init__(self, ap: ActuatorParams = ActuatorParams(), delta0: float = 0.0,
                 drive0: float = 0.0):
        """
        Create the loops.

        :param ap: gains and limits
        :param delta0: initial steer reference [rad] (the steer angle at the start)
        :param drive0: initial integral term [N m] (e.g. a trim drive torque)
        """
        self.ap = ap
        self.reset(delta0, drive0)

    def reset(self, delta0: float = 0.0, drive0: float = 0.0) -> None:
        """Restart from the steer reference ``delta0`` [rad] and the integral ``drive0``."""
        self.servo = ServoState(float(delta0))
        self.wheels = WheelLoopState(float(drive0))

    def torques(self, cmd, delta: float, delta_dot: float, omega_f: float,
                omega_r: float) -> tuple:
        """
        Return ``(tau_r, tau_D, tau_Bf, tau_Br)`` [N m] for one step and advance the loops.

        :param cmd: ``(steer_rate, omega_f, omega_r)`` command (ROS signs = ISO here)
        :param delta: steer angle [rad]
        :param delta_dot: steer rate [rad/s]
        :param omega_f: front spin relative to the fork [rad/s]
        :param omega_r: rear spin relative to the swing arm [rad/s]
        """
        self.servo, tau_r = steering_servo(self.servo, float(cmd[0]), delta, delta_dot, self.ap)
        self.wheels, tau_d, tau_bf, tau_br = wheel_speed_loops(
            self.wheels, float(cmd[1]), float(cmd[2]), omega_f, omega_r, self.ap)
        return tau_r, tau_d, tau_bf, tau_br
