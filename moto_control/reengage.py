"""
Re-engagement: acquire a reference's parameter from a bike that is already moving (no ROS).

A controller that starts, restarts (its process or after a new epoch of the plant) or leaves
its safe command while the bike is moving must not take the reference up where it left it (or
at ``tau = 0``): in fault case 1 of test/test_faults.py, a restarted ``controller_node`` put the
reference point back at (0, 40), 31 m from the bike; the steer rate went to +3 rad/s, then to
-3 rad/s, and the bike fell 0.7 s later. :func:`acquire` returns the parameter of the point
of the reference nearest the bike, on a branch that runs the way the bike is going:

- **path following** (velocity field, eqs. 65-67): tau of the projection of the bike on the
  path, so the field starts with a small error, ``lambda1`` near 1 and ``tau' = lambda1``;
- **tracking** (a time reference ``P(t)``): the reference is *re-timed*: its time base is
  offset so that the reference point now is that nearest point (the caller sets
  ``t0 = now - tau``); the reference then runs on at its own speed from beside the bike.

"Nearest" is over the whole reference (every local minimum of the distance, each refined by
:meth:`~moto_control.references.Trajectory.closest_point`). Where the path crosses itself
(the eight of eq. 68) or runs back close by, a branch whose tangent points against the
bike's velocity (``P' . v <= 0``) is passed over while the bike moves faster than
``min_speed``. The reference point the controller already holds is kept when it is within
``keep_radius`` of the bike (a short gap, the usual start on the reference's first point): an
acquisition then changes nothing, so a run that never left its reference is unchanged.

The first commands after an acquisition are continuous with the bike's steer and speed
because the EIC's own states start from the measured state
(:func:`moto_control.eic.eic_init`: the commanded acceleration is the one the yaw rate
already gives, ``phi_e`` the equilibrium roll of the measured steer and speed, ``sigma_c`` the
measured steer) and the reference error is small.

Units: SI; the frame is whatever the reference's numbers are in (the ROS node passes the ENU
reference with the bike's ENU position and velocity). No ROS imports.
"""

import math
from typing import NamedTuple, Optional

import numpy as np

from .references import Trajectory

__all__ = ['Acquisition', 'acquire', 'KEEP_RADIUS', 'MIN_SPEED']

#: the reference point in hand is kept when it is this close to the bike [m]
KEEP_RADIUS = 2.0
#: below this speed the direction of travel is not used to choose a branch [m/s]
MIN_SPEED = 0.5
#: vertices of the coarse search over the reference's span
_GRID = 2000


class Acquisition(NamedTuple):
    """The outcome of :func:`acquire`."""

    tau: float          #: the reference parameter to use (time or path parameter) [s]
    X: float            #: the reference point there [m]
    Y: float            #: the reference point there [m]
    distance: float     #: from the bike to that point [m]
    alignment: float    #: cosine between the tangent there and the bike's velocity [1]
    kept: bool          #: True: the parameter in hand was kept (close enough already)
    jump: float         #: distance the reference point moved by the acquisition [m]


def _point(traj: Trajectory, tau: float):
    D = traj.evaluate(_wrap(traj, tau))
    return D[0], D[1]


def _wrap(traj: Trajectory, tau: float) -> float:
    if math.isfinite(traj.period):
        return tau % traj.period
    return min(max(tau, 0.0), traj.t_end)


def _alignment(tangent, vx: float, vy: float) -> float:
    nt = math.hypot(tangent[0], tangent[1])
    nv = math.hypot(vx, vy)
    if nt <= 1e-12 or nv <= 1e-12:
        return 1.0
    return float((tangent[0] * vx + tangent[1] * vy) / (nt * nv))


def acquire(traj: Trajectory, X: float, Y: float, vx: float, vy: float,
            tau: Optional[float] = None, keep_radius: float = KEEP_RADIUS,
            min_speed: float = MIN_SPEED) -> Acquisition:
    """
    Return the reference parameter to (re-)engage a bike at ``(X, Y)`` moving at ``(vx, vy)``.

    :param traj: the reference (path in tau, or a time reference)
    :param X: bike position, in the reference's frame [m]
    :param Y: bike position [m]
    :param vx: bike velocity, in the reference's frame [m/s]
    :param vy: bike velocity [m/s]
    :param tau: the parameter in hand (None: none yet) [s]
    :param keep_radius: keep ``tau`` when its point is this close to the bike [m]
    :param min_speed: below this speed the branch is chosen by distance only [m/s]
    :raises ValueError: a non-finite bike position or velocity
    """
    if not all(math.isfinite(v) for v in (X, Y, vx, vy)):
        raise ValueError(f'non-finite bike state ({X}, {Y}, {vx}, {vy})')
    if tau is not None and math.isfinite(tau):
        p0, t0 = _point(traj, tau)
        d0 = math.hypot(p0[0] - X, p0[1] - Y)
        if d0 <= keep_radius:
            return Acquisition(float(tau), float(p0[0]), float(p0[1]), d0,
                               _alignment(t0, vx, vy), True, 0.0)
    else:
        p0 = None
    span = float(traj.span)
    ts = np.linspace(0.0, span, _GRID + 1)
    pts = traj.evaluate_many(ts)[:, 0, :]
    d = np.hypot(pts[:, 0] - X, pts[:, 1] - Y)
    periodic = math.isfinite(traj.period)
    # local minima of the distance along the reference (with wrap-around when periodic)
    prev = np.roll(d, 1)
    nxt = np.roll(d, -1)
    minima = np.flatnonzero((d <= prev) & (d <= nxt))
    if not periodic:
        minima = np.union1d(minima, [i for i in (0, _GRID) if
                                     d[i] <= d[1 if i == 0 else _GRID - 1]])
    h = span / _GRID
    moving = math.hypot(vx, vy) >= min_speed
    best = None
    for i in minima:
        cp = traj.closest_point(X, Y, t_hint=float(ts[i]), window=2.0 * h)
        _, tangent = _point(traj, cp.t)
        align = _alignment(tangent, vx, vy)
        wrong_way = moving and align <= 0.0
        key = (wrong_way, cp.distance)
        if best is None or key < best[0]:
            best = (key, cp, align)
    _, cp, align = best
    jump = math.nan if p0 is None else math.hypot(cp.X - p0[0], cp.Y - p0[1])
    return Acquisition(float(cp.t), float(cp.X), float(cp.Y), float(cp.distance), align,
                       False, jump)
