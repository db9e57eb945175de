"""
References: curves in the plane with analytic derivatives up to the 4th order (Yi and Zhang).

The EIC tracking controller needs the reference and its derivatives up to the 4th (snap):
the external control (51) uses up to the 3rd, the directional derivatives of the internal
equilibrium (70)-(72) the 4th. Every reference is a :class:`~.base.Trajectory`:
``evaluate(t)`` returns a (5, 2) array ``[[X, Y], [X', Y'], [X'', Y''], [X''', Y'''],
[X'''', Y'''']]`` in m, m/s, m/s^2, m/s^3, m/s^4 (for a path-following reference, ``t`` is
the path parameter tau of eq. 67).

Frames: the coordinates are planar and frame-agnostic. The control core runs in SAE (x
north/forward, y right, z down), so "positive curvature" turns from +X towards +Y, which is a
right turn in SAE and a left turn in ENU. A scenario's ENU numbers used unchanged as SAE
numbers give the mirrored curve (docs/interface.md); the offline tests do exactly that.

Modules, one concept each (every public name is also here):

- :mod:`~moto_control.references.base`: :class:`Trajectory`, :class:`ClosestPoint`, the
  7th- and 9th-order smoothsteps.
- :mod:`~moto_control.references.analytic`: :class:`Lissajous` (:func:`eq68`,
  :func:`eq69`) and :class:`Circle`, in closed form.
- :mod:`~moto_control.references.paths`: paths in arc length (:class:`SegmentPath` of
  :class:`Line` and :class:`Arc` with C^3-curvature transitions, :class:`SplinePath` through
  waypoints, :func:`offset_path`, :func:`slalom_path`).
- :mod:`~moto_control.references.speed`: speed profiles ``v(s)``.
- :mod:`~moto_control.references.path_trajectory`: :class:`PathTrajectory`, a path driven at
  a speed profile.
- :mod:`~moto_control.references.tracks`: ready-made references (:func:`general_track`,
  :func:`figure_eight`, :func:`stadium`, :func:`slalom`, :func:`double_lane_change`, ...).
- :mod:`~moto_control.references.checks`: :func:`check_reference`, the C^4 and feasibility
  check against :class:`ReferenceLimits`.
- :mod:`~moto_control.references.spec`: references from plain mappings (scenario files),
  :class:`SaeReference` (an ENU curve in the controller's SAE axes).
- :mod:`~moto_control.references.ride`: references made on the ride (anchored at the bike,
  the stop line).
- :mod:`~moto_control.references.random_refs`: seeded random references inside a bike's
  envelope (the sweeps' cases).
"""

from .analytic import Circle, eq68, eq69, Lissajous
from .base import ClosestPoint, smoothstep7, smoothstep9, Trajectory
from .checks import check_reference, ReferenceLimits, ReferenceReport
from .path_trajectory import PathTrajectory
from .paths import Arc, ArcLengthPath, Line, offset_path, segment_path, SegmentPath
from .paths import slalom_baseline, slalom_body, slalom_path, SplinePath, waypoint_path
from .random_refs import random_reference, random_suite
from .ride import Anchored, anchored, SMOOTHSTEP7_PEAK, start_pose, StopLine
from .spec import build_reference, parse_reference_text, REFERENCE_TYPES, SaeReference
from .speed import ConstantSpeed, curvature_speed, CurvatureSpeed, SinusoidalSpeed
from .speed import SpeedProfile
from .tracks import double_lane_change, figure_eight, general_track, ISO3888_OFFSET
from .tracks import ISO3888_SECTIONS, slalom, stadium, straights_and_arcs
from .tracks import waypoint_trajectory

__all__ = [
    # base
    'ClosestPoint', 'Trajectory', 'smoothstep7', 'smoothstep9',
    # analytic
    'Circle', 'Lissajous', 'eq68', 'eq69',
    # paths
    'Arc', 'ArcLengthPath', 'Line', 'SegmentPath', 'SplinePath', 'offset_path',
    'segment_path', 'slalom_baseline', 'slalom_body', 'slalom_path', 'waypoint_path',
    # speed
    'ConstantSpeed', 'CurvatureSpeed', 'SinusoidalSpeed', 'SpeedProfile', 'curvature_speed',
    # path_trajectory
    'PathTrajectory',
    # tracks
    'ISO3888_OFFSET', 'ISO3888_SECTIONS', 'double_lane_change', 'figure_eight',
    'general_track', 'slalom', 'stadium', 'straights_and_arcs', 'waypoint_trajectory',
    # checks
    'ReferenceLimits', 'ReferenceReport', 'check_reference',
    # spec
    'REFERENCE_TYPES', 'SaeReference', 'build_reference', 'parse_reference_text',
    # ride
    'Anchored', 'SMOOTHSTEP7_PEAK', 'StopLine', 'anchored', 'start_pose',
    # random_refs (its constants stay in the module: moto_control.references.random_refs)
    'random_reference', 'random_suite',
]
