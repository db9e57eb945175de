"""
References made on the ride: a reference anchored at the bike, and the stop line (no ROS).

- :class:`Anchored`: a reference moved rigidly (rotation, then translation) so that its start
  (its point at ``t = 0``) lies at the bike's position and its start tangent along the bike's
  heading. "A 15 m circle" is then a circle through where the bike stands, whatever odom
  origin the localisation chose. Every derivative row is rotated; only the position is
  translated. Curvature, speed, roll and steer asked are unchanged (a rigid motion), so the
  envelope check of the reference as written holds for the anchored one.
- :class:`StopLine`: the safe stop of a riderless bike as a tracking reference: a straight
  line from the bike's position along its course, the speed ramped from ``v_0`` down to
  ``v_end`` (the lowest speed the controller balances at) by a 7th-order smoothstep (C^3
  speed, so the reference's jerk and snap stay bounded; the peak deceleration is
  ``decel``), then ``v_end`` on. The controller keeps balancing on it (the EIC tracks it
  like any reference) while it brakes.

Frames: the numbers are those of the reference (the controller node gives ENU ``odom``
numbers; the SAE mirroring happens after, in the node's view). Units SI.
"""

from dataclasses import dataclass
import math

import numpy as np

from .base import smoothstep7, Trajectory
from ..errors import TrajectoryError

__all__ = ['Anchored', 'anchored', 'start_pose', 'StopLine', 'SMOOTHSTEP7_PEAK']

#: peak of S'(u) of the 7th-order smoothstep, 35/16: its ramp over T has a peak slope
#: 35/16 times the mean
SMOOTHSTEP7_PEAK = 35.0 / 16.0


def start_pose(traj: Trajectory, t_0: float = 0.0):
    """Return ``(X, Y, heading [rad])`` of a reference at ``t_0`` (default its start)."""
    D = traj.evaluate(t_0)
    vx, vy = float(D[1, 0]), float(D[1, 1])
    if math.hypot(vx, vy) <= 1e-12:
        raise TrajectoryError(f'{traj.name}: no start heading (zero velocity at t = 0)')
    return float(D[0, 0]), float(D[0, 1]), math.atan2(vy, vx)


@dataclass(frozen=True)
class Anchored(Trajectory):
    """``base`` moved rigidly: rotated by ``angle`` about its start, start put at ``(X, Y)``."""

    base: Trajectory
    angle: float            #: rotation [rad], counter-clockwise in the reference's numbers
    X_0: float              #: where the anchor point goes [m]
    Y_0: float              #: where the anchor point goes [m]
    name: str = 'anchored'
    t_0: float = 0.0        #: the anchor point: the base's point at this t [s]

    def _rotation(self) -> np.ndarray:
        c, s = math.cos(self.angle), math.sin(self.angle)
        return np.array([[c, -s], [s, c]])

    @property
    def period(self) -> float:
        """Return the base reference's period [s]."""
        return self.base.period

    @property
    def t_end(self) -> float:
        """Return the base reference's end [s]."""
        return self.base.t_end

    def evaluate(self, t: float) -> np.ndarray:
        """Return ``[pos, vel, acc, jerk, snap]`` (5, 2) at ``t`` [s]."""
        return self.evaluate_many([t])[0]

    def evaluate_many(self, ts) -> np.ndarray:
        """Return (n, 5, 2) derivatives at every ``t`` in ``ts``."""
        D = np.asarray(self.base.evaluate_many(ts), dtype=float)
        p0 = self.base.evaluate(self.t_0)[0]
        out = D @ self._rotation().T
        out[:, 0, :] += np.array([self.X_0, self.Y_0]) - self._rotation() @ p0
        return out


def anchored(traj: Trajectory, X: float, Y: float, heading: float,
             t_0: float = 0.0) -> Anchored:
    """
    Return ``traj`` moved so that its point at ``t_0`` is ``(X, Y)``, heading along ``heading``.

    :param traj: the reference as written
    :param X: the bike's position [m]
    :param Y: the bike's position [m]
    :param heading: the bike's course, counter-clockwise from +X [rad]
    :param t_0: the reference's point to put there (default its start) [s]
    """
    _, _, h0 = start_pose(traj, t_0)
    name = traj.name if traj.name.endswith('(anchored at the bike)') else \
        f'{traj.name} (anchored at the bike)'
    return Anchored(traj, heading - h0, float(X), float(Y), name=name, t_0=float(t_0))


@dataclass(frozen=True)
class StopLine(Trajectory):
    """A straight line from ``(X_0, Y_0)`` along ``heading``, slowing from v_0 to v_end."""

    X_0: float              #: start [m]
    Y_0: float              #: start [m]
    heading: float          #: course [rad]
    v_0: float              #: speed at t = 0 [m/s]
    v_end: float            #: speed from the end of the ramp on [m/s]
    decel: float            #: peak deceleration of the ramp [m/s^2]
    name: str = 'stop line'

    def __post_init__(self):
        """Validate speeds and deceleration."""
        if not (self.v_end > 0.0 and self.v_0 >= 0.0 and self.decel > 0.0):
            raise TrajectoryError(f'{self.name}: need v_end > 0, v_0 >= 0, decel > 0')

    @property
    def ramp_time(self) -> float:
        """Return the ramp's duration T [s] (0 when v_0 <= v_end: no ramp)."""
        return max(self.v_0 - self.v_end, 0.0) * SMOOTHSTEP7_PEAK / self.decel

    @property
    def period(self) -> float:
        """Return inf: the line is not periodic."""
        return math.inf

    @property
    def t_end(self) -> float:
        """Return the ramp's end plus 60 s at v_end (the span the checks and the path cover)."""
        return self.ramp_time + 60.0

    def evaluate(self, t: float) -> np.ndarray:
        """Return ``[pos, vel, acc, jerk, snap]`` (5, 2) at ``t`` [s]."""
        T = self.ramp_time
        v0 = max(self.v_0, self.v_end)
        dv = self.v_end - v0            # <= 0
        if T > 0.0 and t < T:
            u = max(t, 0.0) / T
            s0, s1, s2, s3, i0 = smoothstep7(u)
            s = v0 * t + dv * T * i0
            v, a, j, sn = v0 + dv * s0, dv * s1 / T, dv * s2 / T ** 2, dv * s3 / T ** 3
        else:
            s = v0 * T + dv * T * 0.5 + self.v_end * (t - T)
            v, a, j, sn = self.v_end, 0.0, 0.0, 0.0
        c, si = math.cos(self.heading), math.sin(self.heading)
        return np.array([[self.X_0 + s * c, self.Y_0 + s * si], [v * c, v * si],
                         [a * c, a * si], [j * c, j * si], [sn * c, sn * si]])
