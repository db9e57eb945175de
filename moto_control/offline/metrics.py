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
    chunk = max(1, 2_000_000 // max(len(a), 1))
    for i in range(0, len(pts), chunk):
        p = pts[i:i + chunk]
        ap = p[:, None, :] - a[None, :, :]
        u = np.clip(np.einsum('nmk,mk->nm', ap, d) / seg2, 0.0, 1.0)
        off = ap - u[:, :, None] * d[None, :, :]
        d2 = np.einsum('nmk,nmk->nm', off, off)
        j = np.argmin(d2, axis=1)
        rows = np.arange(len(p))
        dist[i:i + chunk] = np.sqrt(d2[rows, j])
        cross = d[j, 0] * ap[rows, j, 1] - d[j, 1] * ap[rows, j, 0]
        signed[i:i + chunk] = np.where(cross >= 0.0, 1.0, -1.0) * dist[i:i + chunk]
        s[i:i + chunk] = s0[j] + u[rows, j] * seg[j]
    return dist, signed, s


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


def reference_polyline(traj, spacing: float = 0.2, max_vertices: int = 40000) -> np.ndarray:
    """
    Return an (M, 2) polyline of a reference over its span (closed again when periodic).

    Vertices are equally spaced in the reference's parameter, about ``spacing`` apart (at
    least 1000). A chord of length h deviates from an arc of radius R by ``h^2 / (8 R)``:
    0.2 m on a 2 m radius is 2.5 mm.

    :param traj: a :class:`~moto_control.references.Trajectory`
    :param spacing: target vertex spacing along the path [m]
    :param max_vertices: cap on the number of vertices [1]
    """
    T = traj.span
    n = 1000
    pts = traj.evaluate_many(np.linspace(0.0, T, n + 1))[:, 0, :]
    length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    if length > n * spacing:
        n = int(min(max_vertices, math.ceil(length / spacing)))
        pts = traj.evaluate_many(np.linspace(0.0, T, n + 1))[:, 0, :]
    if math.isfinite(traj.period):
        pts[-1] = pts[0]
    return pts


def cross_track(traj, xy, spacing: float = 0.2) -> np.ndarray:
    """
    Return the signed cross-track error [m] of positions to a reference's path.

    Positive left of the path's direction (towards +Y of a path along +X).

    :param traj: the reference
    :param xy: (N, 2) positions [m]
    :param spacing: vertex spacing of the path polyline [m]
    """
    return polyline_errors(xy, reference_polyline(traj, spacing))[1]


def closest_distances(traj, points) -> np.ndarray:
    """
    Return the distance of each point to the curve: its closest point's (foot's) distance [m].

    :param traj: a :class:`~moto_control.references.Trajectory`
    :param points: ``(x, y)`` pairs [m]
    """
    return np.array([traj.closest_point(x, y).distance for x, y in points])
