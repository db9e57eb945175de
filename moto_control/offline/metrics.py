"""
Closed-loop metrics: path errors from positions (no ROS; used by bag_report, sweep, benches).

The cross-track error is the distance from a position to the nearest point of the reference
*path* (a polyline through it), not to the moving reference point: a bike that lags along the
path but is on it has no cross-track error. :func:`reference_polyline` samples a
:class:`~moto_control.references.Trajectory` into such a polyline (closed again for a
periodic reference). :func:`closest_distances` measures the same against the curve itself
(:meth:`~moto_control.references.Trajectory.closest_point`, one search a point: slower).
"""

import math

import numpy as np

__all__ = ['ERROR_WINDOW_START', 'closest_distances', 'cross_track', 'finite_max_abs',
           'polyline_errors', 'reference_polyline', 'rms']

#: Samples before this time after the first are left out of the error statistics [s].
ERROR_WINDOW_START = 5.0


def polyline_errors(points, polyline):
    """
    Project points onto a polyline.

    Each point is projected onto every segment that can be its nearest (a k-d tree of the
    segments' midpoints rules the others out: a segment is no nearer than its midpoint's
    distance less its half length) and the nearest is kept, the first of equals in the
    polyline's order: the numbers of projecting onto all segments, bit for bit
    (:func:`_project`), in a few hundredths of the time.

    :param points: (N, 2) positions [m]
    :param polyline: (M, 2) vertices [m], M >= 2
    :returns: ``(distance, signed, s)``: distance to the polyline [m], the same signed
        (positive left of the polyline's direction) [m], and the arc length of the projection
        [m]
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    poly = np.asarray(polyline, dtype=float).reshape(-1, 2)
    a, d = poly[:-1], np.diff(poly, axis=0)
    seg2 = np.einsum('ij,ij->i', d, d)
    keep = seg2 > 0.0
    a, d, seg2 = a[keep], d[keep], seg2[keep]
    seg = np.sqrt(seg2)
    s0 = np.concatenate(([0.0], np.cumsum(seg)[:-1]))
    dist = np.empty(len(pts))
    signed = np.empty(len(pts))
    s = np.empty(len(pts))
    finite = np.isfinite(pts).all(axis=1)
    if len(a) <= _PRUNE_MIN_SEGMENTS or not finite.any() \
            or not np.isfinite(a).all() or not np.isfinite(d).all():
        _project_all(pts, a, d, seg2, seg, s0, dist, signed, s)
        return dist, signed, s
    if not finite.all():                  # NaN or infinite points: against every segment
        bad = np.flatnonzero(~finite)
        out = [np.empty(len(bad)) for _ in range(3)]
        _project_all(pts[bad], a, d, seg2, seg, s0, *out)
        dist[bad], signed[bad], s[bad] = out
    from scipy.spatial import cKDTree
    half = 0.5 * seg
    mid = a + 0.5 * d
    tree = cKDTree(mid)
    good = np.flatnonzero(finite)
    # a segment's midpoint bounds the distance to it from above: the nearest midpoint's
    # distance bounds the nearest segment's; a segment whose midpoint is further than that
    # plus its half length cannot be nearer (the slack covers rounding)
    near, _ = tree.query(pts[good])
    scale = 1e-9 * (1.0 + float(np.max(np.abs(mid))) + float(np.max(np.abs(pts[good]))))
    h_max = float(half.max())
    for i in range(0, len(good), _BLOCK):
        rows = good[i:i + _BLOCK]
        p = pts[rows]
        lo, hi = p.min(axis=0), p.max(axis=0)
        centre = 0.5 * (lo + hi)
        radius = 0.5 * float(np.hypot(*(hi - lo))) + float(near[i:i + _BLOCK].max()) \
            + h_max + scale
        cand = np.array(sorted(tree.query_ball_point(centre, radius)), dtype=np.intp)
        out = [np.empty(len(rows)) for _ in range(3)]
        _project(p, a[cand], d[cand], seg2[cand], seg[cand], s0[cand], *out)
        dist[rows], signed[rows], s[rows] = out
    return dist, signed, s


#: polylines of at most this many segments are projected onto whole [1]
_PRUNE_MIN_SEGMENTS = 64
#: consecutive points projected onto one candidate set [1]
_BLOCK = 32


def _project_all(pts, a, d, seg2, seg, s0, dist, signed, s):
    """Project ``pts`` onto every segment, in chunks of about 2e6 point-segment pairs."""
    chunk = max(1, 2_000_000 // max(len(a), 1))
    for i in range(0, len(pts), chunk):
        sl = slice(i, i + chunk)
        _project(pts[sl], a, d, seg2, seg, s0, dist[sl], signed[sl], s[sl])


def _project(p, a, d, seg2, seg, s0, dist, signed, s):
    """
    Write each point's projection onto the nearest of the segments ``a + u d``, u in [0, 1].

    Into ``dist``, ``signed`` and ``s``; the first of equally near segments wins.
    """
    ap = p[:, None, :] - a[None, :, :]
    u = np.clip(np.einsum('nmk,mk->nm', ap, d) / seg2, 0.0, 1.0)
    off = ap - u[:, :, None] * d[None, :, :]
    d2 = np.einsum('nmk,nmk->nm', off, off)
    j = np.argmin(d2, axis=1)
    rows = np.arange(len(p))
    dist[:] = np.sqrt(d2[rows, j])
    cross = d[j, 0] * ap[rows, j, 1] - d[j, 1] * ap[rows, j, 0]
    signed[:] = np.where(cross >= 0.0, 1.0, -1.0) * dist
    s[:] = s0[j] + u[rows, j] * seg[j]


def finite_max_abs(values):
    """Return the largest finite ``|value|``, or None if there is none."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return float(np.max(np.abs(values))) if len(values) else None


def rms(values):
    """Return the RMS of the finite values, or None if there are none."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return float(np.sqrt(np.mean(values ** 2))) if len(values) else None


def reference_polyline(traj, spacing: float = 0.2, max_vertices: int = 40000,
                       first=None) -> np.ndarray:
    """
    Return an (M, 2) polyline of a reference over its span (closed again when periodic).

    Vertices are equally spaced in the reference's parameter, about ``spacing`` apart (at
    least 1000). A chord of length h deviates from an arc of radius R by ``h^2 / (8 R)``:
    0.2 m on a 2 m radius is 2.5 mm.

    :param traj: a :class:`~moto_control.references.Trajectory`
    :param spacing: target vertex spacing along the path [m]
    :param max_vertices: cap on the number of vertices [1]
    :param first: the positions at ``numpy.linspace(0, traj.span, 1001)`` when the caller
        has them (the first 1000-segment pass, not evaluated again)
    """
    T = traj.span
    n = 1000
    if first is None:
        pts = traj.evaluate_many(np.linspace(0.0, T, n + 1))[:, 0, :]
    else:
        pts = np.array(first, dtype=float).reshape(n + 1, 2)
    length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    if length > n * spacing:
        n = int(min(max_vertices, math.ceil(length / spacing)))
        pts = traj.evaluate_many(np.linspace(0.0, T, n + 1))[:, 0, :]
    if math.isfinite(traj.period):
        pts[-1] = pts[0]
    return pts


def cross_track(traj, xy, spacing: float = 0.2, first=None) -> np.ndarray:
    """
    Return the signed cross-track error [m] of positions to a reference's path.

    Positive left of the path's direction (towards +Y of a path along +X).

    :param traj: the reference
    :param xy: (N, 2) positions [m]
    :param spacing: vertex spacing of the path polyline [m]
    :param first: :func:`reference_polyline`'s ``first``
    """
    return polyline_errors(xy, reference_polyline(traj, spacing, first=first))[1]


def closest_distances(traj, points) -> np.ndarray:
    """
    Return the distance of each point to the curve: its closest point's (foot's) distance [m].

    :param traj: a :class:`~moto_control.references.Trajectory`
    :param points: ``(x, y)`` pairs [m]
    """
    return np.array([traj.closest_point(x, y).distance for x, y in points])
