"""
References with analytic derivatives up to 4th order (seed 002, Secs. 4.2.2, 4.3, 5.3, 5.4).

The EIC tracking controller needs the reference and its derivatives up to the 4th (snap):
the external control (51) uses up to the 3rd, the directional derivatives of the internal
equilibrium (70)-(72) the 4th. Every reference is a :class:`Trajectory`:
``evaluate(t)`` returns a (5, 2) array ``[[X, Y], [X', Y'], [X'', Y''], [X''', Y'''],
[X'''', Y'''']]`` in m, m/s, m/s^2, m/s^3, m/s^4 (for a path-following reference, ``t`` is
the path parameter tau of eq. 67).

Frames: the coordinates are planar and frame-agnostic. The control core runs in SAE (x
north/forward, y right, z down), so "positive curvature" turns from +X towards +Y, which is a
right turn in SAE and a left turn in ENU. A scenario's ENU numbers used unchanged as SAE
numbers give the mirrored curve (../shared/INTERFACE.md); the offline tests do exactly that.

Kinds of reference, and the choices made where the paper is silent:

- :class:`Lissajous`: ``X = X_0 + A_x sin(w_x tau + p_x)``, ``Y = Y_0 + A_y cos(w_y tau + p_y)``;
  eqs. (68) and (69) are :func:`eq68` and :func:`eq69`. C-infinity.
- :class:`Circle`: constant speed. C-infinity.
- :class:`SegmentPath`: straights (:class:`Line`) and arcs (:class:`Arc`) defined by their
  curvature kappa(s) over arc length s. A raw line-arc junction has a curvature step (the
  path is then only C^1 in time and would be refused). Each junction is replaced by a
  *transition* of length ``L_t`` centred on it, in which the curvature moves between the two
  values along the 7th-order smoothstep ``S(u) = 35u^4 - 84u^5 + 70u^6 - 20u^7`` (S', S'',
  S''' vanish at both ends), so kappa is C^3 in s and the path C^5. A centred transition adds
  exactly the heading the step removed, so turn angles are kept; a closed track is closed
  again by adjusting the length of two of its straights (a linear 2x2 solve). No clothoids
  (the smoothstep transition is a generalised clothoid with a C^3 curvature).
- :class:`SplinePath`: user waypoints, fitted by a quintic B-spline (scipy ``splprep``,
  ``k = 5``, optional smoothing, periodic when closed), then re-parameterised by arc length
  by a 7th-degree interpolating spline on a fine arc-length grid (so the path derivatives
  in s are those of one C^6 spline; ``|P_s| = 1`` to about 1e-7).
- :func:`offset_path`: a C^4 lateral offset ``y(x)`` along a straight baseline, with the
  same arc-length re-parameterisation. :func:`slalom` (a sine blended in and out over a
  quarter wavelength by the 9th-order smoothstep, so every peak is the amplitude) and
  :func:`double_lane_change` (ISO 3888-1 sections 15/30/25/25/15 m and a 3.5 m offset, all
  times ``scale``; the two changes are 9th-order smoothstep blends) are built on it.
- :class:`PathTrajectory`: a path in arc length and a :class:`SpeedProfile` ``v(s)``;
  ``s(t)`` solves ``ds/dt = v(s)`` (table plus a Newton step on the exact quadrature), and
  the time derivatives follow by the chain rule (Faa di Bruno). A C^3 speed profile gives a
  C^4 trajectory. Profiles: :class:`ConstantSpeed`, :class:`SinusoidalSpeed`,
  :class:`CurvatureSpeed` (plateaus ``v_i = sqrt(a_lat_max / |kappa|_max)`` over each turn,
  joined to ``v_max`` by smoothstep ramps of v^2 long enough for ``a_long_max``).
- :func:`general_track`: Sec. 4.3, first example. The trajectory of ref. [16] is not given;
  this is a 1.5 km closed track of straights, four turns (R = 25-60 m) and a chicane, with
  a curvature-dependent speed (``v_max`` = 14 m/s, ``a_lat_max`` = 1.5 m/s^2,
  ``a_long_max`` = 1.5 m/s^2).
- :func:`figure_eight`: Sec. 4.3, second example (Fig. 10): two 25 m loops joined by two
  crossing straights; speed ``v(s) = 6 + 2.5 sin(4 pi s / L)`` m/s (one slow and one fast
  phase per loop, 3.5-8.5 m/s; 8.5 m/s on R = 25 m is a 16 deg steady roll, the paper reports
  about 15 deg). The paper's profile is not given.

:func:`check_reference` refuses a reference that is not C^4 (its stated derivatives must
integrate to its values, which also catches jumps) or that asks for a roll, steer angle,
longitudinal acceleration or speed beyond the limits, with a message naming the time, the
value and the limit.
"""

import abc
import bisect
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cached_property
import math
from typing import NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np

from .errors import InfeasibleReferenceError, ReferenceNotSmoothError, TrajectoryError

__all__ = ['Trajectory', 'Lissajous', 'Circle', 'Line', 'Arc', 'ArcLengthPath', 'SegmentPath',
           'SplinePath', 'SpeedProfile', 'ConstantSpeed', 'SinusoidalSpeed', 'CurvatureSpeed',
           'PathTrajectory', 'ClosestPoint', 'ReferenceLimits', 'ReferenceReport',
           'eq68', 'eq69', 'segment_path', 'straights_and_arcs', 'stadium', 'general_track',
           'figure_eight', 'waypoint_path', 'waypoint_trajectory', 'curvature_speed',
           'check_reference', 'smoothstep7', 'smoothstep9', 'offset_path', 'slalom_offset',
           'slalom', 'double_lane_change', 'ISO3888_SECTIONS', 'ISO3888_OFFSET']

_GL8_X, _GL8_W = np.polynomial.legendre.leggauss(8)
_GL8 = tuple(zip(_GL8_X.tolist(), _GL8_W.tolist()))
_GL4_X, _GL4_W = np.polynomial.legendre.leggauss(4)
_GL4 = tuple(zip(_GL4_X.tolist(), _GL4_W.tolist()))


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

    def evaluate(self, t: float) -> np.ndarray:
        """Return ``[pos, vel, acc, jerk, snap]`` (5, 2) at ``t`` [s]."""
        ax, wx, ay, wy = self.A_x, self.omega_x, self.A_y, self.omega_y
        sx = math.sin(wx * t + self.phi_x)
        cx = math.cos(wx * t + self.phi_x)
        sy = math.sin(wy * t + self.phi_y)
        cy = math.cos(wy * t + self.phi_y)
        return np.array([[self.X_0 + ax * sx, self.Y_0 + ay * cy],
                         [ax * wx * cx, -ay * wy * sy],
                         [-ax * wx ** 2 * sx, -ay * wy ** 2 * cy],
                         [-ax * wx ** 3 * cx, ay * wy ** 3 * sy],
                         [ax * wx ** 4 * sx, ay * wy ** 4 * cy]])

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


# ----------------------------------------------------------------------------------------
# Paths in arc length
# ----------------------------------------------------------------------------------------

class ArcLengthPath(abc.ABC):
    """A planar path parameterised by arc length ``s`` [m]."""

    @property
    @abc.abstractmethod
    def length(self) -> float:
        """Return the total length [m]."""

    @property
    @abc.abstractmethod
    def closed(self) -> bool:
        """Return whether the path is a closed loop (s wraps at ``length``)."""

    @abc.abstractmethod
    def derivatives(self, s: float) -> np.ndarray:
        """Return ``[P, P_s, P_ss, P_sss, P_ssss]`` (5, 2) at arc length ``s`` [m]."""

    def derivative_rows(self, s: float) -> list:
        """Return :meth:`derivatives` as five ``[x, y]`` lists of floats."""
        return self.derivatives(s).tolist()

    def curvature(self, s: float) -> float:
        """Return the signed curvature [1/m] at ``s`` (> 0 turning from +X to +Y)."""
        D = self.derivatives(s)
        v = D[1]
        return float((v[0] * D[2, 1] - v[1] * D[2, 0]) / (v @ v) ** 1.5)

    def _wrap(self, s: float) -> float:
        if self.closed:
            return s % self.length
        if s < -1e-9 or s > self.length + 1e-9:
            raise TrajectoryError(f'arc length {s:.3f} m is outside [0, {self.length:.3f}] m')
        return min(max(s, 0.0), self.length)


@dataclass(frozen=True)
class Line:
    """A straight of the given length [m]."""

    length: float


@dataclass(frozen=True)
class Arc:
    """A circular arc of radius [m] and signed turn angle [rad] (> 0 turns from +X to +Y)."""

    radius: float
    angle: float


def _seg_kappa(piece, s):
    """Return ``(theta, kappa, kappa', kappa'')`` inside one piece at local offset ``ds``."""
    s0, L, ka, kb, th0 = piece
    ds = s - s0
    if ka == kb:
        return th0 + ka * ds, ka, 0.0, 0.0
    dk = kb - ka
    S0, S1, S2, _, I0 = smoothstep7(ds / L)
    return th0 + ka * ds + dk * L * I0, ka + dk * S0, dk * S1 / L, dk * S2 / (L * L)


@dataclass(frozen=True, eq=False)
class SegmentPath(ArcLengthPath):
    """
    Path of constant-curvature pieces joined by smoothstep curvature transitions.

    Built by :func:`segment_path`. ``pieces`` holds ``(s_0, L, kappa_a, kappa_b, theta_0)``:
    start, length, curvature at both ends (equal: constant), heading at the start.
    """

    pieces: Tuple[Tuple[float, float, float, float, float], ...]
    X_0: float
    Y_0: float
    is_closed: bool
    node_s: Tuple[float, ...] = field(repr=False)
    node_piece: Tuple[int, ...] = field(repr=False)
    node_xy: Tuple[Tuple[float, float], ...] = field(repr=False)
    name: str = 'segments'

    @property
    def length(self) -> float:
        """Return the total length [m]."""
        p = self.pieces[-1]
        return p[0] + p[1]

    @property
    def closed(self) -> bool:
        """Return whether the path is closed."""
        return self.is_closed

    def heading_curvature(self, s: float) -> Tuple[float, float, float, float]:
        """Return ``(theta, kappa, dkappa/ds, d2kappa/ds2)`` at ``s`` [m]."""
        s = self._wrap(s)
        k = max(0, min(bisect.bisect_right(self.node_s, s) - 1, len(self.node_s) - 2))
        return _seg_kappa(self.pieces[self.node_piece[k]], s)

    def position(self, s: float) -> Tuple[float, float]:
        """
        Return ``(X, Y)`` [m] at ``s`` (8-point Gauss-Legendre from the node before it).

        Node intervals lie inside one piece (heading polynomial in s) and are short. The rule
        is the one that made the nodes (:func:`_nodes`), so the position is continuous at
        every node to rounding: with the 4-point rule it jumped there by up to 3e-5 m on
        tight arcs (|kappa| h ~ 0.3), which the C^4 check of :func:`check_reference` refused.
        """
        s = self._wrap(s)
        k = max(0, min(bisect.bisect_right(self.node_s, s) - 1, len(self.node_s) - 2))
        return self._position_from_node(k, self.pieces[self.node_piece[k]], s)

    def _position_from_node(self, k: int, piece, s: float) -> Tuple[float, float]:
        """Return ``(X, Y)`` at the wrapped ``s``, integrated from node ``k`` in ``piece``."""
        a = self.node_s[k]
        x, y = self.node_xy[k]
        h = s - a
        if h > 0.0:
            for xg, wg in _GL8:
                th = _seg_kappa(piece, a + 0.5 * h * (xg + 1.0))[0]
                x += 0.5 * h * wg * math.cos(th)
                y += 0.5 * h * wg * math.sin(th)
        return x, y

    def derivatives(self, s: float) -> np.ndarray:
        """
        Return ``[P, P_s, P_ss, P_sss, P_ssss]`` (5, 2) at ``s`` [m].

        ``P_s = T``, ``P_ss = k N``, ``P_sss = k' N - k^2 T``,
        ``P_ssss = (k'' - k^3) N - 3 k k' T`` with ``T = (cos th, sin th)``, ``N = (-sin, cos)``.
        """
        return np.array(self.derivative_rows(s))

    def derivative_rows(self, s: float) -> list:
        """Return :meth:`derivatives` as five ``[x, y]`` lists of floats (one lookup of s)."""
        s = self._wrap(s)
        k = max(0, min(bisect.bisect_right(self.node_s, s) - 1, len(self.node_s) - 2))
        piece = self.pieces[self.node_piece[k]]
        th, kap, k1, k2 = _seg_kappa(piece, s)
        x, y = self._position_from_node(k, piece, s)
        c, sn = math.cos(th), math.sin(th)
        a3, b3 = k1, -kap * kap                 # P_sss = a N + b T
        a4, b4 = k2 - kap ** 3, -3.0 * kap * k1
        return [[x, y], [c, sn], [-kap * sn, kap * c], [-a3 * sn + b3 * c, a3 * c + b3 * sn],
                [-a4 * sn + b4 * c, a4 * c + b4 * sn]]

    def curvature(self, s: float) -> float:
        """Return the signed curvature [1/m] at ``s`` (exact)."""
        return self.heading_curvature(s)[1]


def _build_pieces(items, transition, theta_0):
    """Turn items into smoothed pieces; return pieces, the raw curvature list and line map."""
    kap, lens = [], []
    for it in items:
        if isinstance(it, Line):
            if not it.length >= 0.0:
                raise TrajectoryError(f'line length must be >= 0, got {it.length}')
            kap.append(0.0)
            lens.append(float(it.length))
        elif isinstance(it, Arc):
            if not (it.radius > 0.0 and it.angle != 0.0):
                raise TrajectoryError(f'arc needs radius > 0 and a non-zero angle, got {it}')
            kap.append(math.copysign(1.0 / it.radius, it.angle))
            lens.append(abs(it.angle) * it.radius)
        else:
            raise TrajectoryError(f'unknown path item {it!r} (use Line or Arc)')
    n = len(kap)
    cut_start = [0.0] * n
    cut_end = [0.0] * n
    half = 0.5 * transition
    for i in range(n - 1):
        if kap[i] != kap[i + 1] and transition > 0.0:
            cut_end[i] = half
            cut_start[i + 1] = half
    pieces = []
    s = 0.0
    th = theta_0
    for i in range(n):
        core = lens[i] - cut_start[i] - cut_end[i]
        if core < -1e-12:
            raise TrajectoryError(
                f'item {i} ({items[i]}) is {lens[i]:.3f} m long, shorter than its '
                f'transitions ({cut_start[i] + cut_end[i]:.3f} m); shorten the transition')
        if i > 0 and cut_start[i] > 0.0:
            L = 2.0 * half
            pieces.append((s, L, kap[i - 1], kap[i], th))
            th += 0.5 * L * (kap[i - 1] + kap[i])
            s += L
        if core > 1e-12:
            pieces.append((s, core, kap[i], kap[i], th))
            th += kap[i] * core
            s += core
    return pieces, th


def _nodes(pieces, h_max):
    node_s, node_p = [], []
    for j, (s0, L, _, _, _) in enumerate(pieces):
        m = max(1, int(math.ceil(L / h_max)))
        for q in range(m):
            node_s.append(s0 + L * q / m)
            node_p.append(j)
    last = pieces[-1]
    node_s.append(last[0] + last[1])
    node_p.append(len(pieces) - 1)
    node_s = np.array(node_s)
    node_p = np.array(node_p, dtype=np.int64)
    xy = np.zeros((len(node_s), 2))
    for k in range(len(node_s) - 1):
        piece = pieces[node_p[k]]
        a, b = node_s[k], node_s[k + 1]
        h = b - a
        dx = dy = 0.0
        for xg, wg in _GL8:
            th = _seg_kappa(piece, a + 0.5 * h * (xg + 1.0))[0]
            dx += 0.5 * h * wg * math.cos(th)
            dy += 0.5 * h * wg * math.sin(th)
        xy[k + 1] = xy[k, 0] + dx, xy[k, 1] + dy
    return node_s, node_p, xy


def _close(items, transition, theta_0, free, node_spacing, name):
    """Return items whose free lines are lengthened so that the loop closes."""
    if not (isinstance(items[0], Line) and isinstance(items[-1], Line)):
        raise TrajectoryError(f'{name}: a closed path must start and end on a Line')
    turn = sum(it.angle for it in items if isinstance(it, Arc))
    k = round(turn / (2.0 * math.pi))
    if abs(turn - 2.0 * math.pi * k) > 1e-9:
        raise TrajectoryError(f'{name}: turn angles sum to {math.degrees(turn):.6f} deg, '
                              'not a multiple of 360 deg')
    heading, headings = theta_0, []
    for it in items:
        headings.append(heading)
        if isinstance(it, Arc):
            heading += it.angle

    def gap_of(its):
        pieces, _ = _build_pieces(its, transition, theta_0)
        return _nodes(pieces, node_spacing)[2][-1]

    gap = gap_of(items)
    if math.hypot(gap[0], gap[1]) < 1e-9:
        return items
    lines = [i for i, it in enumerate(items) if isinstance(it, Line)]
    if free is None:
        pairs = [(b, a) for a in reversed(lines) for b in reversed(lines)
                 if b < a and abs(math.sin(headings[a] - headings[b])) > 0.2]
        if not pairs:
            raise TrajectoryError(f'{name}: no two non-parallel lines to close the loop')
        free = pairs[0]
    groups = [(f,) if isinstance(f, int) else tuple(f) for f in free]
    if len(groups) != 2 or not all(isinstance(items[i], Line) for g in groups for i in g):
        raise TrajectoryError(f'{name}: free must name two Lines (or groups of Lines)')
    if any(abs(math.sin(headings[g[0]] - headings[i])) > 1e-9 for g in groups for i in g):
        raise TrajectoryError(f'{name}: the Lines of one free group must be parallel')
    t = np.array([[math.cos(headings[g[0]]), math.sin(headings[g[0]])] for g in groups]).T
    if abs(np.linalg.det(t)) < 0.2:
        raise TrajectoryError(f'{name}: free lines {free} are (nearly) parallel')
    items = list(items)
    for _ in range(3):
        dl = np.linalg.solve(t, -gap)
        for g, d in zip(groups, dl):
            for i in g:
                items[i] = Line(items[i].length + d / len(g))
                if items[i].length < 0.0:
                    raise TrajectoryError(
                        f'{name}: closing the loop needs line {i} to be {items[i].length:.2f} '
                        'm long (negative); lengthen the other items')
        gap = gap_of(items)
        if math.hypot(gap[0], gap[1]) < 1e-9:
            return items
    raise TrajectoryError(f'{name}: could not close the loop (gap {gap} m)')


def segment_path(items: Sequence[Union[Line, Arc]], transition: float = 10.0,
                 closed: bool = False, X_0: float = 0.0, Y_0: float = 0.0,
                 theta_0: float = 0.0, free: Optional[Tuple[int, int]] = None,
                 node_spacing: float = 2.0, name: str = 'segments') -> SegmentPath:
    """
    Build a :class:`SegmentPath` from lines and arcs, smoothed to C^4 (C^5 in fact).

    For ``closed=True`` the turn angles must sum to a multiple of 2 pi, the first and last
    items must be lines (so the wrap is smooth), and unless the loop closes by itself (e.g.
    by symmetry) the lengths of the two lines ``free`` (default: the last two lines with
    non-parallel headings) are adjusted so that the end meets the start.

    :param items: sequence of :class:`Line` and :class:`Arc`
    :param transition: curvature transition length ``L_t`` [m]; 0 keeps the raw (C^1) path
    :param closed: close the loop
    :param X_0: start X [m]
    :param Y_0: start Y [m]
    :param theta_0: start heading [rad]
    :param free: the two lines to adjust when closing: item indices, or tuples of indices of
        parallel lines that share one adjustment
    :param node_spacing: spacing of the stored position nodes [m]
    :param name: label used in messages
    """
    items = list(items)
    if not items:
        raise TrajectoryError(f'{name}: no path items')
    if transition < 0.0:
        raise TrajectoryError(f'{name}: transition must be >= 0')
    if closed:
        items = _close(items, transition, theta_0, free, node_spacing, name)
    pieces, _ = _build_pieces(items, transition, theta_0)
    ns, npc, xy = _nodes(pieces, node_spacing)
    xy = xy + np.array([X_0, Y_0])
    return SegmentPath(tuple(pieces), X_0, Y_0, bool(closed), tuple(ns.tolist()),
                       tuple(npc.tolist()), tuple(map(tuple, xy.tolist())), name)


@dataclass(frozen=True, eq=False)
class SplinePath(ArcLengthPath):
    """
    A parametric curve re-parameterised by arc length (a 7th-degree spline in s).

    Built by :func:`waypoint_path` (waypoints through a quintic B-spline) and
    :func:`offset_path` (a lateral offset along a straight baseline); ``spline`` is a scipy
    ``BSpline`` of degree 7 in s.
    """

    spline: object = field(repr=False)
    total_length: float
    is_closed: bool
    name: str = 'waypoints'

    @property
    def length(self) -> float:
        """Return the total length [m]."""
        return self.total_length

    @property
    def closed(self) -> bool:
        """Return whether the path is closed."""
        return self.is_closed

    @cached_property
    def _pieces(self):
        """Piecewise-polynomial form: breakpoints, (m, k+1, 2) coefficients, (5, k+1) factors."""
        from scipy.interpolate import BSpline, PPoly
        t, cs, k = self.spline.t, np.asarray(self.spline.c), self.spline.k
        parts = [PPoly.from_spline(BSpline(t, cs[:, j], k)) for j in range(cs.shape[1])]
        x = parts[0].x
        coef = np.stack([pp.c for pp in parts], axis=-1)      # (k+1, m, 2)
        # c[j] multiplies h^(k - j); d^nu/dh^nu h^e = e! / (e - nu)! h^(e - nu)
        e = np.arange(k, -1, -1)
        fac = np.array([[math.perm(int(ej), nu) for ej in e] for nu in range(5)], dtype=float)
        exp = np.maximum(e[None, :] - np.arange(5)[:, None], 0)
        first = max(int(np.searchsorted(x, 0.0, side='right')) - 1, 0)
        last = int(np.searchsorted(x, self.total_length, side='left'))
        return (x[first:last].tolist(),
                np.ascontiguousarray(coef[:, first:last].transpose(1, 0, 2)), fac, exp)

    def derivatives(self, s: float) -> np.ndarray:
        """Return ``[P, P_s, P_ss, P_sss, P_ssss]`` (5, 2) at ``s`` [m]."""
        s = self._wrap(s)
        x, c, fac, exp = self._pieces
        i = min(max(bisect.bisect_right(x, s) - 1, 0), len(x) - 1)
        h = s - x[i]
        return (fac * h ** exp) @ c[i]


def _arc_length_spline(curve, u0: float, u1: float, n: int, closed: bool, spacing: float):
    """
    Re-parameterise a parametric curve by arc length: ``(BSpline of degree 7 in s, length)``.

    ``curve(u, der)`` returns the ``(X, Y)`` arrays of the curve (``der = 0``) or of its
    derivative in u (``der = 1``) at the array ``u`` in ``[u0, u1]``. The arc length is
    integrated (8-point Gauss-Legendre on ``n`` intervals), inverted on a grid of ``spacing``
    by three Newton steps, and the positions there are interpolated by a 7th-degree spline
    (periodic when ``closed``), whose derivatives in s are then those of one C^6 curve.
    """
    from scipy.interpolate import make_interp_spline
    u = np.linspace(u0, u1, n + 1)
    seg = np.zeros(n)
    for xg, wg in _GL8:
        uu = u[:-1] + 0.5 * (u[1:] - u[:-1]) * (xg + 1.0)
        dx, dy = curve(uu, 1)
        seg += 0.5 * (u[1:] - u[:-1]) * wg * np.hypot(dx, dy)
    s_u = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(s_u[-1])
    m = max(64, int(math.ceil(total / spacing)))
    s_grid = np.linspace(0.0, total, m + 1)
    u_grid = np.interp(s_grid, s_u, u)
    for _ in range(3):  # Newton: make u(s_grid) exact for the arc length
        uu = np.clip(u_grid, u0, u1)
        dx, dy = curve(uu, 1)
        speed = np.hypot(dx, dy)
        idx = np.clip(np.searchsorted(u, uu, side='right') - 1, 0, n - 1)
        part = np.zeros_like(uu)
        for xg, wg in _GL8:
            q = u[idx] + 0.5 * (uu - u[idx]) * (xg + 1.0)
            ex, ey = curve(q, 1)
            part += 0.5 * (uu - u[idx]) * wg * np.hypot(ex, ey)
        u_grid = uu - (s_u[idx] + part - s_grid) / speed
    u_grid[0], u_grid[-1] = u0, u1
    xy = np.column_stack(curve(np.clip(u_grid, u0, u1), 0))
    if closed:
        xy[-1] = xy[0]
        spl = make_interp_spline(s_grid, xy, k=7, bc_type='periodic')
    else:
        spl = make_interp_spline(s_grid, xy, k=7)
    return spl, total


def waypoint_path(points: Sequence[Sequence[float]], closed: bool = True,
                  smoothing: float = 0.0, spacing: float = 0.5,
                  name: str = 'waypoints') -> SplinePath:
    """
    Fit waypoints with a quintic B-spline (C^4) and re-parameterise it by arc length.

    :param points: waypoints ``[(X, Y), ...]`` [m]; for a closed path the first point need not
        be repeated
    :param closed: periodic spline through the waypoints
    :param smoothing: ``splprep`` smoothing factor ``s`` [m^2] (0 interpolates)
    :param spacing: arc-length grid of the re-parameterisation [m]
    :param name: label used in messages
    """
    from scipy.interpolate import splev, splprep
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
        raise TrajectoryError(f'{name}: waypoints must be finite (X, Y) pairs')
    if closed and np.allclose(pts[0], pts[-1]):
        pts = pts[:-1]
    if np.any(np.hypot(*np.diff(pts, axis=0).T) < 1e-6):
        raise TrajectoryError(f'{name}: repeated consecutive waypoints')
    need = 6 if not closed else 7
    if len(pts) < need:
        raise TrajectoryError(f'{name}: a quintic spline needs at least {need} waypoints, '
                              f'got {len(pts)}')
    data = np.vstack([pts, pts[:1]]) if closed else pts
    tck, _ = splprep(data.T, k=5, s=smoothing, per=1 if closed else 0)
    spl, total = _arc_length_spline(lambda u, der: splev(u, tck, der=der), 0.0, 1.0,
                                    max(400, 40 * len(pts)), closed, spacing)
    return SplinePath(spl, total, bool(closed), name)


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


def offset_path(offset, length: float, X_0: float = 0.0, Y_0: float = 0.0,
                theta_0: float = 0.0, spacing: float = 0.5,
                name: str = 'offset') -> SplinePath:
    """
    Return the path ``x -> (x, y(x))`` along a baseline, re-parameterised by arc length.

    The baseline starts at ``(X_0, Y_0)`` with heading ``theta_0``; ``y > 0`` is to the left
    of it (towards +Y for ``theta_0 = 0``). ``offset(x)`` returns ``(y, dy/dx)`` arrays at
    the array ``x`` in ``[0, length]``; a C^4 ``y`` gives a C^4 path.

    :param offset: the lateral offset function
    :param length: baseline length [m]
    :param X_0: start X [m]
    :param Y_0: start Y [m]
    :param theta_0: baseline heading [rad]
    :param spacing: arc-length grid of the re-parameterisation [m]
    :param name: label used in messages
    """
    if not length > 0.0:
        raise TrajectoryError(f'{name}: length must be > 0')
    c, s = math.cos(theta_0), math.sin(theta_0)

    def curve(x, der):
        y, dy = offset(x)
        if der == 0:
            return X_0 + c * x - s * y, Y_0 + s * x + c * y
        return c - s * dy, s + c * dy

    n = max(400, int(math.ceil(4.0 * length / spacing)))
    spl, total = _arc_length_spline(curve, 0.0, float(length), n, False, spacing)
    return SplinePath(spl, total, False, name)


def slalom_offset(amplitude: float, wavelength: float, cycles: float, lead: float):
    """
    Return the slalom's offset function for :func:`offset_path`.

    ``y = A sin(phi(x))``: the phase rate ``phi' = k w(x)`` (``k = 2 pi / wavelength``) rises
    from 0 to k over half a wavelength after ``lead`` and falls back to 0 over the last half
    (:func:`smoothstep9`), so the path leaves and rejoins the baseline C^4-flat, every peak
    is exactly ``A`` (``|sin| = 1``), and the total phase is ``2 pi cycles`` over a baseline
    length of ``(cycles + 1/2) wavelength``.

    :param amplitude: peak lateral offset A [m]
    :param wavelength: one full left-right cycle at full phase rate [m]
    :param cycles: number of cycles (a multiple of 0.5) [1]
    :param lead: straight before the slalom [m]
    """
    k = 2.0 * math.pi / wavelength
    ramp = 0.5 * wavelength
    end = lead + cycles * wavelength + ramp

    def phase(x):
        # int_lead^x w: the rising ramp's integral, the plateau, minus the falling one's
        u_in = np.clip((x - lead) / ramp, 0.0, 1.0)
        u_out = np.clip((x - (end - ramp)) / ramp, 0.0, 1.0)
        return k * (ramp * (_smoothstep9_integral(u_in) - _smoothstep9_integral(u_out))
                    + np.clip(x - lead - ramp, 0.0, None) - np.clip(x - end, 0.0, None))

    def offset(x):
        x = np.asarray(x, dtype=float)
        a, _ = smoothstep9((x - lead) / ramp)
        b, _ = smoothstep9((end - x) / ramp)
        ph = phase(x)
        return amplitude * np.sin(ph), amplitude * np.cos(ph) * k * a * b

    return offset


def _smoothstep9_integral(u):
    """Return ``int_0^u S(v) dv`` of :func:`smoothstep9` for ``u`` in [0, 1] (1/2 at 1)."""
    u2 = u * u
    u3 = u2 * u
    return u3 * u3 * (21.0 - 60.0 * u + 67.5 * u2 - 35.0 * u3 + 7.0 * u2 * u2)


# ----------------------------------------------------------------------------------------
# Speed profiles
# ----------------------------------------------------------------------------------------

class SpeedProfile(abc.ABC):
    """Speed along a path, ``v(s)`` with three derivatives in s (C^3 gives a C^4 trajectory)."""

    @abc.abstractmethod
    def at(self, s: float) -> Tuple[float, float, float, float]:
        """Return ``(v, dv/ds, d2v/ds2, d3v/ds3)`` at ``s`` [m] (units m/s, 1/s, ...)."""

    def speed(self, s: float) -> float:
        """Return ``v`` at ``s`` [m/s]: ``at(s)[0]`` (a profile may compute it alone)."""
        return self.at(s)[0]


@dataclass(frozen=True)
class ConstantSpeed(SpeedProfile):
    """Constant speed [m/s]."""

    v: float

    def at(self, s: float) -> Tuple[float, float, float, float]:
        """Return ``(v, 0, 0, 0)``."""
        return self.v, 0.0, 0.0, 0.0


@dataclass(frozen=True)
class SinusoidalSpeed(SpeedProfile):
    """``v(s) = v_mean + amplitude sin(2 pi s / wavelength + phase)``."""

    v_mean: float       #: mean speed [m/s]
    amplitude: float    #: amplitude [m/s]
    wavelength: float   #: wavelength along the path [m]
    phase: float = 0.0  #: phase [rad]

    def at(self, s: float) -> Tuple[float, float, float, float]:
        """Return ``(v, v', v'', v''')`` at ``s`` [m]."""
        k = 2.0 * math.pi / self.wavelength
        a = k * s + self.phase
        sa, ca = math.sin(a), math.cos(a)
        A = self.amplitude
        return self.v_mean + A * sa, A * k * ca, -A * k * k * sa, -A * k ** 3 * ca


@dataclass(frozen=True)
class CurvatureSpeed(SpeedProfile):
    """
    Speed from ``w = v^2 = v_max^2 - sum_i dw_i B_i(s)``, with smoothstep plateaus B_i.

    ``bumps`` holds ``(a, b, L_r, dw)``: the plateau [a, b] (the turn), the ramp length
    before and after it, and the drop of v^2. Ramping v^2 rather than v bounds the
    longitudinal acceleration ``a = w_s / 2`` by ``35 dw / (32 L_r)``. Built by
    :func:`curvature_speed`.
    """

    v_max: float
    bumps: Tuple[Tuple[float, float, float, float], ...]
    length: float
    closed: bool

    @cached_property
    def _flat(self):
        shifts = (0.0, -self.length, self.length) if self.closed else (0.0,)
        return tuple((a - lr + sh, b + lr + sh, a + sh, b + sh, lr, dw)
                     for a, b, lr, dw in self.bumps for sh in shifts)

    @cached_property
    def _active(self):
        """
        Return ``(breaks, active)``: the sorted ends of the bumps of :attr:`_flat`.

        ``active[j]`` holds the bumps active on the open interval ``(breaks[j],
        breaks[j + 1])``, in their :attr:`_flat` order (so that :meth:`at` sums the same
        terms in the same order as a pass over all of them).
        """
        breaks = sorted({e for lo, hi, *_ in self._flat for e in (lo, hi)})
        active = []
        for j in range(len(breaks) - 1):
            mid = 0.5 * (breaks[j] + breaks[j + 1])
            active.append(tuple(f for f in self._flat if f[0] < mid < f[1]))
        return breaks, tuple(active)

    def _bumps_at(self, s: float) -> tuple:
        """Return the bumps with ``lo < s < hi``, in :attr:`_flat` order."""
        breaks, active = self._active
        j = bisect.bisect_right(breaks, s) - 1
        if j < 0 or s > breaks[-1]:
            return ()
        if s == breaks[j]:
            return tuple(f for f in self._flat if f[0] < s < f[1])
        return active[j]

    def speed(self, s: float) -> float:
        """Return ``v`` at ``s`` [m/s]: ``at(s)[0]`` by the same operations, v alone."""
        w = self.v_max ** 2
        for lo, hi, a, b, lr, dw in self._bumps_at(s):
            if lo < s < hi:
                if s < a:
                    u = (s - lo) / lr
                elif s <= b:
                    w -= dw * 1.0
                    continue
                else:
                    u = (hi - s) / lr
                if u <= 0.0:                 # S of smoothstep7, as it computes it
                    w -= dw * 0.0
                elif u >= 1.0:
                    w -= dw * 1.0
                else:
                    u2 = u * u
                    w -= dw * (u2 * u2 * (35.0 - 84.0 * u + 70.0 * u2 - 20.0 * u2 * u))
        return math.sqrt(w)

    def at(self, s: float) -> Tuple[float, float, float, float]:
        """Return ``(v, v', v'', v''')`` at ``s`` [m]."""
        w, w1, w2, w3 = self.v_max ** 2, 0.0, 0.0, 0.0
        for lo, hi, a, b, lr, dw in self._bumps_at(s):
            if lo < s < hi:
                if s < a:
                    S0, S1, S2, S3, _ = smoothstep7((s - lo) / lr)
                    sg = 1.0
                elif s <= b:
                    S0, S1, S2, S3, sg = 1.0, 0.0, 0.0, 0.0, 1.0
                else:
                    S0, S1, S2, S3, _ = smoothstep7((hi - s) / lr)
                    sg = -1.0
                w -= dw * S0
                w1 -= sg * dw * S1 / lr
                w2 -= dw * S2 / lr ** 2
                w3 -= sg * dw * S3 / lr ** 3
        v = math.sqrt(w)
        v1 = 0.5 * w1 / v
        v2 = (0.5 * w2 - v1 * v1) / v
        v3 = (0.5 * w3 - 3.0 * v1 * v2) / v
        return v, v1, v2, v3


def curvature_speed(path: ArcLengthPath, v_max: float, a_lat_max: float,
                    a_long_max: float, v_min: float = 2.0, step: float = 0.25) -> CurvatureSpeed:
    """
    Build a curvature-dependent speed: ``v <= sqrt(a_lat_max/|kappa|)``, ``|a_long| <= max``.

    Each stretch where ``sqrt(a_lat_max/|kappa|) < v_max`` gets a plateau at the lowest
    such speed (clipped to ``v_min``); v^2 ramps to ``v_max^2`` over
    ``35 (v_max^2 - v_i^2) / (32 a_long_max)`` (the smoothstep's peak slope is 35/16), and
    bumps whose ramps would overlap are merged into one plateau at the lower speed.

    :param path: the path
    :param v_max: speed on straights [m/s]
    :param a_lat_max: lateral acceleration limit [m/s^2]
    :param a_long_max: longitudinal acceleration limit [m/s^2]
    :param v_min: floor of the plateau speeds [m/s]
    :param step: curvature sampling step [m]
    """
    if not (v_max > 0.0 and a_lat_max > 0.0 and a_long_max > 0.0 and 0.0 < v_min <= v_max):
        raise TrajectoryError('curvature_speed: need v_max >= v_min > 0 and positive limits')
    L = path.length
    ss = np.arange(0.0, L, step)
    kap = np.array([abs(path.curvature(s)) for s in ss])
    v_req = np.where(kap > 0.0, np.sqrt(a_lat_max / np.maximum(kap, 1e-12)), np.inf)
    slow = v_req < v_max
    regions = []
    i = 0
    while i < len(ss):
        if slow[i]:
            j = i
            while j + 1 < len(ss) and slow[j + 1]:
                j += 1
            regions.append([ss[i] - step, ss[j] + step, max(v_min, float(v_req[i:j + 1].min()))])
            i = j + 1
        else:
            i += 1
    if path.closed and len(regions) > 1 and regions[0][0] <= 0.0 and regions[-1][1] >= L - step:
        first = regions.pop(0)
        regions[-1] = [regions[-1][0], first[1] + L, min(first[2], regions[-1][2])]

    def ramp(vp):
        return 35.0 * (v_max ** 2 - vp ** 2) / (32.0 * a_long_max)

    merged = True
    while merged and len(regions) > 1:
        merged = False
        out = [regions[0]]
        for reg in regions[1:]:
            prev = out[-1]
            if prev[1] + ramp(prev[2]) > reg[0] - ramp(reg[2]):
                out[-1] = [prev[0], reg[1], min(prev[2], reg[2])]
                merged = True
            else:
                out.append(reg)
        if path.closed and len(out) > 1:
            a, b = out[-1], out[0]
            if a[1] + ramp(a[2]) > b[0] + L - ramp(b[2]):
                out[0] = [a[0] - L, b[1], min(a[2], b[2])]
                out.pop()
                merged = True
        regions = out
    bumps = tuple((float(a), float(b), ramp(vp), v_max ** 2 - vp ** 2)
                  for a, b, vp in regions)
    if path.closed:
        for a, b, lr, _ in bumps:
            if (b + lr) - (a - lr) >= L:
                raise TrajectoryError('curvature_speed: the track is too short for the '
                                      'acceleration limit; lower v_max or raise a_long_max')
    return CurvatureSpeed(float(v_max), bumps, float(L), bool(path.closed))


# ----------------------------------------------------------------------------------------
# Time law
# ----------------------------------------------------------------------------------------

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


# ----------------------------------------------------------------------------------------
# Factories
# ----------------------------------------------------------------------------------------

def straights_and_arcs(items: Sequence[Union[Line, Arc]], speed: Union[float, SpeedProfile],
                       transition: float = 10.0, closed: bool = True,
                       name: str = 'straights_and_arcs', **kwargs) -> PathTrajectory:
    """
    Return lines and arcs smoothed to C^4, driven at ``speed`` (m/s or a profile).

    :param items: :class:`Line` and :class:`Arc` items
    :param speed: constant speed [m/s] or a :class:`SpeedProfile`
    :param transition: curvature transition length [m]
    :param closed: close the loop (see :func:`segment_path`)
    :param name: label used in messages
    :param kwargs: passed to :func:`segment_path` (start pose, ``free``)
    """
    path = segment_path(items, transition, closed, name=name, **kwargs)
    prof = ConstantSpeed(float(speed)) if isinstance(speed, (int, float)) else speed
    return PathTrajectory(path, prof, name=name)


def stadium(straight: float = 100.0, radius: float = 30.0, speed: float = 8.0,
            transition: float = 10.0) -> PathTrajectory:
    """
    Return a stadium: two straights and two 180 deg arcs (positive turns), C^4.

    :param straight: straight length [m]
    :param radius: arc radius [m]
    :param speed: constant speed [m/s]
    :param transition: curvature transition length [m]
    """
    h = 0.5 * straight
    items = [Line(h), Arc(radius, math.pi), Line(straight), Arc(radius, math.pi), Line(h)]
    return straights_and_arcs(items, speed, transition, True, name='stadium')


def general_track(v_max: float = 14.0, a_lat_max: float = 1.5,
                  a_long_max: float = 1.5, transition: float = 15.0) -> PathTrajectory:
    """
    Return the Sec. 4.3 "general trajectory": a closed track, curvature-dependent speed.

    Items (turns positive towards +Y): 200 m straight (split at the start), 90 deg R 40,
    100 m, a chicane of +45/-45 deg at R 30, 120 m, 90 deg R 25, a straight of about 414 m
    and one of about 303 m (both set by the closing solver) around a 135 deg R 50 turn, and a
    45 deg R 60 turn back onto the start straight; about 1.48 km. Speeds: ``v_max``
    on straights, ``sqrt(a_lat_max R)`` in the turns (6.1-9.5 m/s; turns closer than the
    ramps need share the lower plateau).

    :param v_max: straight-line speed [m/s]
    :param a_lat_max: lateral acceleration in the turns [m/s^2]
    :param a_long_max: longitudinal acceleration limit of the ramps [m/s^2]
    :param transition: curvature transition length [m]
    """
    d = math.radians
    items = [Line(100.0), Arc(40.0, d(90)), Line(100.0), Arc(30.0, d(45)), Arc(30.0, d(-45)),
             Line(120.0), Arc(25.0, d(90)), Line(420.0), Arc(50.0, d(135)), Line(300.0),
             Arc(60.0, d(45)), Line(100.0)]
    path = segment_path(items, transition, True, free=(7, 9), name='general_track')
    speed = curvature_speed(path, v_max, a_lat_max, a_long_max)
    return PathTrajectory(path, speed, name='general_track')


def figure_eight(radius: float = 25.0, center_distance: float = 60.0, transition: float = 10.0,
                 v_mean: float = 6.0, v_amplitude: float = 2.5) -> PathTrajectory:
    """
    Return the Sec. 4.3 "8": two loops of ``radius`` joined by two crossing straights.

    The loop centres are ``center_distance`` apart on the X axis; the start is the crossing
    point at the origin, and the first loop turns positive (towards +Y). Speed: ``v_mean +
    v_amplitude sin(4 pi s / L)``, one slow and one fast phase per loop (the paper's "strongly
    varying" profile is not given).

    :param radius: loop radius [m]
    :param center_distance: distance between the loop centres [m] (> 2 radius)
    :param transition: curvature transition length [m]
    :param v_mean: mean speed [m/s]
    :param v_amplitude: speed amplitude [m/s]
    """
    d = 0.5 * center_distance
    if not d > radius:
        raise TrajectoryError('figure_eight: center_distance must exceed twice the radius')
    gamma = math.asin(radius / d)           # tangent line vs line of centres
    turn = 2.0 * math.pi - 2.0 * gamma      # heading change on each loop
    straight = 2.0 * math.sqrt(d * d - radius * radius)
    theta_0 = 0.5 * math.pi - 0.5 * turn    # loop 1 symmetric about +X
    items = [Line(0.5 * straight), Arc(radius, turn), Line(straight), Arc(radius, -turn),
             Line(0.5 * straight)]
    # the first and last half-straights are one line: close with it and the middle one
    path = segment_path(items, transition, True, theta_0=theta_0, free=((0, 4), 2),
                        name='figure_eight')
    speed = SinusoidalSpeed(v_mean, v_amplitude, 0.5 * path.length)
    return PathTrajectory(path, speed, name='figure_eight')


def waypoint_trajectory(points: Sequence[Sequence[float]],
                        speed: Union[float, SpeedProfile, None] = None, closed: bool = True,
                        smoothing: float = 0.0, v_max: float = 10.0, a_lat_max: float = 2.0,
                        a_long_max: float = 1.5, name: str = 'waypoints') -> PathTrajectory:
    """
    Return waypoints smoothed to C^4 (quintic B-spline), at a speed or curvature speed.

    :param points: waypoints ``[(X, Y), ...]`` [m]
    :param speed: constant speed [m/s], a :class:`SpeedProfile`, or None for a
        curvature-dependent profile from ``v_max``, ``a_lat_max``, ``a_long_max``
    :param closed: closed loop
    :param smoothing: spline smoothing factor [m^2]
    :param v_max: straight-line speed of the curvature profile [m/s]
    :param a_lat_max: lateral acceleration of the curvature profile [m/s^2]
    :param a_long_max: longitudinal acceleration of the curvature profile [m/s^2]
    :param name: label used in messages
    """
    path = waypoint_path(points, closed, smoothing, name=name)
    if speed is None:
        prof = curvature_speed(path, v_max, a_lat_max, a_long_max)
    elif isinstance(speed, (int, float)):
        prof = ConstantSpeed(float(speed))
    else:
        prof = speed
    return PathTrajectory(path, prof, name=name)


def slalom(speed: float, amplitude: float, wavelength: float, cycles: float = 3.0,
           lead: Optional[float] = None, tail: Optional[float] = None, X_0: float = 0.0,
           Y_0: float = 0.0, theta_0: float = 0.0) -> PathTrajectory:
    """
    Return a slalom: a straight lead-in, ``cycles`` sine cycles of ``amplitude``, a lead-out.

    The first swing goes to the left (+Y for ``theta_0 = 0``). The slalom itself takes
    ``(cycles + 1/2) wavelength`` of baseline (:func:`slalom_offset`).

    :param speed: constant speed [m/s]
    :param amplitude: peak lateral offset [m]
    :param wavelength: length of one cycle along the baseline [m]
    :param cycles: number of cycles, a positive multiple of 0.5 [1]
    :param lead: straight before the slalom [m] (default: one wavelength)
    :param tail: straight after it [m] (default: ``lead``)
    :param X_0: start X [m]
    :param Y_0: start Y [m]
    :param theta_0: baseline heading [rad]
    """
    if not (amplitude > 0.0 and wavelength > 0.0 and speed > 0.0):
        raise TrajectoryError('slalom: need amplitude > 0, wavelength > 0 and speed > 0')
    if not (cycles >= 0.5 and abs(2.0 * cycles - round(2.0 * cycles)) < 1e-9):
        raise TrajectoryError(f'slalom: cycles must be a positive multiple of 0.5, got {cycles}')
    lead = wavelength if lead is None else float(lead)
    tail = lead if tail is None else float(tail)
    if lead < 0.0 or tail < 0.0:
        raise TrajectoryError('slalom: lead and tail must be >= 0')
    length = lead + (cycles + 0.5) * wavelength + tail
    spacing = min(0.5, wavelength / 60.0)
    path = offset_path(slalom_offset(amplitude, wavelength, cycles, lead), length, X_0, Y_0,
                       theta_0, spacing, name='slalom')
    return PathTrajectory(path, ConstantSpeed(float(speed)), name='slalom')


#: ISO 3888-1 double lane change for a car: section lengths [m] (entry, lane change, side
#: lane, lane change back, exit) and the lateral offset of the side lane [m].
ISO3888_SECTIONS = (15.0, 30.0, 25.0, 25.0, 15.0)
ISO3888_OFFSET = 3.5


def double_lane_change(speed: float, scale: float = 1.0, lead: Optional[float] = None,
                       tail: Optional[float] = None, X_0: float = 0.0, Y_0: float = 0.0,
                       theta_0: float = 0.0) -> PathTrajectory:
    """
    Return the ISO 3888-1 double lane change, every length and the offset times ``scale``.

    Centre line: straight entry (15 m), a lane change to the left by 3.5 m over 30 m, the side
    lane (25 m, offset exactly ``3.5 scale``), the change back over 25 m, the exit (15 m).
    The two changes are :func:`smoothstep9` blends of the offset (the standard's cones give
    the lanes, not the curve), so the path is C^4 and straight in the lanes.

    :param speed: constant speed [m/s]
    :param scale: factor on every length and on the offset [1]
    :param lead: entry straight [m] (default ``15 scale``)
    :param tail: exit straight [m] (default ``15 scale``)
    :param X_0: start X [m]
    :param Y_0: start Y [m]
    :param theta_0: entry heading [rad]
    """
    if not (scale > 0.0 and speed > 0.0):
        raise TrajectoryError('double_lane_change: need scale > 0 and speed > 0')
    entry, change, side, back, exit_ = (scale * L for L in ISO3888_SECTIONS)
    lead = entry if lead is None else float(lead)
    tail = exit_ if tail is None else float(tail)
    if lead < 0.0 or tail < 0.0:
        raise TrajectoryError('double_lane_change: lead and tail must be >= 0')
    A = ISO3888_OFFSET * scale
    x1 = lead
    x2 = lead + change + side

    def offset(x):
        x = np.asarray(x, dtype=float)
        a, da = smoothstep9((x - x1) / change)
        b, db = smoothstep9((x - x2) / back)
        return A * (a - b), A * (da / change - db / back)

    length = x2 + back + tail
    spacing = min(0.5, change / 60.0)
    path = offset_path(offset, length, X_0, Y_0, theta_0, spacing, name='double_lane_change')
    return PathTrajectory(path, ConstantSpeed(float(speed)), name='double_lane_change')


# ----------------------------------------------------------------------------------------
# Smoothness and feasibility check
# ----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ReferenceLimits:
    """Limits a reference must respect (defaults: the Table 1 bike)."""

    roll_max: float = math.radians(40.0)     #: steady roll implied by a_lat [rad]
    steer_max: float = math.radians(35.0)    #: steer angle implied by curvature, eq. (3) [rad]
    a_long_max: float = 6.0                  #: longitudinal acceleration [m/s^2]
    v_min: float = 0.5                       #: minimum speed (tracking mode) [m/s]
    v_max: float = 40.0                      #: maximum speed [m/s]
    l: float = 1.37                          #: wheelbase [m]
    xi: float = math.radians(26.1)           #: caster angle [rad]
    g: float = 9.80665                       #: gravity [m/s^2]
    smooth_tol: float = 1e-3                 #: relative derivative-consistency tolerance [1]

    @classmethod
    def from_params(cls, params, **overrides) -> 'ReferenceLimits':
        """Take ``l``, ``xi``, ``g`` and ``steer_max`` from a ``LagrangianParams``."""
        kw = {'l': params.l, 'xi': params.xi, 'g': params.g, 'steer_max': params.steer_max}
        kw.update(overrides)
        return cls(**kw)


@dataclass(frozen=True)
class ReferenceReport:
    """What :func:`check_reference` measured."""

    roll_max: float          #: largest implied steady roll [rad]
    steer_max: float         #: largest implied steer angle [rad]
    a_long_max: float        #: largest |tangential acceleration| [m/s^2]
    v_min: float             #: smallest speed [m/s]
    v_max: float             #: largest speed [m/s]
    kappa_max: float         #: largest |curvature| [1/m]
    smooth_residual: float   #: largest relative derivative mismatch [1]
    tau_dot_max: float       #: largest tau-rate keeping the roll limit (path mode) [1]


def _mismatch(D, dt, scales):
    """Return the (4, n) relative trapezoid mismatch of ``D_{k+1}`` against ``D_k``."""
    out = np.empty((4, D.shape[0] - 1))
    for k in range(4):
        lhs = D[1:, k] - D[:-1, k]
        rhs = 0.5 * dt * (D[1:, k + 1] + D[:-1, k + 1])
        out[k] = np.max(np.abs(lhs - rhs), axis=1) / (dt * scales[k])   # scales > 0
    return out


def _smoothness(traj, T, samples, tol):
    """
    Return ``(worst, order, t)``: the largest mismatch that survives local refinement.

    A smooth reference's trapezoid mismatch is O(dt^2) (relative); a jump's does not shrink.
    One that is C^4 but not C^5 (its snap has a kink, e.g. where a smoothstep7 ramp of the
    curvature speed profile ends) shrinks only as O(dt): at a steep kink the coarse grid, and
    finer ones, can read it above ``tol``. Points over ``tol`` on the coarse grids are
    re-checked on 10x, 100x and (around the worst step) 1000x finer local grids: a jump's
    mismatch is the same on each, a kink's shrinks (10-fold once the grid resolves it; how
    much on one level depends on where the kink falls between the nodes). A point is a jump
    when the 100x mismatch is over ``tol``, at least half the 10x one, and the 1000x one at
    least half the 100x one.
    """
    worst = (0.0, 0, 0.0)
    jumps = []
    grids = []
    for frac in (1.0, 0.73):
        ts = np.linspace(0.0, T, int(samples * frac) + 1)
        D = traj.evaluate_many(ts)
        if not np.all(np.isfinite(D)):
            bad = int(np.argmax(~np.all(np.isfinite(D.reshape(len(ts), -1)), axis=1)))
            raise ReferenceNotSmoothError(f'{traj.name}: non-finite value at t = {ts[bad]:.3f} s')
        grids.append((ts, D))
    scales = [float(np.max(np.abs(grids[0][1][:, k + 1]))) + 1e-9 for k in range(4)]
    periodic = math.isfinite(traj.period)
    for ts, D in grids:
        dt = ts[1] - ts[0]
        err = _mismatch(D, dt, scales)
        for k in range(4):
            idx = np.flatnonzero(err[k] > tol)
            if idx.size == 0:
                continue
            for i in idx[np.argsort(err[k, idx])[::-1][:20]]:
                tl = np.linspace(ts[i] - dt, ts[i + 1] + dt, 301)
                if not periodic:    # a periodic reference is evaluated across its wrap as is
                    tl = tl[(tl >= 0.0) & (tl <= T)]
                if tl.size < 21:
                    tl = np.linspace(ts[i], ts[i + 1], 301)
                e10 = float(np.max(_mismatch(traj.evaluate_many(tl[::10]), tl[10] - tl[0],
                                             scales)[k]))
                err100 = _mismatch(traj.evaluate_many(tl), tl[1] - tl[0], scales)[k]
                e = float(np.max(err100))
                if e > tol and e > 0.5 * e10:      # did not shrink: once more, 10x finer
                    j = int(np.argmax(err100))
                    tf = np.linspace(tl[max(j - 1, 0)], tl[min(j + 2, tl.size - 1)], 31)
                    e1000 = float(np.max(_mismatch(traj.evaluate_many(tf), tf[1] - tf[0],
                                                   scales)[k]))
                    if e1000 > 0.5 * e:                 # does not shrink: a jump
                        jumps.append((k, float(ts[i]), e))
    if jumps:       # the largest; of those within 10 % of it, the earliest
        e_max = max(e for _, _, e in jumps)
        t, k, e = min((t, k, e) for k, t, e in jumps if e >= 0.9 * e_max)
        worst = (e, k, t)
    return worst


def check_reference(traj: Trajectory, limits: ReferenceLimits = ReferenceLimits(),
                    mode: str = 'tracking', samples: int = 6000) -> ReferenceReport:
    """
    Refuse a reference that is not C^4 or is infeasible; return what was measured.

    Smoothness: on two offset grids, each stated derivative ``D_k`` (k = 0..3) must
    integrate (trapezoid) to the change of ``D_{k-1}``; a jump in any of position ... snap,
    or a wrong derivative, breaks this. Feasibility, from the sampled derivatives: speed
    within ``[v_min, v_max]``, implied steady roll ``atan(a_n / g)``, implied steer angle from
    ``sigma = l kappa`` by eq. (3), and tangential acceleration. In ``mode='path'`` (a
    velocity-field reference, whose time law is tau) only the geometry is enforced (steer
    angle, smoothness); the roll limit is reported as ``tau_dot_max``.

    :param traj: the reference
    :param limits: the limits
    :param mode: ``'tracking'`` or ``'path'``
    :param samples: grid size per check
    :raises ReferenceNotSmoothError: not C^4 (names the order and the time)
    :raises InfeasibleReferenceError: a limit is exceeded (names the value, limit and time)
    """
    if mode not in ('tracking', 'path'):
        raise TrajectoryError(f"mode must be 'tracking' or 'path', got {mode!r}")
    T = traj.span
    worst = _smoothness(traj, T, samples, limits.smooth_tol)
    names = ('position', 'velocity (1st derivative)', 'acceleration (2nd derivative)',
             'jerk (3rd derivative)', 'snap (4th derivative)')
    if worst[0] > limits.smooth_tol:
        k = worst[1]
        raise ReferenceNotSmoothError(
            f'{traj.name}: not C^4: the change of the {names[k]} near t = {worst[2]:.3f} s '
            f'is not the integral of the stated {names[k + 1]} (relative mismatch '
            f'{worst[0]:.2e} > {limits.smooth_tol:.0e}, also on a 100x finer grid): one of them '
            'jumps there, or the stated derivative is wrong')
    tgrid = np.linspace(0.0, T, samples + 1)
    D = traj.evaluate_many(tgrid)
    vel, acc = D[:, 1], D[:, 2]
    speed = np.hypot(vel[:, 0], vel[:, 1])
    cross = vel[:, 0] * acc[:, 1] - vel[:, 1] * acc[:, 0]
    sp = np.maximum(speed, 1e-9)
    a_n = np.abs(cross) / sp
    a_t = (vel[:, 0] * acc[:, 0] + vel[:, 1] * acc[:, 1]) / sp
    kappa = np.abs(cross) / sp ** 3
    roll = np.arctan(a_n / limits.g)
    c_phi = np.cos(roll) if mode == 'tracking' else np.ones_like(roll)
    steer = np.arctan(limits.l * kappa * c_phi / math.cos(limits.xi))
    a_n_max = float(a_n.max())
    tau_dot = (math.sqrt(limits.g * math.tan(limits.roll_max) / a_n_max) if a_n_max > 0.0
               else math.inf)
    rep = ReferenceReport(float(roll.max()), float(steer.max()), float(np.abs(a_t).max()),
                          float(speed.min()), float(speed.max()), float(kappa.max()),
                          worst[0], tau_dot)

    def refuse(what, vals, lim, unit, conv=1.0):
        i = int(np.argmax(vals))
        raise InfeasibleReferenceError(
            f'{traj.name}: infeasible: {what} {vals[i] * conv:.2f} {unit} at t = '
            f'{tgrid[i]:.2f} s exceeds the limit {lim * conv:.2f} {unit} (speed '
            f'{speed[i]:.2f} m/s, radius {1.0 / max(kappa[i], 1e-12):.1f} m)')

    deg = 180.0 / math.pi
    if rep.steer_max > limits.steer_max:
        refuse('implied steer angle', steer, limits.steer_max, 'deg', deg)
    if mode == 'tracking':
        if rep.roll_max > limits.roll_max:
            refuse('implied steady roll', roll, limits.roll_max, 'deg', deg)
        if rep.a_long_max > limits.a_long_max:
            refuse('longitudinal acceleration', np.abs(a_t), limits.a_long_max, 'm/s^2')
        if rep.v_min < limits.v_min:
            i = int(np.argmin(speed))
            raise InfeasibleReferenceError(
                f'{traj.name}: infeasible: speed {speed[i]:.3f} m/s at t = {tgrid[i]:.2f} s '
                f'is below the minimum {limits.v_min:.2f} m/s (the EIC divides by v_rx)')
        if rep.v_max > limits.v_max:
            refuse('speed', speed, limits.v_max, 'm/s')
    return rep
