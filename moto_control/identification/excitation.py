"""
Excitation for identification: what the controller adds to its commands on the excitation ride.

While the controller balances the bike and follows the course, :class:`Excitation` adds

- to the steering-rate command, a multisine of ``n_sines`` frequencies spread logarithmically
  over ``[f_min, f_max]`` with Schroeder phases (a low crest factor: the peak stays near
  ``sqrt(2 n) / n`` of the sum of amplitudes), scaled to ``steer_rate_rms`` [rad/s] at and
  above the speed ``v_full`` and by ``(v / v_full)**2`` below it: the roll moment a steering
  motion makes grows with the square of the speed (the centripetal term of the roll
  equation), so the roll excitation stays about the same at every speed of the ride, and at
  the lowest speeds, where the controller needs the most steering to balance, the excitation
  does not drive the steering into its stops;
- to the rear wheel-speed command, speed steps: a pseudo-random binary sequence of
  ``+-speed_step`` [m/s] (as a wheel rate, ``/ r``) that holds each level for a whole number
  of ``step_time`` [s], smoothed by a first-order filter of ``step_smoothing`` [s];

faded in and out over ``fade`` seconds at the start and the end of the excitation window
``[t_on, t_off]`` (relative to the engagement). The controller sees the response as a
disturbance and corrects it, so the bike stays inside its envelope; the excitation stops with
any stop (e-stop, disarm, fault) because it is added only while riding.

Pure functions of time: the same parameters give the same signal on any machine.
"""

from dataclasses import dataclass
import math

import numpy as np

from ..errors import MotoControlError

__all__ = ['Excitation', 'excitation_command']


@dataclass(frozen=True)
class Excitation:
    """Steering multisine and speed steps added to the commands (SI units)."""

    steer_rate_rms: float = 0.4      #: RMS of the steering-rate multisine [rad/s]
    f_min: float = 0.3               #: lowest multisine frequency [Hz]
    f_max: float = 4.0               #: highest multisine frequency [Hz]
    n_sines: int = 12                #: multisine frequencies [1]
    speed_step: float = 0.1          #: speed-step amplitude [m/s]
    step_time: float = 2.0           #: shortest hold of a speed level [s]
    step_smoothing: float = 0.5      #: first-order smoothing of the steps [s]
    t_on: float = 3.0                #: start of the excitation after engagement [s]
    t_off: float = 1.0e9             #: end of the excitation after engagement [s]
    fade: float = 2.0                #: fade in and out [s]
    seed: int = 7                    #: seed of the step sequence [1]
    v_full: float = 0.0              #: full multisine from this speed on; 0: always [m/s]

    def __post_init__(self):
        """Check the values."""
        checks = (('steer_rate_rms', self.steer_rate_rms >= 0.0),
                  ('f_min', self.f_min > 0.0), ('f_max', self.f_max > self.f_min),
                  ('n_sines', int(self.n_sines) >= 1), ('speed_step', self.speed_step >= 0.0),
                  ('step_time', self.step_time > 0.0),
                  ('step_smoothing', self.step_smoothing >= 0.0),
                  ('t_off', self.t_off > self.t_on), ('fade', self.fade >= 0.0),
                  ('v_full', self.v_full >= 0.0))
        for name, ok in checks:
            if not ok:
                raise MotoControlError(f'excitation {name}: {getattr(self, name)} is out of '
                                       'range')

    def _sines(self):
        cached = self.__dict__.get('_sines_cache')
        if cached is None:                          # computed once (the dataclass is frozen)
            n = int(self.n_sines)
            f = np.geomspace(self.f_min, self.f_max, n)
            k = np.arange(1, n + 1)
            phase = -math.pi * k * (k - 1) / n      # Schroeder phases
            amp = self.steer_rate_rms * math.sqrt(2.0 / n)
            cached = (2.0 * math.pi * f, phase, amp)
            object.__setattr__(self, '_sines_cache', cached)
        return cached

    def envelope(self, t: float) -> float:
        """Return the fade factor in [0, 1] at ``t`` [s after engagement]."""
        if t <= self.t_on or t >= self.t_off:
            return 0.0
        if self.fade <= 0.0:
            return 1.0
        a = min(1.0, (t - self.t_on) / self.fade, (self.t_off - t) / self.fade)
        return 0.5 - 0.5 * math.cos(math.pi * a)    # smooth at both ends

    def speed_scale(self, v: float) -> float:
        """Return the multisine's scale at the ground speed ``v`` [m/s]: ``(v / v_full)**2``."""
        if self.v_full <= 0.0 or abs(v) >= self.v_full:
            return 1.0
        return (v / self.v_full) ** 2

    def steer_rate(self, t: float, v: float = math.inf) -> float:
        """Return the steering-rate multisine at ``t`` [rad/s] and the speed ``v`` [m/s]."""
        e = self.envelope(t)
        if e == 0.0:
            return 0.0
        w, phase, amp = self._sines()
        return float(e * self.speed_scale(v) * amp * np.sum(np.sin(w * t + phase)))

    def _level(self, i: int) -> float:
        # a reproducible +-1 sequence from the seed (xorshift of the index)
        x = (i * 2654435761 + self.seed * 40503) & 0xFFFFFFFF
        x ^= (x << 13) & 0xFFFFFFFF
        x ^= x >> 17
        x ^= (x << 5) & 0xFFFFFFFF
        return 1.0 if x & 1 else -1.0

    def speed_offset(self, t: float) -> float:
        """Return the speed step at ``t`` [m/s], smoothed (exact first-order response)."""
        e = self.envelope(t)
        if e == 0.0 or self.speed_step == 0.0:
            return 0.0
        i = int(math.floor((t - self.t_on) / self.step_time))
        tau = self.step_smoothing
        if tau <= 0.0:
            return e * self.speed_step * self._level(i)
        # response of the filter to the sequence, summed over the last few levels
        t_i = self.t_on + i * self.step_time
        y = self._level(i) * (1.0 - math.exp(-(t - t_i) / tau))
        decay = math.exp(-(t - t_i) / tau)
        prev = self._level(i - 1) if i > 0 else 0.0
        y += prev * decay
        return e * self.speed_step * y


def excitation_command(exc: Excitation, t: float, r: float, v: float = math.inf):
    """
    Return ``(d_steer_rate, d_omega_r)``: what to add to the commands at ``t`` (SAE, rad/s).

    :param exc: the excitation
    :param t: time since engagement [s]
    :param r: rear wheel radius [m]
    :param v: ground speed [m/s] (the multisine's :meth:`Excitation.speed_scale`)
    """
    return exc.steer_rate(t, v), exc.speed_offset(t) / r
