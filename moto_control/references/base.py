"""
The reference interface: :class:`Trajectory`, :class:`ClosestPoint` and the smoothsteps.

Every reference is a :class:`Trajectory`: ``evaluate(t)`` returns a (5, 2) array ``[[X, Y],
[X', Y'], [X'', Y''], [X''', Y'''], [X'''', Y'''']]`` in m, m/s, m/s^2, m/s^3, m/s^4 (for a
path-following reference, ``t`` is the path parameter tau of eq. 67). :func:`smoothstep7`
(``S(u) = 35u^4 - 84u^5 + 70u^6 - 20u^7``: S', S'', S''' vanish at both ends) blends
curvature and speed; :func:`smoothstep9` (first four derivatives vanishing) blends offsets.
"""

import abc
from functools import cached_property
import math
from typing import NamedTuple, Optional, Sequence, Tuple

import numpy as np

from ..errors import TrajectoryError

__all__ = ['smoothstep7', 'ClosestPoint', 'Trajectory', 'smoothstep9']


_GL8_X, _GL8_W = np.polynomial.legendre.leggauss(8)
_GL8 = tuple(zip(_GL8_X.tolist(), _GL8_W.tolist()))


def smoothstep7(u: float) -> Tuple[float, float, float, float, float]:
    """
    Return ``(S, S', S'', S''', I)`` of the 7th-order smoothstep at ``u`` in [0, 1].

    ``S(u) = 35u^4 - 84u^5 + 70u^6 - 20u^7``; ``I(u) = int_0^u S`` (``I(1) = 1/2``).
    Outside [0, 1] the value is clamped (0 or 1) and the derivatives vanish.

    :param u: normalised position [1]
    """
    if u <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0, 0.0, 0.0, 0.5 + (u - 1.0)
    u2 = u * u
    w = 1.0 - u
    s0 = u2 * u2 * (35.0 - 84.0 * u + 70.0 * u2 - 20.0 * u2 * u)
    s1 = 140.0 * u2 * u * w * w * w
    s2 = 420.0 * u2 * w * w * (1.0 - 2.0 * u)
    s3 = 840.0 * u * w * (1.0 - 5.0 * u + 5.0 * u2)
    i0 = u2 * u2 * u * (7.0 - 14.0 * u + 10.0 * u2 - 2.5 * u2 * u)
    return s0, s1, s2, s3, i0


class ClosestPoint(NamedTuple):
    """Foot of the perpendicular from a point to a reference curve."""

    t: float         #: curve parameter (time or tau) of the foot [s]
    X: float         #: foot X [m]
    Y: float         #: foot Y [m]
    distance: float  #: Euclidean distance [m]
    lateral: float   #: signed distance, > 0 on the side of n = (-T_y, T_x) [m]


class Trajectory(abc.ABC):
    """A planar reference ``t -> (X, Y)`` with derivatives up to the 4th order."""

    name: str = 'trajectory'

    @abc.abstractmethod
    def evaluate(self, t: float) -> np.ndarray:
        """Return the (5, 2) array ``[pos, vel, acc, jerk, snap]`` at ``t`` [s]."""

    @property
    @abc.abstractmethod
    def period(self) -> float:
        """Return the period [s] (``math.inf`` if the reference is not periodic)."""

    @property
    def t_end(self) -> float:
        """Return the end of the defined interval [s] (the period for periodic ones)."""
        return self.period

    @property
    def span(self) -> float:
        """Return the length of the interval the checks and the polyline cover [s]."""
        if math.isfinite(self.t_end):
            return self.t_end
        raise TrajectoryError(f'{self.name}: an open reference needs a finite t_end')

    def evaluate_many(self, ts: Sequence[float]) -> np.ndarray:
        """Return an (n, 5, 2) array of :meth:`evaluate` at every ``t`` in ``ts``."""
        return np.array([self.evaluate(float(t)) for t in ts])

    @cached_property
    def _polyline(self) -> Tuple[np.ndarray, np.ndarray]:
        n = 4000
        ts = np.linspace(0.0, self.span, n + 1)
        return ts, self.evaluate_many(ts)[:, 0, :]

    def _wrap(self, t: float) -> float:
        if math.isfinite(self.period):
            return t % self.period
        return min(max(t, 0.0), self.t_end)

    def closest_point(self, X: float, Y: float, t_hint: Optional[float] = None,
                      window: Optional[float] = None) -> ClosestPoint:
        """
        Return the closest point of the curve to ``(X, Y)``.

        Without ``t_hint`` the whole curve is searched (the distance to the *path*, as for a
        cross-track error); with it, only ``[t_hint - window, t_hint + window]`` (default: 5 %
        of the span), which keeps the foot on the same branch where the curve crosses itself.
        A coarse search is refined by Newton's method on ``(P(t) - p) . P'(t) = 0``.

        :param X: point X [m]
        :param Y: point Y [m]
        :param t_hint: parameter near the expected foot [s]
        :param window: half-width of the search window around ``t_hint`` [s]
        """
        p = np.array([X, Y], dtype=float)
        if t_hint is None:
            ts, pts = self._polyline
        else:
            w = 0.05 * self.span if window is None else float(window)
            ts = np.linspace(t_hint - w, t_hint + w, 81)
            if not math.isfinite(self.period):
                ts = np.clip(ts, 0.0, self.t_end)
            pts = self.evaluate_many([self._wrap(t) for t in ts])[:, 0, :]
        a = pts[:-1]
        d = pts[1:] - a
        dd = np.einsum('ij,ij->i', d, d)
        lam = np.clip(np.einsum('ij,ij->i', p - a, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
        foot = a + lam[:, None] * d
        k = int(np.argmin(np.einsum('ij,ij->i', foot - p, foot - p)))
        t = float(ts[k] + lam[k] * (ts[k + 1] - ts[k]))
        h = float(ts[k + 1] - ts[k])
        lo, hi = t - h, t + h
        for _ in range(8):
            D = self.evaluate(self._wrap(t))
            r = D[0] - p
            g = float(r @ D[1])
            gp = float(D[1] @ D[1] + r @ D[2])
            if gp <= 0.0:
                break
            step = -g / gp
            t_new = min(max(t + step, lo), hi)
            if abs(t_new - t) < 1e-12 * max(1.0, abs(t)):
                t = t_new
                break
            t = t_new
        t = self._wrap(t)
        D = self.evaluate(t)
        r = p - D[0]
        dist = float(math.hypot(r[0], r[1]))
        sp = float(math.hypot(D[1, 0], D[1, 1]))
        lateral = dist if sp == 0.0 else float((-D[1, 1] * r[0] + D[1, 0] * r[1]) / sp)
        return ClosestPoint(t, float(D[0, 0]), float(D[0, 1]), dist, lateral)

    def arc_length(self, t0: float, t1: float, step: float = 0.05) -> float:
        """
        Return the arc length [m] between ``t0`` and ``t1`` (Gauss-Legendre on |P'|).

        :param t0: start [s]
        :param t1: end [s]
        :param step: quadrature sub-interval [s]
        """
        n = max(1, int(math.ceil(abs(t1 - t0) / step)))
        h = (t1 - t0) / n
        total = 0.0
        for i in range(n):
            a = t0 + i * h
            for x, w in _GL8:
                D = self.evaluate(self._wrap(a + 0.5 * h * (x + 1.0)))
                total += 0.5 * h * w * math.hypot(D[1, 0], D[1, 1])
        return abs(total)


def smoothstep9(u):
    """
    Return ``(S, S')`` of the 9th-order smoothstep at ``u`` (a float or an array).

    ``S(u) = 126u^5 - 420u^6 + 540u^7 - 315u^8 + 70u^9``, ``S' = 630 u^4 (1 - u)^4``: the
    first four derivatives vanish at both ends, so a curve blended with it is C^4 (the
    7th-order :func:`smoothstep7` blends curvature, one order lower). Clamped outside [0, 1].

    :param u: normalised position [1]
    """
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    u2 = u * u
    S = u2 * u2 * u * (126.0 - 420.0 * u + 540.0 * u2 - 315.0 * u2 * u + 70.0 * u2 * u2)
    w = u * (1.0 - u)
    return S, 630.0 * w ** 4
