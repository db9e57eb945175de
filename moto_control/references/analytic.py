"""
References in closed form: :class:`Lissajous` (eqs. 68, 69) and :class:`Circle`.

- :class:`Lissajous`: ``X = X_0 + A_x sin(w_x tau + p_x)``, ``Y = Y_0 + A_y cos(w_y tau + p_y)``;
  eqs. (68) and (69) are :func:`eq68` and :func:`eq69`. C-infinity.
- :class:`Circle`: constant speed. C-infinity.
"""

from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property
import math

import numpy as np

from .base import Trajectory
from ..errors import TrajectoryError

__all__ = ['Lissajous', 'eq68', 'eq69', 'Circle']


def _commensurate_period(w_x: float, w_y: float) -> float:
    ratio = Fraction(abs(w_x) / abs(w_y)).limit_denominator(1000)
    if abs(float(ratio) - abs(w_x) / abs(w_y)) > 1e-12 * abs(w_x / w_y):
        return math.inf
    return 2.0 * math.pi * ratio.numerator / abs(w_x)


@dataclass(frozen=True)
class Lissajous(Trajectory):
    """``X = X_0 + A_x sin(w_x tau + p_x)``, ``Y = Y_0 + A_y cos(w_y tau + p_y)`` (eqs. 68-69)."""

    A_x: float                #: X amplitude [m]
    omega_x: float            #: X angular frequency [rad/s]
    A_y: float                #: Y amplitude [m]
    omega_y: float            #: Y angular frequency [rad/s]
    phi_x: float = 0.0        #: X phase [rad]
    phi_y: float = 0.0        #: Y phase [rad]
    X_0: float = 0.0          #: X offset [m]
    Y_0: float = 0.0          #: Y offset [m]
    name: str = 'lissajous'

    def __post_init__(self):
        """Validate the frequencies."""
        if not (self.omega_x != 0.0 and self.omega_y != 0.0):
            raise TrajectoryError(f'{self.name}: omega_x and omega_y must be non-zero')

    @property
    def period(self) -> float:
        """Return the common period of both axes [s] (inf if incommensurate)."""
        return _commensurate_period(self.omega_x, self.omega_y)

    @cached_property
    def _factors(self) -> tuple:
        """Return the constant factors of :meth:`evaluate` (each as its expression computes it)."""
        ax, wx, ay, wy = self.A_x, self.omega_x, self.A_y, self.omega_y
        return (wx, self.phi_x, wy, self.phi_y, self.X_0, ax, self.Y_0, ay,
                ax * wx, -ay * wy, -ax * wx ** 2, -ay * wy ** 2, -ax * wx ** 3, ay * wy ** 3,
                ax * wx ** 4, ay * wy ** 4)

    def evaluate(self, t: float) -> np.ndarray:
        """Return ``[pos, vel, acc, jerk, snap]`` (5, 2) at ``t`` [s]."""
        # X = X_0 + A_x sin(w_x t + p_x), Y = Y_0 + A_y cos(w_y t + p_y) and their
        # derivatives, the factors A w^k worked out once (the same numbers)
        wx, px, wy, py, X_0, ax, Y_0, ay, vx, vy, acx, acy, jx, jy, snx, sny = self._factors
        arg_x = wx * t + px
        arg_y = wy * t + py
        sx = math.sin(arg_x)
        cx = math.cos(arg_x)
        sy = math.sin(arg_y)
        cy = math.cos(arg_y)
        return np.array((X_0 + ax * sx, Y_0 + ay * cy, vx * cx, vy * sy, acx * sx, acy * cy,
                         jx * cx, jy * sy, snx * sx, sny * cy)).reshape(5, 2)

    def evaluate_many(self, ts) -> np.ndarray:
        """Return (n, 5, 2) derivatives at every ``t`` in ``ts`` (vectorised)."""
        ts = np.asarray(ts, dtype=float)
        ax, wx, ay, wy = self.A_x, self.omega_x, self.A_y, self.omega_y
        sx = np.sin(wx * ts + self.phi_x)
        cx = np.cos(wx * ts + self.phi_x)
        sy = np.sin(wy * ts + self.phi_y)
        cy = np.cos(wy * ts + self.phi_y)
        out = np.empty((ts.size, 5, 2))
        out[:, 0, 0] = self.X_0 + ax * sx
        out[:, 1, 0] = ax * wx * cx
        out[:, 2, 0] = -ax * wx ** 2 * sx
        out[:, 3, 0] = -ax * wx ** 3 * cx
        out[:, 4, 0] = ax * wx ** 4 * sx
        out[:, 0, 1] = self.Y_0 + ay * cy
        out[:, 1, 1] = -ay * wy * sy
        out[:, 2, 1] = -ay * wy ** 2 * cy
        out[:, 3, 1] = ay * wy ** 3 * sy
        out[:, 4, 1] = ay * wy ** 4 * cy
        return out


def eq68() -> Lissajous:
    """Return eq. (68): ``X = 25 sin(0.1 pi tau)``, ``Y = 40 cos(0.05 pi tau)`` (period 40 s)."""
    return Lissajous(25.0, 0.1 * math.pi, 40.0, 0.05 * math.pi, name='eq68')


def eq69() -> Lissajous:
    """Return eq. (69): ``X = 7.5 sin(0.5 pi tau)``, ``Y = 15 cos(0.25 pi tau)`` (period 8 s)."""
    return Lissajous(7.5, 0.5 * math.pi, 15.0, 0.25 * math.pi, name='eq69')


@dataclass(frozen=True)
class Circle(Trajectory):
    """Circle of radius ``R`` at constant speed; ``direction = +1`` turns from +X to +Y."""

    radius: float             #: R [m]
    speed: float              #: v [m/s]
    X_c: float = 0.0          #: centre X [m]
    Y_c: float = 0.0          #: centre Y [m]
    theta_0: float = 0.0      #: polar angle of the start point about the centre [rad]
    direction: int = 1        #: +1 (positive curvature) or -1
    name: str = 'circle'

    def __post_init__(self):
        """Validate radius, speed and direction."""
        if not (self.radius > 0.0 and self.speed > 0.0 and self.direction in (1, -1)):
            raise TrajectoryError(f'{self.name}: need radius > 0, speed > 0, direction +-1')

    @classmethod
    def tangent_at(cls, X: float, Y: float, heading: float, radius: float, speed: float,
                   direction: int = 1, name: str = 'circle') -> 'Circle':
        """Return the circle that starts at ``(X, Y)`` moving along ``heading`` [rad]."""
        theta_0 = heading - direction * 0.5 * math.pi
        return cls(radius, speed, X - radius * math.cos(theta_0), Y - radius * math.sin(theta_0),
                   theta_0, direction, name)

    @property
    def period(self) -> float:
        """Return the lap time [s]."""
        return 2.0 * math.pi * self.radius / self.speed

    def evaluate(self, t: float) -> np.ndarray:
        """Return ``[pos, vel, acc, jerk, snap]`` (5, 2) at ``t`` [s]."""
        w = self.direction * self.speed / self.radius
        th = self.theta_0 + w * t
        c, s = math.cos(th), math.sin(th)
        R = self.radius
        return np.array([[self.X_c + R * c, self.Y_c + R * s], [-R * w * s, R * w * c],
                         [-R * w ** 2 * c, -R * w ** 2 * s], [R * w ** 3 * s, -R * w ** 3 * c],
                         [R * w ** 4 * c, R * w ** 4 * s]])

    def evaluate_many(self, ts) -> np.ndarray:
        """Return (n, 5, 2) derivatives at every ``t`` in ``ts`` (vectorised)."""
        ts = np.asarray(ts, dtype=float)
        w = self.direction * self.speed / self.radius
        th = self.theta_0 + w * ts
        out = np.empty((ts.size, 5, 2))
        for k in range(5):
            a = self.radius * w ** k
            out[:, k, 0] = a * np.cos(th + 0.5 * k * math.pi)
            out[:, k, 1] = a * np.sin(th + 0.5 * k * math.pi)
        out[:, 0, 0] += self.X_c
        out[:, 0, 1] += self.Y_c
        return out
