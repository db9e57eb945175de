"""
The time law: a path in arc length driven at a speed profile (:class:`PathTrajectory`).

``s(t)`` solves ``ds/dt = v(s)`` (table plus a Newton step on the exact quadrature), and the
time derivatives follow by the chain rule (Faa di Bruno). A C^3 speed profile gives a C^4
trajectory.
"""

import bisect
from dataclasses import dataclass, field
import math
from typing import Tuple

import numpy as np

from .base import _GL8, Trajectory
from .paths import ArcLengthPath
from .speed import SpeedProfile
from ..errors import InfeasibleReferenceError, TrajectoryError

__all__ = ['PathTrajectory']


@dataclass(frozen=True, eq=False)
class PathTrajectory(Trajectory):
    """
    A path driven at a speed profile: ``P(s(t))`` with ``ds/dt = v(s)``.

    With ``T = P_s`` etc. and ``s' = v``, ``s'' = v v_s``, ``s''' = v (v_ss v + v_s^2)``,
    ``s'''' = v (v_sss v^2 + 4 v v_s v_ss + v_s^3)``:
    ``P' = P_s s'``, ``P'' = P_ss s'^2 + P_s s''``,
    ``P''' = P_sss s'^3 + 3 P_ss s' s'' + P_s s'''``,
    ``P'''' = P_ssss s'^4 + 6 P_sss s'^2 s'' + P_ss (3 s''^2 + 4 s' s''') + P_s s''''``.
    """

    path: ArcLengthPath
    speed: SpeedProfile
    name: str = 'path'
    t_grid: Tuple[float, ...] = field(default=(), repr=False)
    s_grid: Tuple[float, ...] = field(default=(), repr=False)

    def __post_init__(self):
        """Tabulate ``t(s) = int ds / v``; refuse a speed that is not positive."""
        L = self.path.length
        n = max(200, int(math.ceil(L / 1.0)))
        s_grid = np.linspace(0.0, L, n + 1)
        t_grid = np.zeros(n + 1)
        for k in range(n):
            a, b = s_grid[k], s_grid[k + 1]
            acc = 0.0
            for x, w in _GL8:
                v = self.speed.at(a + 0.5 * (b - a) * (x + 1.0))[0]
                if not v > 0.0:
                    raise InfeasibleReferenceError(
                        f'{self.name}: speed {v:.3f} m/s at s = {a:.1f} m; it must stay > 0')
                acc += 0.5 * (b - a) * w / v
            t_grid[k + 1] = t_grid[k] + acc
        va = [self.speed.at(float(x))[:2] for x in s_grid]
        object.__setattr__(self, 's_grid', tuple(s_grid.tolist()))
        object.__setattr__(self, 't_grid', tuple(t_grid.tolist()))
        object.__setattr__(self, '_v_grid', tuple(v for v, _ in va))
        object.__setattr__(self, '_a_grid', tuple(v * d for v, d in va))

    @property
    def lap_time(self) -> float:
        """Return the time to drive the whole path [s]."""
        return self.t_grid[-1]

    @property
    def period(self) -> float:
        """Return the lap time for a closed path, inf otherwise [s]."""
        return self.lap_time if self.path.closed else math.inf

    @property
    def t_end(self) -> float:
        """Return the lap time [s] (the end of an open path)."""
        return self.lap_time

    def arc_length_at(self, t: float) -> float:
        """Return ``s(t)`` [m]: the solution of ``ds/dt = v(s)``, ``s(0) = 0``."""
        T = self.lap_time
        laps = 0.0
        if self.path.closed:
            laps = math.floor(t / T)
            t = t - laps * T
        elif t < -1e-9 or t > T + 1e-9:
            raise TrajectoryError(f'{self.name}: t = {t:.3f} s is outside [0, {T:.3f}] s')
        tg, sg = self.t_grid, self.s_grid
        k = max(0, min(bisect.bisect_right(tg, t) - 1, len(tg) - 2))
        a = sg[k]
        # quintic Hermite guess from (s, ds/dt, d2s/dt2) at the nodes, then Newton steps on
        # the exact quadrature t(s) = t_k + int_{s_k}^{s} ds / v
        h = tg[k + 1] - tg[k]
        x = (t - tg[k]) / h
        x2 = x * x
        x3 = x2 * x
        x4 = x3 * x
        x5 = x4 * x
        H0 = 1.0 - 10.0 * x3 + 15.0 * x4 - 6.0 * x5
        H1 = x - 6.0 * x3 + 8.0 * x4 - 3.0 * x5
        H2 = 0.5 * (x2 - 3.0 * x3 + 3.0 * x4 - x5)
        H4 = -4.0 * x3 + 7.0 * x4 - 3.0 * x5
        H5 = 0.5 * (x3 - 2.0 * x4 + x5)
        vg, ag = self._v_grid, self._a_grid
        s = (H0 * a + H1 * h * vg[k] + H2 * h * h * ag[k] + (1.0 - H0) * sg[k + 1]
             + H4 * h * vg[k + 1] + H5 * h * h * ag[k + 1])
        speed = self.speed.speed
        for _ in range(3):
            q = 0.0
            d = s - a
            for xg, wg in _GL8:
                q += 0.5 * d * wg / speed(a + 0.5 * d * (xg + 1.0))
            step = (tg[k] + q - t) * speed(s)
            s -= step
            if abs(step) < 1e-11:
                break
        return s + laps * self.path.length

    def evaluate(self, t: float) -> np.ndarray:
        """Return ``[pos, vel, acc, jerk, snap]`` (5, 2) at ``t`` [s]."""
        s = self.arc_length_at(t)
        D0, D1, D2, D3, D4 = self.path.derivative_rows(s)
        v, v1, v2, v3 = self.speed.at(s % self.path.length if self.path.closed else s)
        s1 = v
        s2 = v1 * v
        s3 = v * (v2 * v + v1 * v1)
        s4 = v * (v3 * v * v + 4.0 * v * v1 * v2 + v1 ** 3)
        # per axis on floats: the operations of the row arithmetic, in its order (bit for bit)
        s1_3, s1_4 = s1 ** 3, s1 ** 4
        q = 3.0 * s2 * s2 + 4.0 * s1 * s3
        return np.array([D0, [D1[0] * s1, D1[1] * s1],
                         [D2[i] * s1 * s1 + D1[i] * s2 for i in (0, 1)],
                         [D3[i] * s1_3 + 3.0 * D2[i] * s1 * s2 + D1[i] * s3 for i in (0, 1)],
                         [D4[i] * s1_4 + 6.0 * D3[i] * s1 * s1 * s2 + D2[i] * q + D1[i] * s4
                          for i in (0, 1)]])
