"""
Build a reference :class:`~moto_control.references.base.Trajectory` from a plain mapping.

The one parser for references, shared by scenario files (``reference:`` section) and the
``controller_node`` parameter ``reference`` (a preset name or a YAML mapping). Coordinates are
the scenario's, i.e. ENU ``odom`` numbers as they stand (docs/interface.md); the node
converts them to the controller's SAE axes through :mod:`moto_dynamics.frames`.

Kinds (``type``), fields in SI (angles in rad; an angle may be written ``{deg: x}``):

- ``eq68`` / ``eq69``: the paper's Lissajous examples (no fields).
- ``lissajous``: ``A_x, omega_x, A_y, omega_y`` and optional ``phi_x, phi_y, X_0, Y_0``:
  ``X = X_0 + A_x sin(omega_x t + phi_x)``, ``Y = Y_0 + A_y cos(omega_y t + phi_y)``.
- ``circle``: ``radius, speed`` and optional ``X_c, Y_c, theta_0, direction`` (+1 turns
  from +X towards +Y).
- ``straights_arcs``: ``items`` (list of ``{line: length}`` or
  ``{arc: {radius: R, angle: a}}``), ``speed``, optional ``transition`` (curvature-blend
  length, m), ``closed``, ``X_0, Y_0, theta_0``.
- ``waypoints``: ``points`` ([[X, Y], ...]), optional ``speed`` (constant; omitted: a
  curvature-dependent profile from ``v_max, a_lat_max, a_long_max``), ``closed``,
  ``smoothing``.
- ``slalom``: ``speed, amplitude, wavelength, cycles`` (a multiple of 0.5) and optional
  ``lead`` (straight before it; default one wavelength), ``tail`` (after it; default
  ``lead``), ``X_0, Y_0, theta_0``: ``cycles`` full cycles of the amplitude (peak offset)
  and wavelength along a straight baseline, between two ramps of 1.5 wavelengths whose
  curvature, curvature rate and roll rate stay within the full cycles' (C^4; the first
  swing to the left).
- ``double_lane_change``: ``speed`` and optional ``scale`` (default 1: the ISO 3888-1 car
  course, sections 15/30/25/25/15 m and a 3.5 m offset; every length and the offset are
  multiplied by it), ``lead`` and ``tail`` (entry and exit straights; default ``15 scale``),
  ``X_0, Y_0, theta_0``.
- A random smooth closed curve ("spline") is ``waypoints`` with ``closed: true`` and a
  ``speed``: a periodic quintic through the points.
- ``general_track``: the Sec. 4.3 closed track; optional ``v_max, a_lat_max, a_long_max``.
- ``eight_r25``: the Sec. 4.3 "8" of two 25 m loops; optional ``radius, v_mean,
  v_amplitude, center_distance, transition`` (a compact "8" for a small bike: e.g. radius 6,
  centres 16 m apart).

Every problem raises :class:`~moto_control.errors.TrajectoryError` naming the field.
"""

import math
from typing import Any, Mapping

from moto_dynamics import frames
import numpy as np

from .analytic import Circle, eq68, eq69, Lissajous
from .base import Trajectory
from .paths import Arc, Line
from .tracks import double_lane_change, figure_eight, general_track, slalom
from .tracks import straights_and_arcs, waypoint_trajectory
from ..errors import TrajectoryError

__all__ = ['build_reference', 'parse_reference_text', 'REFERENCE_TYPES', 'SaeReference']

REFERENCE_TYPES = ('eq68', 'eq69', 'lissajous', 'circle', 'straights_arcs', 'waypoints',
                   'slalom', 'double_lane_change', 'general_track', 'eight_r25')

_FIELDS = {
    'eq68': ((), ()),
    'eq69': ((), ()),
    'lissajous': (('A_x', 'omega_x', 'A_y', 'omega_y'), ('phi_x', 'phi_y', 'X_0', 'Y_0')),
    'circle': (('radius', 'speed'), ('X_c', 'Y_c', 'theta_0', 'direction')),
    'straights_arcs': (('items', 'speed'), ('transition', 'closed', 'X_0', 'Y_0', 'theta_0')),
    'waypoints': (('points',), ('speed', 'closed', 'smoothing', 'v_max', 'a_lat_max',
                                'a_long_max')),
    'slalom': (('speed', 'amplitude', 'wavelength', 'cycles'),
               ('lead', 'tail', 'X_0', 'Y_0', 'theta_0')),
    'double_lane_change': (('speed',), ('scale', 'lead', 'tail', 'X_0', 'Y_0', 'theta_0')),
    'general_track': ((), ('v_max', 'a_lat_max', 'a_long_max')),
    'eight_r25': ((), ('radius', 'v_mean', 'v_amplitude', 'center_distance', 'transition')),
}
_ANGLES = {'phi_x', 'phi_y', 'theta_0', 'angle'}


def _num(where: str, value: Any) -> float:
    if isinstance(value, Mapping) and set(value) == {'deg'}:
        value = math.radians(_num(where, value['deg']))
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TrajectoryError(f'reference.{where}: expected a number, got {value!r}')
    if not math.isfinite(value):
        raise TrajectoryError(f'reference.{where}: must be finite, got {value}')
    return float(value)


def _items(value: Any):
    if not isinstance(value, (list, tuple)) or not value:
        raise TrajectoryError('reference.items: expected a non-empty list of {line: L} or '
                              '{arc: {radius: R, angle: a}}')
    out = []
    for i, it in enumerate(value):
        where = f'items[{i}]'
        if isinstance(it, Mapping) and set(it) == {'line'}:
            out.append(Line(_num(where + '.line', it['line'])))
        elif isinstance(it, Mapping) and set(it) == {'arc'} and isinstance(it['arc'], Mapping):
            arc = it['arc']
            extra = set(arc) - {'radius', 'angle'}
            if extra or set(arc) != {'radius', 'angle'}:
                raise TrajectoryError(f'reference.{where}.arc: needs exactly radius and angle, '
                                      f'got {sorted(arc)}')
            out.append(Arc(_num(where + '.arc.radius', arc['radius']),
                           _num(where + '.arc.angle', arc['angle'])))
        else:
            raise TrajectoryError(f'reference.{where}: expected {{line: L}} or '
                                  f'{{arc: {{radius: R, angle: a}}}}, got {it!r}')
    return out


def build_reference(spec: Mapping[str, Any]) -> Trajectory:
    """
    Return the trajectory a reference mapping describes (see the module docstring).

    :param spec: mapping with ``type`` and the fields of that type
    :raises TrajectoryError: unknown type, unknown/missing field, or a bad value (named)
    """
    if not isinstance(spec, Mapping):
        raise TrajectoryError(f'reference: expected a mapping with a type, got {spec!r}')
    kind = spec.get('type')
    if kind not in _FIELDS:
        raise TrajectoryError(f'reference.type: must be one of {list(REFERENCE_TYPES)}, '
                              f'got {kind!r}')
    need, opt = _FIELDS[kind]
    given = set(spec) - {'type'}
    unknown = given - set(need) - set(opt)
    if unknown:
        raise TrajectoryError(f'reference: unknown field(s) {sorted(unknown)} for type '
                              f'{kind!r}; allowed: {sorted(need + opt)}')
    missing = [f for f in need if f not in spec]
    if missing:
        raise TrajectoryError(f'reference: type {kind!r} needs field(s) {missing}')
    kw = {}
    for k in given:
        v = spec[k]
        if k == 'items':
            kw[k] = _items(v)
        elif k == 'points':
            if (not isinstance(v, (list, tuple)) or len(v) < 3
                    or not all(isinstance(p, (list, tuple)) and len(p) == 2 for p in v)):
                raise TrajectoryError('reference.points: expected at least 3 [X, Y] pairs')
            kw[k] = [(_num(f'points[{i}][0]', p[0]), _num(f'points[{i}][1]', p[1]))
                     for i, p in enumerate(v)]
        elif k == 'closed':
            if not isinstance(v, bool):
                raise TrajectoryError(f'reference.closed: expected true or false, got {v!r}')
            kw[k] = v
        elif k == 'direction':
            if v not in (1, -1):
                raise TrajectoryError(f'reference.direction: must be 1 or -1, got {v!r}')
            kw[k] = int(v)
        else:
            kw[k] = _num(k, v)
    try:
        if kind == 'eq68':
            return eq68()
        if kind == 'eq69':
            return eq69()
        if kind == 'lissajous':
            return Lissajous(**kw)
        if kind == 'circle':
            return Circle(**kw)
        if kind == 'straights_arcs':
            items = kw.pop('items')
            speed = kw.pop('speed')
            return straights_and_arcs(items, speed, **kw)
        if kind == 'waypoints':
            pts = kw.pop('points')
            return waypoint_trajectory(pts, **kw)
        if kind == 'slalom':
            return slalom(**kw)
        if kind == 'double_lane_change':
            return double_lane_change(**kw)
        if kind == 'general_track':
            return general_track(**kw)
        return figure_eight(**kw)
    except TrajectoryError:
        raise
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f'reference ({kind}): {exc}') from None


def parse_reference_text(text: str) -> Mapping[str, Any]:
    """
    Return the reference mapping of a parameter string: a type name or a YAML mapping.

    ``'eq68'`` -> ``{'type': 'eq68'}``; ``'{type: circle, radius: 40, speed: 8}'`` -> that.
    """
    import yaml
    text = (text or '').strip()
    if not text:
        raise TrajectoryError('reference: empty; give a type name such as eq68 or a mapping')
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise TrajectoryError(f'reference: not valid YAML: {exc}') from None
    if isinstance(value, str):
        return {'type': value}
    if not isinstance(value, Mapping):
        raise TrajectoryError(f'reference: expected a type name or a mapping, got {value!r}')
    return value


class SaeReference(Trajectory):
    """
    A reference written in ENU ``odom`` numbers, seen in the controller's SAE axes.

    Every derivative row goes through :func:`moto_dynamics.frames.planar_derivatives_from_ros`
    (X kept, Y mirrored), as ``controller_node`` converts the scenario's reference: the
    offline loop then runs the same SAE curve, start and noise draws as the ROS processes.
    Period, end and span are the wrapped reference's own.
    """

    def __init__(self, traj: Trajectory):
        """Wrap ``traj`` (ENU)."""
        self.enu = traj
        self.name = f'{getattr(traj, "name", "reference")} (SAE)'

    @property
    def period(self) -> float:
        """Return the wrapped reference's period [s]."""
        return self.enu.period

    @property
    def t_end(self) -> float:
        """Return the wrapped reference's end [s]."""
        return self.enu.t_end

    @property
    def span(self) -> float:
        """Return the wrapped reference's span [s]."""
        return self.enu.span

    def evaluate(self, t: float) -> np.ndarray:
        """Return the (5, 2) SAE derivatives at ``t`` [s]."""
        return frames.planar_derivatives_from_ros(self.enu.evaluate(t))

    def evaluate_many(self, ts) -> np.ndarray:
        """Return the (n, 5, 2) SAE derivatives at each of ``ts`` [s]."""
        return np.array([frames.planar_derivatives_from_ros(d)
                         for d in self.enu.evaluate_many(ts)])
