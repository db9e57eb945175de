"""
Paths in arc length: straights and arcs, splines through waypoints, lateral offsets.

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
  same arc-length re-parameterisation.
- :func:`slalom_path`: a slalom defined by its curvature in arc length: a sine-generated body
  (:func:`slalom_body`: peaks of the amplitude, cycles of the wavelength along the
  baseline) between two ramps of :data:`SLALOM_RAMP_HALF_WAVES` half-waves that raise the
  curvature's amplitude step by step, so that the ramps' curvature and curvature rate never
  exceed the body's.
"""

import abc
import bisect
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
import math
from typing import Optional, Sequence, Tuple, Union

import numpy as np

from .base import _GL8, smoothstep7, smoothstep9
from ..errors import TrajectoryError

__all__ = ['ArcLengthPath', 'Line', 'Arc', 'SegmentPath', 'segment_path', 'SplinePath',
           'waypoint_path', 'offset_path', 'SLALOM_RAMP_HALF_WAVES', 'SLALOM_STEEPEST',
           'slalom_baseline', 'slalom_body', 'slalom_path']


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

    A closed path is periodic. An open one starts and ends straight: its second and third
    derivatives vanish at the end points (natural ends), so the curvature and its rate are
    zero there and grow through the first waypoint interval to the body's. A free end (the
    spline's own, not-a-knot) would extrapolate the curvature of the last waypoints instead:
    on random points its end intervals asked several times the body's curvature and roll
    rate. With smoothing, the points are first smoothed (``splprep``), then interpolated so.

    :param points: waypoints ``[(X, Y), ...]`` [m]; for a closed path the first point need not
        be repeated
    :param closed: periodic spline through the waypoints
    :param smoothing: ``splprep`` smoothing factor ``s`` [m^2] (0 interpolates)
    :param spacing: arc-length grid of the re-parameterisation [m]
    :param name: label used in messages
    """
    from scipy.interpolate import make_interp_spline, splev, splprep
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
    if closed:
        tck, _ = splprep(np.vstack([pts, pts[:1]]).T, k=5, s=smoothing, per=1)

        def curve(u, der):
            return splev(u, tck, der=der)
    else:
        tck, u = splprep(pts.T, k=5, s=smoothing)     # u: the chord-length parameter
        fit = np.column_stack(splev(u, tck)) if smoothing > 0.0 else pts
        natural = [(2, [0.0, 0.0]), (3, [0.0, 0.0])]
        spl5 = make_interp_spline(u, fit, k=5, bc_type=(natural, natural))

        def curve(u, der):
            return tuple(spl5(u, der).T)
    spl, total = _arc_length_spline(curve, 0.0, 1.0, max(400, 40 * len(pts)), closed, spacing)
    return SplinePath(spl, total, bool(closed), name)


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


#: Half-waves of the slalom's lead-in ramp, and of its lead-out [1]
SLALOM_RAMP_HALF_WAVES = 3
#: Largest ``amplitude / wavelength`` of a slalom, ``H0(pi/2) / (4 J0(pi/2))``: its body then
#: crosses the baseline at 90 deg (a steeper one would turn back along it) [1]
SLALOM_STEEPEST = 0.3980818985683826


def slalom_body(amplitude: float, wavelength: float) -> Tuple[float, float]:
    """
    Return ``(theta_m, k)``: the heading amplitude [rad] and wavenumber [1/m] of a slalom body.

    The body is the sine-generated curve of curvature ``kappa(s) = theta_m k sin(k s)`` in
    arc length ``s``, heading ``-theta_m cos(k s)`` about the baseline. One cycle advances
    ``2 pi J0(theta_m) / k`` along the baseline and the peak offset is
    ``pi H0(theta_m) / (2 k)`` (``J0`` the Bessel, ``H0`` the Struve function), so
    ``amplitude / wavelength = H0(theta_m) / (4 J0(theta_m))`` fixes ``theta_m`` (about
    ``2 pi amplitude / wavelength`` for a flat slalom, where the body is the sine
    ``amplitude sin(2 pi x / wavelength)`` to first order). Its curvature peaks at
    ``theta_m k`` and its curvature rate at ``theta_m k^2``.

    :param amplitude: peak lateral offset of the body [m]
    :param wavelength: baseline length of one cycle [m]
    :raises TrajectoryError: not positive, or steeper than :data:`SLALOM_STEEPEST`
    """
    from scipy.optimize import brentq
    from scipy.special import j0, struve
    if not (amplitude > 0.0 and wavelength > 0.0):
        raise TrajectoryError('slalom: need amplitude > 0 and wavelength > 0')
    ratio = amplitude / wavelength
    if not ratio < SLALOM_STEEPEST:
        raise TrajectoryError(
            f'slalom: amplitude / wavelength = {ratio:.3f} is too steep (at most '
            f'{SLALOM_STEEPEST:.3f}: the path would cross its baseline at 90 deg or more); '
            'use a longer wavelength or a smaller amplitude')
    theta_m = brentq(lambda th: struve(0, th) / (4.0 * j0(th)) - ratio, 1e-300,
                     0.5 * math.pi, xtol=1e-15, rtol=1e-15)
    return float(theta_m), float(2.0 * math.pi * j0(theta_m) / wavelength)


def _ramp_weights(eps: float) -> Tuple[float, ...]:
    """Return the ramp's amplitude steps: binomial (1/4, 1/2, 1/4), the first two by ``eps``."""
    n = SLALOM_RAMP_HALF_WAVES - 1
    b = [math.comb(n, j) / 2.0 ** n for j in range(n + 1)]
    b[0] += eps
    b[1] -= eps
    return tuple(b)


def _ramp(phi, weights):
    """Return the ramp ``W(phi)``: one smoothstep9 step of ``weights[j]`` on half-wave ``j``."""
    return sum(w * smoothstep9(phi / math.pi - j)[0] for j, w in enumerate(weights))


def _slalom_integrate(phi, theta_m, weights, end=None):
    """
    Return heading [rad] and ``k x``, ``k y`` at the phase nodes ``phi`` (from phi = 0).

    The curvature is ``theta_m k W(phi) W(end - phi) sin(phi)`` (``W(end - phi)`` left out
    without ``end``), so the heading is ``theta_m int W sin dphi``; 8-point Gauss-Legendre on
    each node interval, nested for the positions. Nodes on the half-wave boundaries keep every
    interval inside one polynomial piece of ``W``.
    """
    x_g = np.array([x for x, _ in _GL8])
    w_g = np.array([w for _, w in _GL8])

    def kap(p):
        out = _ramp(p, weights) * np.sin(p)
        return out if end is None else out * _ramp(end - p, weights)
    a, h = phi[:-1], np.diff(phi)
    pts = a[:, None] + 0.5 * h[:, None] * (x_g + 1.0)
    dth = np.sum(0.5 * h[:, None] * w_g * kap(pts), axis=1)
    th0 = np.concatenate(([0.0], np.cumsum(dth)))
    hp = pts - a[:, None]                                   # node to each GL point
    sub = a[:, None, None] + 0.5 * hp[:, :, None] * (x_g + 1.0)
    th_pts = theta_m * (th0[:-1, None] + np.sum(0.5 * hp[:, :, None] * w_g * kap(sub), axis=2))
    dx = np.sum(0.5 * h[:, None] * w_g * np.cos(th_pts), axis=1)
    dy = np.sum(0.5 * h[:, None] * w_g * np.sin(th_pts), axis=1)
    return (theta_m * th0, np.concatenate(([0.0], np.cumsum(dx))),
            np.concatenate(([0.0], np.cumsum(dy))))


def _ramp_nodes(per_half_wave: int, half_waves: int) -> np.ndarray:
    return np.linspace(0.0, half_waves * math.pi, half_waves * per_half_wave + 1)


@lru_cache(maxsize=64)
def _slalom_design(amplitude: float, wavelength: float):
    """Return ``(theta_m, k, weights, ramp baseline length [m])`` of a slalom."""
    from scipy.optimize import brentq
    theta_m, k = slalom_body(amplitude, wavelength)
    n = SLALOM_RAMP_HALF_WAVES
    phi = _ramp_nodes(64, n)

    def offset(eps):        # the body's centre line off the baseline, per theta_m [1/k]
        return _slalom_integrate(phi, theta_m, _ramp_weights(eps))[2][-1] / theta_m
    # the heading at the ramp's end is the body's for any weights (each step is centred on a
    # curvature peak); the first two weights move the body onto the baseline (eps = 0 does
    # to first order in theta_m)
    eps = brentq(offset, -0.1, 0.1, xtol=1e-15) if abs(offset(0.0)) > 1e-15 else 0.0
    weights = _ramp_weights(eps)
    x_ramp = _slalom_integrate(phi, theta_m, weights)[1][-1] / k
    return theta_m, k, weights, float(x_ramp)


def slalom_baseline(amplitude: float, wavelength: float, cycles: float) -> float:
    """
    Return the baseline length [m] of a slalom (:func:`slalom_path`) without lead and tail.

    ``cycles`` wavelengths of body and the two ramps (a little over
    ``SLALOM_RAMP_HALF_WAVES / 2`` wavelengths each: a ramp's heading is smaller than the
    body's, so it advances more along the baseline).
    """
    _, _, _, x_ramp = _slalom_design(float(amplitude), float(wavelength))
    return 2.0 * x_ramp + float(cycles) * float(wavelength)


def slalom_path(amplitude: float, wavelength: float, cycles: float, lead: float = 0.0,
                tail: float = 0.0, X_0: float = 0.0, Y_0: float = 0.0, theta_0: float = 0.0,
                spacing: float = 0.5, name: str = 'slalom') -> SplinePath:
    """
    Return a slalom along a straight baseline: lead, ramp, ``cycles`` cycles, ramp, tail.

    The curvature in arc length is ``kappa = theta_m k W sin(phi)``, ``phi = k (s - lead)``,
    with the body's ``theta_m, k`` (:func:`slalom_body`; its peaks are the amplitude, one
    cycle is a wavelength along the baseline). The amplitude ``W`` of the curvature rises
    from 0 to 1 over the first :data:`SLALOM_RAMP_HALF_WAVES` half-waves, in one
    :func:`smoothstep9` step per half-wave centred on its curvature peak, of a quarter, a half
    and a quarter (binomial), and falls back mirrored over the last ones. So:

    - ``|kappa| <= theta_m k W <= theta_m k`` and ``|kappa'| <= theta_m k^2``
      (``W^2 + (W' / k)^2 <= 1`` on the ramps): no curvature, curvature rate or steady-turn
      roll rate ``d/dt atan(v^2 kappa / g)`` of a ramp exceeds the body's (whose largest
      roll rate is at its crossings of the baseline, where ``kappa = 0``);
    - the heading at the end of the ramp is exactly the body's (each step is centred on a
      curvature peak), and the first two steps are adjusted (by ``eps``, of order
      ``theta_m^2``) so that the body is centred on the baseline: the lead-out, mirrored
      (point- or line-symmetric about the middle), rejoins it on the lead-in's line;
    - the path is C^4 (``W`` is C^4: the curvature C^4 in s), straight on lead and tail;
    - the ramps' own peaks are below the amplitude but for the last one, up to about 1.5 %
      above it.

    Positions: quadrature of the heading on nodes of ``spacing`` or finer (aligned to the
    half-waves), then one 7th-degree interpolating spline in arc length (as
    :class:`SplinePath`).

    :param amplitude: peak lateral offset of the body [m]
    :param wavelength: baseline length of one body cycle [m]
    :param cycles: full-amplitude cycles, a positive multiple of 0.5 [1]
    :param lead: straight before the first ramp [m]
    :param tail: straight after the last ramp [m]
    :param X_0: start X [m]
    :param Y_0: start Y [m]
    :param theta_0: baseline heading [rad]
    :param spacing: largest node spacing [m]
    :param name: label used in messages
    """
    from scipy.interpolate import make_interp_spline
    if not (cycles >= 0.5 and abs(2.0 * cycles - round(2.0 * cycles)) < 1e-9):
        raise TrajectoryError(f'{name}: cycles must be a positive multiple of 0.5, got {cycles}')
    if lead < 0.0 or tail < 0.0:
        raise TrajectoryError(f'{name}: lead and tail must be >= 0')
    theta_m, k, weights, _ = _slalom_design(float(amplitude), float(wavelength))
    half_waves = 2 * SLALOM_RAMP_HALF_WAVES + int(round(2.0 * cycles))
    end = half_waves * math.pi
    per = max(8, int(math.ceil(math.pi / (k * spacing))))
    phi = _ramp_nodes(per, half_waves)
    th, kx, ky = _slalom_integrate(phi, theta_m, weights, end)
    x_sl, y_sl = lead + kx / k, ky / k
    s_sl = lead + phi / k
    parts_s, parts_x, parts_y = [], [], []
    if lead > 0.0:
        s_lead = np.linspace(0.0, lead, max(1, int(math.ceil(lead / spacing))) + 1)[:-1]
        parts_s.append(s_lead)
        parts_x.append(s_lead)
        parts_y.append(np.zeros_like(s_lead))
    parts_s.append(s_sl)
    parts_x.append(x_sl)
    parts_y.append(y_sl)
    if tail > 0.0:
        d = np.linspace(0.0, tail, max(1, int(math.ceil(tail / spacing))) + 1)[1:]
        parts_s.append(s_sl[-1] + d)
        parts_x.append(x_sl[-1] + d * math.cos(th[-1]))
        parts_y.append(y_sl[-1] + d * math.sin(th[-1]))
    s_all = np.concatenate(parts_s)
    bx, by = np.concatenate(parts_x), np.concatenate(parts_y)
    c, sn = math.cos(theta_0), math.sin(theta_0)
    xy = np.column_stack([X_0 + c * bx - sn * by, Y_0 + sn * bx + c * by])
    spl = make_interp_spline(s_all, xy, k=7)
    return SplinePath(spl, float(s_all[-1]), False, name)
