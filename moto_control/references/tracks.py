"""
Ready-made references: tracks, the figure eight, waypoints, slalom and double lane change.

- :func:`general_track`: Sec. 4.3, first example. The trajectory of ref. [16] is not given;
  this is a 1.5 km closed track of straights, four turns (R = 25-60 m) and a chicane, with
  a curvature-dependent speed (``v_max`` = 14 m/s, ``a_lat_max`` = 1.5 m/s^2,
  ``a_long_max`` = 1.5 m/s^2).
- :func:`figure_eight`: Sec. 4.3, second example (Fig. 10): two 25 m loops joined by two
  crossing straights; speed ``v(s) = 6 + 2.5 sin(4 pi s / L)`` m/s (one slow and one fast
  phase per loop, 3.5-8.5 m/s; 8.5 m/s on R = 25 m is a 16 deg steady roll, the paper reports
  about 15 deg). The paper's profile is not given.
- :func:`stadium`, :func:`straights_and_arcs`: straights and arcs at a speed;
  :func:`waypoint_trajectory`: a spline through waypoints at a curvature speed profile.
- :func:`slalom` (:func:`~moto_control.references.paths.slalom_path`: full cycles of the
  amplitude between ramps no harsher than them) and :func:`double_lane_change` (ISO 3888-1
  sections 15/30/25/25/15 m and a 3.5 m offset, all times ``scale``; the two changes are
  9th-order smoothstep blends, built on :func:`~moto_control.references.paths.offset_path`).
"""

import math
from typing import Optional, Sequence, Union

import numpy as np

from .base import smoothstep9
from .path_trajectory import PathTrajectory
from .paths import Arc, Line, offset_path, segment_path, slalom_path, waypoint_path
from .speed import ConstantSpeed, curvature_speed, SinusoidalSpeed, SpeedProfile
from ..errors import TrajectoryError

__all__ = ['straights_and_arcs', 'stadium', 'general_track', 'figure_eight', 'waypoint_trajectory',
           'slalom', 'ISO3888_SECTIONS', 'ISO3888_OFFSET', 'double_lane_change']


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
    Return a slalom: a straight lead-in, a ramp, ``cycles`` full cycles, a ramp, a lead-out.

    :func:`~moto_control.references.paths.slalom_path`: the body is a sine-generated curve
    whose peaks are ``amplitude`` and whose cycles are ``wavelength`` long along the baseline;
    each ramp (1.5 wavelengths) raises or lowers the curvature's amplitude so that neither its
    curvature nor its curvature rate (nor so the roll rate at the constant speed) exceeds the
    body's. The first swing goes to the left (+Y for ``theta_0 = 0``). Baseline length:
    ``lead`` + :func:`~moto_control.references.paths.slalom_baseline` + ``tail``.

    :param speed: constant speed [m/s]
    :param amplitude: peak lateral offset [m]
    :param wavelength: length of one cycle along the baseline [m]
    :param cycles: number of full-amplitude cycles, a positive multiple of 0.5 [1]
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
    spacing = min(0.5, wavelength / 60.0)
    path = slalom_path(amplitude, wavelength, cycles, lead, tail, X_0, Y_0, theta_0, spacing,
                       name='slalom')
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
