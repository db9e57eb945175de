"""
Sensor and actuator health of a real bike, from its own streams (no ROS).

- :class:`ImuMonitor`, per IMU sample: a **frozen** IMU (a hung driver republishing its last
  payload with fresh stamps: ``freeze_samples`` identical payloads in a row while the bike
  moves; real sensor noise never repeats a payload), the **roll against the integrated
  gyro** (a complementary estimate ``phi_g`` integrates the roll rate ``w_x`` and is pulled
  to the measured roll with the time constant ``t_c``; a residual past ``roll_tolerance`` on
  ``persist`` samples in a row means the orientation and the gyro disagree), the **gyro
  against the odometry yaw rate** (:meth:`ImuMonitor.odometry`; a difference past
  ``yaw_rate_tolerance`` for ``yaw_rate_time``), and **jumps** (a roll step that the gyro
  cannot explain, ``jump`` or more in one sample: flagged, not a fault by itself).
- :class:`ActuatorMonitor`, per control step: the **steering** encoder against the commanded
  steer rate (the command through the servo's lag ``tau_steer`` and rate limit, integrated
  and pulled to the measured angle with ``t_c``: a stuck servo leaves a residual of about
  ``rate x t_c``) and the **rear wheel** speed against its command (through the wheel loop's
  lag ``tau_wheel``). A residual past its tolerance for ``persist_time`` is a fault.

Signs: any, as long as the command and the measurement share them. Units SI.
"""

from dataclasses import dataclass
from typing import Optional

__all__ = ['ActuatorMonitor', 'ActuatorMonitorConfig', 'ImuMonitor', 'ImuMonitorConfig']


@dataclass(frozen=True)
class ImuMonitorConfig:
    """Thresholds of :class:`ImuMonitor`."""

    freeze_samples: int = 5             #: identical payloads in a row: frozen [1]
    t_c: float = 0.5                    #: roll complementary time constant [s]
    roll_tolerance: float = 0.12        #: roll vs integrated gyro [rad]
    persist: int = 3                    #: samples in a row past the roll tolerance [1]
    jump: float = 0.15                  #: a roll step the gyro does not explain [rad]
    yaw_rate_tolerance: float = 0.5     #: gyro vs odometry yaw rate [rad/s]
    yaw_rate_time: float = 0.5          #: for this long [s]


class ImuMonitor:
    """Frozen payloads, roll against gyro, gyro against odometry (see the module)."""

    def __init__(self, cfg: ImuMonitorConfig = ImuMonitorConfig()):
        """Start with no history."""
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        """Forget the history (a new epoch, a re-armed controller)."""
        self._payload = None
        self._same = 0
        self._k = None                  # stamp of the last sample [ns]
        self._phi_g = None
        self._roll = 0.0                # the last roll [rad]
        self._over = 0
        self._yaw_since = None
        self.fault = ''                 #: why the IMU cannot be used ('' ok)
        self.jumps = 0                  #: roll jumps flagged [1]
        self.last_jump = ''             #: the last one, described

    def sample(self, k: int, payload: tuple, roll: float, w_x: float,
               moving: bool) -> Optional[str]:
        """
        Take one IMU sample; return a jump's description when the roll jumped, else None.

        :param k: its stamp [ns]
        :param payload: the whole payload (orientation, rates, accelerations) as a tuple
        :param roll: its roll [rad]
        :param w_x: its roll rate [rad/s]
        :param moving: the bike moves (a bike at rest on a noise-free stand may repeat)
        """
        cfg = self.cfg
        jump = None
        if self._k is not None and k > self._k:
            dt = (k - self._k) * 1e-9
            self._same = self._same + 1 if payload == self._payload else 0
            if self._same + 1 >= cfg.freeze_samples and moving:
                self.fault = (f'imu/data frozen: {self._same + 1} identical samples with '
                              'advancing stamps')
            predicted = self._phi_g + w_x * dt
            r = roll - predicted
            if abs(roll - self._roll) >= cfg.jump and abs(roll - self._roll) > 3.0 * abs(
                    w_x) * dt + 0.5 * cfg.jump:
                self.jumps += 1
                jump = self.last_jump = (f'imu/data roll jumped {roll - self._roll:+.3f} rad '
                                         'in one sample (the gyro says '
                                         f'{w_x * dt:+.3f} rad)')
                predicted = roll            # a thaw or a re-initialised filter: re-base
                r = 0.0
            self._over = self._over + 1 if abs(r) > cfg.roll_tolerance else 0
            if self._over >= cfg.persist and not self.fault:
                self.fault = (f'imu/data roll and gyro disagree by {r:+.3f} rad (the roll '
                              'does not follow the integrated roll rate)')
            self._phi_g = predicted + min(dt / cfg.t_c, 1.0) * (roll - predicted)
        elif self._k is None:
            self._phi_g = roll
        if k != self._k:
            self._payload, self._k, self._roll = payload, k, roll
        return jump

    def odometry(self, t: float, yaw_rate_imu: float, yaw_rate_odom: float) -> None:
        """
        Compare the gyro's yaw rate with the odometry's (a fresh odometry sample).

        :param t: node clock [s]
        :param yaw_rate_imu: from the gyro (Euler rates) [rad/s]
        :param yaw_rate_odom: from the odometry twist [rad/s]
        """
        if abs(yaw_rate_imu - yaw_rate_odom) > self.cfg.yaw_rate_tolerance:
            if self._yaw_since is None:
                self._yaw_since = t
            elif t - self._yaw_since >= self.cfg.yaw_rate_time and not self.fault:
                self.fault = (f'imu/data yaw rate {yaw_rate_imu:+.2f} rad/s against the '
                              f'odometry {yaw_rate_odom:+.2f} rad/s for '
                              f'{t - self._yaw_since:.1f} s')
        else:
            self._yaw_since = None


@dataclass(frozen=True)
class ActuatorMonitorConfig:
    """The actuators' model and tolerances (from the parameter set)."""

    tau_steer: float                    #: steering servo lag [s]
    steer_rate_max: float               #: servo rate limit [rad/s]
    steer_max: float                    #: steering stop [rad]
    tau_wheel: float                    #: wheel-speed loop lag [s]
    wheel_radius: float                 #: r [m]
    t_c: float = 0.5                    #: pull of the predicted angle to the measured [s]
    steer_tolerance: float = 0.2        #: steer residual [rad]
    speed_tolerance: float = 0.2        #: wheel residual, as a speed [m/s]
    speed_fraction: float = 0.05        #: ... or this share of the commanded speed [1]
    persist_time: float = 0.3           #: a residual past tolerance this long: fault [s]


class ActuatorMonitor:
    """The steering and rear-wheel actuators against their commands (see the module)."""

    def __init__(self, cfg: ActuatorMonitorConfig):
        """Start with no history."""
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        """Forget the history (the command was not the EIC's, or a restart)."""
        self._steer = None              # predicted steer angle [rad]
        self._rate = 0.0                # the command through the servo lag [rad/s]
        self._wheel = None              # predicted wheel speed [rad/s]
        self._steer_since = self._wheel_since = None
        self.fault = ''                 #: why an actuator does not follow ('' ok)
        self.steer_residual = 0.0       #: [rad]
        self.wheel_residual = 0.0       #: [m/s]

    def step(self, t: float, dt: float, steer: float, omega_r: float, steer_rate_cmd: float,
             omega_r_cmd: float) -> str:
        """
        Take one step's measurement and the command sent after it; return the fault or ''.

        :param t: node clock [s]
        :param dt: the step [s]
        :param steer: measured steer angle [rad]
        :param omega_r: measured rear-wheel speed [rad/s]
        :param steer_rate_cmd: the steer-rate command of this step [rad/s]
        :param omega_r_cmd: the rear wheel-speed command of this step [rad/s]
        """
        cfg = self.cfg
        if self._steer is None:
            self._steer, self._wheel = steer, omega_r
        e_s = steer - self._steer
        e_w = (omega_r - self._wheel) * cfg.wheel_radius
        self.steer_residual, self.wheel_residual = e_s, e_w
        if abs(e_s) > cfg.steer_tolerance:
            self._steer_since = t if self._steer_since is None else self._steer_since
            if t - self._steer_since >= cfg.persist_time and not self.fault:
                self.fault = (f'the steering does not follow its command: encoder '
                              f'{e_s:+.3f} rad off the commanded rate for '
                              f'{t - self._steer_since:.2f} s')
        else:
            self._steer_since = None
        tol = max(cfg.speed_tolerance, cfg.speed_fraction * abs(self._wheel) * cfg.wheel_radius)
        if abs(e_w) > tol:
            self._wheel_since = t if self._wheel_since is None else self._wheel_since
            if t - self._wheel_since >= 2.0 * cfg.persist_time and not self.fault:
                self.fault = (f'the rear wheel does not follow its command: '
                              f'{e_w:+.2f} m/s off for {t - self._wheel_since:.2f} s')
        else:
            self._wheel_since = None
        # predict the next measurement from the command (servo lag, rate limit, stop)
        a = min(dt / max(cfg.tau_steer, 1e-6), 1.0)
        cmd = max(-cfg.steer_rate_max, min(cfg.steer_rate_max, steer_rate_cmd))
        self._rate += a * (cmd - self._rate)
        pred = self._steer + dt * self._rate + min(dt / cfg.t_c, 1.0) * (steer - self._steer)
        self._steer = max(-cfg.steer_max, min(cfg.steer_max, pred))
        b = min(dt / max(cfg.tau_wheel, 1e-6), 1.0)
        self._wheel += b * (omega_r_cmd - self._wheel) + min(dt / cfg.t_c, 1.0) * (
            omega_r - self._wheel)
        return self.fault
