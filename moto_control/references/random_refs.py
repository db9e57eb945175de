"""
Seeded random references inside a bike's operating envelope.

:func:`random_reference` draws one reference mapping (the plain, YAML-able form that
:func:`~moto_control.references.spec.build_reference` and scenario files take);
:func:`random_suite` draws a list of sweep cases cycling over the kinds and modes,
:func:`random_case` one of them by its index.

Envelope interface (the only attributes used): ``env.name``, ``env.v_min``, ``env.v_max``
[m/s], ``env.phi_limit(v)`` [rad], ``env.a_lat_limit(v)`` [m/s^2], ``env.R_min(v)`` [m],
``env.wheelbase`` [m]; where it has them, ``env.roll_rate_limit(v)`` and ``env.a_long_max``
[m/s^2] (the speed-profile kind's acceleration, 2 m/s^2 without).

A reference is *inside* the envelope when, at every sample of its path (one lap, or the
whole of an open path) with speed v and curvature kappa:

- ``env.v_min <= v <= env.v_max``;
- the implied steady lean ``atan(v^2 kappa / g) <= MARGIN env.phi_limit(v)``;
- the lateral acceleration ``v^2 kappa <= MARGIN env.a_lat_limit(v)``;
- the curvature ``kappa <= MARGIN / env.R_min(v)``;
- the roll rate of the steady-turn lean along the reference ``<= MARGIN
  env.roll_rate_limit(v)`` (where the envelope has that limit).

``MARGIN`` = 0.8 (the default ``margin``): references use at most 80 % of each limit, so a
case that fails is the controller's failure, not a reference on the edge (``margin=1``
draws up to the edge). Every draw is checked on the built
reference and redrawn (up to 50 times) if it leaves the envelope.

Kinds (speeds uniform in the envelope's range, then sized so that the tightest curve has a
radius 1-3 times the smallest radius allowed at that speed, ``R_lo(v)``):

- ``circle``: radius ``R_lo(v)`` times 1-4 (log-uniform), either direction.
- ``lane_change``: ``straights_arcs`` of a straight lead-in, two opposite arcs of radius
  ``R`` (curvature blended over half of each arc) and a straight; lateral offset 1.5-4
  wheelbases.
- ``double_lane_change``: ISO 3888-1 with ``scale = max(wheelbase / 2.7 m, 0.3)`` times
  1-1.5 (a car's 2.7 m wheelbase drives the standard course; 0.3 keeps a very small bike's
  course from shrinking to a few metres), raised where the speed needs a larger radius.
- ``slalom``: amplitude 0.5-1.5 wheelbases, wavelength from the curvature ``A k^2``, 1-3
  cycles.
- ``lissajous``: a figure 8 like eq. (68), ``X = A_x sin(2 w t + phi)``, ``Y = A_y cos(w t)``
  (frequency ratio 1:2, aspect ``A_y / A_x`` 1-2, random phase ``|phi| <= 0.35`` rad;
  larger phases fold the 8 into a slow parabola); the speed varies along it.
- ``spline``: a closed ``waypoints`` curve through 7-9 points on a perturbed ellipse
  (aspect 0.5-1, radii +-15 %, angles jittered), at constant speed.

Extra kinds (``kinds=ALL_KINDS``; not in the default suite, whose table the README shows):

- ``lissajous_ratio``: the curve ``X = A_x sin(p w t + phi)``, ``Y = A_y cos(q w t)`` with
  the frequency ratio ``p : q`` drawn from :data:`LISSAJOUS_RATIOS` (1:1 ellipses, 2:3,
  3:2, 1:3, 3:4, ...), any phase, aspect 0.6-1.8: a ``lissajous`` reference where its speed
  varies less than 4:1 along it, else its shape as a closed ``waypoints`` spline at one
  speed; phases that fold the curve onto itself (a cusp) are redrawn.
- ``course``: an open ``straights_arcs`` course: a lead-in, 3-6 arcs (radius 1.1-4
  ``R_lo(v)``, 30-200 deg, either side) with straights between some, curvature blended over
  0.3-0.9 of the shortest item.
- ``speed_profile``: a closed ``waypoints`` loop (7-11 points) without a speed: the
  curvature speed profile of :func:`~moto_control.references.waypoint_trajectory`
  (``v_max``, ``a_lat_max``, ``a_long_max`` drawn), so the speed changes along it.

Open kinds (lane changes, slalom, course) begin with a straight lead-in of 2-4 s and end with a
straight long enough for the case's ``duration``; their entry is ``'straight'``. Closed
kinds get entry ``'straight'`` (start upright on the reference) or ``'steady'`` (start in the
steady turn of the reference's start point); the runner interprets the flag.
"""

import math
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from .paths import slalom_baseline
from .spec import build_reference
from .tracks import ISO3888_SECTIONS
from ..errors import TrajectoryError

__all__ = ['ALL_KINDS', 'envelope_report', 'EXTRA_KINDS', 'G', 'inside_envelope', 'KINDS',
           'LISSAJOUS_RATIOS', 'MARGIN', 'MODES', 'path_samples', 'R_lo', 'random_case',
           'random_reference', 'random_suite']

#: Kinds drawn by :func:`random_suite`, in cycling order.
KINDS = ('circle', 'lane_change', 'double_lane_change', 'slalom', 'lissajous', 'spline')
#: Kinds beyond the suite's (``kinds=ALL_KINDS``): Lissajous curves of other frequency
#: ratios, random courses of straights and arcs, waypoint loops at a curvature speed profile.
EXTRA_KINDS = ('lissajous_ratio', 'course', 'speed_profile')
ALL_KINDS = KINDS + EXTRA_KINDS
#: Controller modes.
MODES = ('tracking', 'path_following')
#: Fraction of each envelope limit a reference may use [1].
MARGIN = 0.8
#: Gravity of the implied lean [m/s^2].
G = 9.80665
#: A car's wheelbase, the scale-1 bike of ISO 3888-1 [m].
ISO_WHEELBASE = 2.7
#: Smallest scale of the double lane change [1].
ISO_SCALE_FLOOR = 0.3
_OPEN = ('lane_change', 'double_lane_change', 'slalom', 'course')
_TRIES = 50


def R_lo(env, v: float, margin: float = MARGIN) -> float:
    """
    Return the smallest radius [m] inside the envelope at speed ``v`` with the margin.

    :param env: the envelope
    :param v: speed [m/s]
    :param margin: fraction of each limit used [1]
    """
    lean = v * v / (G * math.tan(margin * env.phi_limit(v)))
    lat = v * v / (margin * env.a_lat_limit(v))
    return max(env.R_min(v) / margin, lean, lat)


def path_samples(traj, n: int = 1500):
    """
    Return ``(t, v, kappa)`` sampled over one lap (or the whole of an open reference).

    :param traj: a :class:`~moto_control.references.Trajectory`
    :param n: number of samples [1]
    """
    t = np.linspace(0.0, traj.span, n + 1)
    D = traj.evaluate_many(t)
    vel, acc = D[:, 1], D[:, 2]
    v = np.hypot(vel[:, 0], vel[:, 1])
    cross = vel[:, 0] * acc[:, 1] - vel[:, 1] * acc[:, 0]
    kappa = np.abs(cross) / np.maximum(v, 1e-9) ** 3
    return t, v, kappa


def _per_speed(fn, v):
    """Return ``fn`` at every speed of ``v`` (evaluated once per distinct speed)."""
    vr = np.round(np.asarray(v, dtype=float), 9)
    uniq, inv = np.unique(vr, return_inverse=True)
    return np.array([float(fn(float(u))) for u in uniq])[inv]


def envelope_report(traj, env, n: int = 1500) -> Dict[str, float]:
    """
    Return the reference's use of the envelope: speeds, tightest radius, the largest ratios.

    ``v_at_R_min`` is the speed where the curve is tightest (the point an envelope map plots),
    ``a_long_max`` the largest ``|dv/dt|`` (for information: the envelope has no such limit);
    ``lean_ratio`` is ``max atan(v^2 kappa / g) / phi_limit(v)``, ``a_lat_ratio`` and
    ``kappa_ratio`` (``kappa R_min(v)``) alike; a reference inside the envelope with the
    margin has all three at most ``MARGIN``.

    :param traj: the reference
    :param env: the envelope
    :param n: number of samples [1]
    """
    t, v, kappa = path_samples(traj, n)
    a_lat = v * v * kappa
    lean = np.arctan(a_lat / G)
    a_long = np.abs(np.gradient(v, t)) if len(t) > 2 else np.zeros(1)
    return {
        'a_long_max': float(a_long.max()),
        'v_min': float(v.min()), 'v_max': float(v.max()), 'v_mean': float(v.mean()),
        'kappa_max': float(kappa.max()), 'v_at_R_min': float(v[np.argmax(kappa)]),
        'R_min': float(1.0 / kappa.max()) if kappa.max() > 0.0 else math.inf,
        'lean_max': float(lean.max()),
        'lean_ratio': float(np.max(lean / _per_speed(env.phi_limit, v))),
        'a_lat_ratio': float(np.max(a_lat / _per_speed(env.a_lat_limit, v))),
        'kappa_ratio': float(np.max(kappa * _per_speed(env.R_min, v))),
        'roll_rate_ratio': _roll_rate_use(traj, env),
    }


def _roll_rate_use(traj, env) -> float:
    """Return the largest roll rate / the envelope's roll-rate limit (0: no such limit)."""
    if not hasattr(env, 'roll_rate_limit'):
        return 0.0
    from ..envelope import envelope_use
    return float(envelope_use(traj, env, samples=1500).roll_rate_use)


def inside_envelope(report: Dict[str, float], env, margin: float = MARGIN) -> bool:
    """
    Return whether an :func:`envelope_report` is inside the envelope with the margin.

    :param report: from :func:`envelope_report`
    :param env: the envelope
    :param margin: fraction of each limit allowed [1]
    """
    tol = 1e-6
    return (report['v_min'] >= env.v_min * (1.0 - tol)
            and report['v_max'] <= env.v_max * (1.0 + tol)
            and all(report[k] <= margin * (1.0 + 1e-3)
                    for k in ('lean_ratio', 'a_lat_ratio', 'kappa_ratio', 'roll_rate_ratio')
                    if k in report))


def _speed(env, rng) -> float:
    return float(rng.uniform(env.v_min, env.v_max))


def _tail(v: float, duration: float, used: float) -> float:
    """Length of the closing straight so the reference lasts ``duration`` + 2 s [m]."""
    return max(5.0, v * (duration + 2.0) - used)


def _circle(env, rng, duration, margin=MARGIN):
    v = _speed(env, rng)
    R = R_lo(env, v, margin) * math.exp(rng.uniform(0.0, math.log(4.0)))
    return {'type': 'circle', 'radius': R, 'speed': v,
            'direction': int(rng.choice([-1, 1]))}


def _lane_change(env, rng, duration, margin=MARGIN):
    v = _speed(env, rng)
    d = float(rng.uniform(1.5, 4.0)) * env.wheelbase
    R = max(R_lo(env, v, margin) * float(rng.uniform(1.05, 3.0)), d)
    a = math.acos(1.0 - d / (2.0 * R))
    side = float(rng.choice([-1.0, 1.0]))
    lead = v * float(rng.uniform(2.0, 4.0))
    tail = _tail(v, duration, lead + 2.0 * R * a)
    return {'type': 'straights_arcs', 'speed': v, 'closed': False, 'transition': 0.5 * R * a,
            'items': [{'line': lead}, {'arc': {'radius': R, 'angle': side * a}},
                      {'arc': {'radius': R, 'angle': -side * a}}, {'line': tail}]}


_DLC_KAPPA1 = []


def _dlc_kappa1() -> float:
    """Largest curvature of the scale-1 double lane change [1/m] (computed once)."""
    if not _DLC_KAPPA1:
        traj = build_reference({'type': 'double_lane_change', 'speed': 1.0})
        _DLC_KAPPA1.append(float(path_samples(traj, 4000)[2].max()))
    return _DLC_KAPPA1[0]


def _double_lane_change(env, rng, duration, margin=MARGIN):
    v = _speed(env, rng)
    base = max(env.wheelbase / ISO_WHEELBASE, ISO_SCALE_FLOOR) * float(rng.uniform(1.0, 1.5))
    scale = max(base, _dlc_kappa1() * R_lo(env, v, margin) * float(rng.uniform(1.05, 1.3)))
    lead = v * float(rng.uniform(2.0, 4.0))
    course = scale * sum(ISO3888_SECTIONS[1:4])
    return {'type': 'double_lane_change', 'speed': v, 'scale': scale, 'lead': lead,
            'tail': _tail(v, duration, lead + course)}


def _slalom(env, rng, duration, margin=MARGIN):
    v = _speed(env, rng)
    A = float(rng.uniform(0.5, 1.5)) * env.wheelbase
    R = R_lo(env, v, margin) * float(rng.uniform(1.05, 3.0))
    # A k^2 = 1 / R: the sine's peak curvature (the slalom body's is a little lower)
    wavelength = 2.0 * math.pi * math.sqrt(A * R)
    cycles = float(rng.choice([1.0, 1.5, 2.0, 2.5, 3.0]))
    lead = v * float(rng.uniform(2.0, 4.0))
    return {'type': 'slalom', 'speed': v, 'amplitude': A, 'wavelength': wavelength,
            'cycles': cycles, 'lead': lead,
            'tail': _tail(v, duration, lead + slalom_baseline(A, wavelength, cycles))}


def _fit_scale(env, v, kappa_unit, rng, margin=MARGIN):
    """Return a geometry scale G >= the smallest that keeps ``kappa_unit / G`` in bounds."""
    g_min = max(float(k) * R_lo(env, float(s), margin) for k, s in zip(kappa_unit, v))
    return g_min * float(rng.uniform(1.05, 2.5))


def _lissajous(env, rng, duration, margin=MARGIN):
    aspect = float(rng.uniform(1.0, 2.0))
    phase = float(rng.uniform(-0.35, 0.35))
    unit = {'type': 'lissajous', 'A_x': 1.0, 'omega_x': 2.0, 'A_y': aspect, 'omega_y': 1.0,
            'phi_x': phase}
    _, sp, kap = path_samples(build_reference(unit), 2000)
    return _lissajous_at_speed(env, rng, sp, kap, (2.0, 1.0), aspect, phase, margin)


def _lissajous_at_speed(env, rng, sp, kap, ratio, aspect, phase, margin):
    """
    Return a Lissajous reference of the unit curve's shape, sized and timed for the bike.

    :param sp: speeds of the unit curve along it (at w = 1)
    :param kap: its curvatures
    :param ratio: ``(omega_x, omega_y)`` of the unit curve [rad/s]
    """
    lo, hi = env.v_min * sp.mean() / sp.min(), env.v_max * sp.mean() / sp.max()
    if not hi > lo:
        return None
    v_mean = float(rng.uniform(lo, hi))
    v = v_mean * sp / sp.mean()
    scale = _fit_scale(env, v, kap, rng, margin)
    w = v_mean / (scale * sp.mean())
    return {'type': 'lissajous', 'A_x': scale, 'omega_x': ratio[0] * w, 'A_y': scale * aspect,
            'omega_y': ratio[1] * w, 'phi_x': phase}


def _spline(env, rng, duration, margin=MARGIN):
    n = int(rng.integers(7, 10))
    aspect = float(rng.uniform(0.5, 1.0))
    ang = 2.0 * math.pi * (np.arange(n) + rng.uniform(-0.2, 0.2, n)) / n
    r = 1.0 + rng.uniform(-0.15, 0.15, n)
    rot = float(rng.uniform(0.0, 2.0 * math.pi))
    x, y = r * np.cos(ang), aspect * r * np.sin(ang)
    c, s = math.cos(rot), math.sin(rot)
    unit = np.column_stack([c * x - s * y, s * x + c * y])
    return _closed_shape(env, rng, unit, margin, 2000)


def _closed_shape(env, rng, unit, margin, samples):
    """Return a closed ``waypoints`` spline of the shape ``unit``, sized for a random speed."""
    size0 = 30.0   # build at a nominal size; the spline fit scales exactly
    traj = build_reference({'type': 'waypoints', 'points': (size0 * unit).tolist(),
                            'closed': True, 'speed': 1.0})
    _, _, kap = path_samples(traj, samples)
    v = _speed(env, rng)
    scale = _fit_scale(env, np.full_like(kap, v), kap * size0, rng, margin)
    return {'type': 'waypoints', 'closed': True, 'speed': v,
            'points': [[float(px), float(py)] for px, py in scale * unit]}


#: frequency ratios ``omega_x : omega_y`` of the ``lissajous_ratio`` kind (1:2 is the 8)
LISSAJOUS_RATIOS = ((1, 2), (2, 1), (2, 3), (3, 2), (1, 3), (3, 4), (4, 3), (1, 1))


def _lissajous_ratio(env, rng, duration, margin=MARGIN):
    """
    Draw a Lissajous curve of another frequency ratio.

    Traced at its own parameter rate a Lissajous curve with ``p, q > 1`` changes its speed
    4-8 fold along it (more than a bike's speed range), so the curve's shape is driven
    instead: as a closed ``waypoints`` spline through 24 points per lobe, at one speed. A
    ratio whose speed at the parameter rate stays within 4:1 (1:1 ellipses, some 2:1) is kept
    as a ``lissajous`` reference, its speed varying along it.
    """
    p, q = LISSAJOUS_RATIOS[int(rng.integers(len(LISSAJOUS_RATIOS)))]
    aspect = float(rng.uniform(0.6, 1.8))
    phase = float(rng.uniform(-math.pi, math.pi))
    unit = {'type': 'lissajous', 'A_x': 1.0, 'omega_x': float(p), 'A_y': aspect,
            'omega_y': float(q), 'phi_x': phase}
    _, sp, kap = path_samples(build_reference(unit), 3000)
    if sp.min() < 0.1 * sp.max():       # folds back on itself (a cusp): no smooth path
        return None
    if sp.min() >= 0.25 * sp.max():
        return _lissajous_at_speed(env, rng, sp, kap, (float(p), float(q)), aspect, phase,
                                   margin)
    n = 24 * max(p, q)
    t = 2.0 * math.pi * np.arange(n) / n
    unit_pts = np.column_stack([np.sin(p * t + phase), aspect * np.cos(q * t)])
    return _closed_shape(env, rng, unit_pts, margin, 4000)


def _course(env, rng, duration, margin=MARGIN):
    """Draw an open course: a lead-in, 3-6 arcs of random radius and angle, some straights."""
    v = _speed(env, rng)
    R_min = R_lo(env, v, margin)
    lead = v * float(rng.uniform(2.0, 4.0))
    items = [{'line': lead}]
    used = lead
    shortest = math.inf
    for _ in range(int(rng.integers(3, 7))):
        R = R_min * math.exp(rng.uniform(math.log(1.1), math.log(4.0)))
        a = float(rng.uniform(math.radians(30.0), math.radians(200.0)))
        items.append({'arc': {'radius': R, 'angle': float(rng.choice([-1.0, 1.0])) * a}})
        used += R * a
        shortest = min(shortest, R * a)
        if rng.uniform() < 0.5:
            line = v * float(rng.uniform(0.5, 3.0))
            items.append({'line': line})
            used += line
            shortest = min(shortest, line)
    # curvature blends over 0.3-0.9 of the shortest item, centred on each junction: the
    # lead-in is longer by half a blend, so it stays straight for its 2-4 s
    transition = shortest * float(rng.uniform(0.3, 0.9))
    items[0] = {'line': lead + 0.5 * transition}
    tail = _tail(v, duration, used + 0.5 * transition)
    items.append({'line': tail + 0.5 * transition})
    return {'type': 'straights_arcs', 'speed': v, 'closed': False, 'transition': transition,
            'items': items}


def _speed_profile(env, rng, duration, margin=MARGIN):
    """Draw a closed waypoint loop driven at its curvature speed profile (speed changes)."""
    n = int(rng.integers(7, 12))
    aspect = float(rng.uniform(0.4, 1.0))
    ang = 2.0 * math.pi * (np.arange(n) + rng.uniform(-0.25, 0.25, n)) / n
    r = 1.0 + rng.uniform(-0.25, 0.25, n)
    unit = np.column_stack([r * np.cos(ang), aspect * r * np.sin(ang)])
    v_floor = max(env.v_min, 2.0)       # the profile's own floor (trajectories.curvature_speed)
    a_lat = margin * float(rng.uniform(0.4, 1.0)) * min(
        env.a_lat_limit(v_floor), G * math.tan(env.phi_limit(v_floor)))
    a_long = float(rng.uniform(0.3, 1.0)) * min(2.0, getattr(env, 'a_long_max', 2.0))
    # size: the tightest bend's radius at least R_lo at the floor speed
    size0 = 30.0
    traj = build_reference({'type': 'waypoints', 'points': (size0 * unit).tolist(),
                            'closed': True, 'speed': 1.0})
    _, _, kap = path_samples(traj, 2000)
    R_need = max(R_lo(env, v_floor, margin), v_floor ** 2 / a_lat)
    f = float(rng.uniform(1.05, 3.0))
    size = size0 * float(kap.max()) * R_need * f
    pts = size * unit
    # the top speed above the tightest bend's, so the speed changes along the loop
    v_bend = max(v_floor, math.sqrt(a_lat * R_need * f))
    if not 1.2 * v_bend < env.v_max:
        return None
    v_top = float(rng.uniform(1.2 * v_bend, env.v_max))
    return {'type': 'waypoints', 'closed': True, 'v_max': v_top, 'a_lat_max': a_lat,
            'a_long_max': a_long, 'points': [[float(px), float(py)] for px, py in pts]}


def _stretch_lane_change(spec, f):
    """Return the lane change with ``f`` times the arc radius at the same lateral offset."""
    arc = spec['items'][1]['arc']
    R, a = arc['radius'], abs(arc['angle'])
    side = math.copysign(1.0, arc['angle'])
    d = 2.0 * R * (1.0 - math.cos(a))
    R2 = R * f
    a2 = math.acos(1.0 - d / (2.0 * R2))
    out = dict(spec)
    out['transition'] = 0.5 * R2 * a2
    out['items'] = [spec['items'][0], {'arc': {'radius': R2, 'angle': side * a2}},
                    {'arc': {'radius': R2, 'angle': -side * a2}}, spec['items'][3]]
    return out


def _stretch_slalom(spec, f):
    """Return the slalom with ``f`` times the radius at its peaks (the same amplitude)."""
    out = dict(spec)
    out['wavelength'] = spec['wavelength'] * math.sqrt(f)
    A, cycles = spec['amplitude'], spec['cycles']
    out['tail'] = spec['tail'] + (slalom_baseline(A, out['wavelength'], cycles)
                                  - slalom_baseline(A, spec['wavelength'], cycles))
    return out


def _stretch_dlc(spec, f):
    """Return the double lane change scaled ``f`` times larger."""
    out = dict(spec)
    out['scale'] = spec['scale'] * f
    return out


#: how a draw of a kind is made gentler when its lean changes too fast for the roll-rate
#: limit: longer transitions at the same offsets
_STRETCH = {'lane_change': _stretch_lane_change, 'slalom': _stretch_slalom,
            'double_lane_change': _stretch_dlc}


_DRAW = {'circle': _circle, 'lane_change': _lane_change,
         'double_lane_change': _double_lane_change, 'slalom': _slalom,
         'lissajous': _lissajous, 'spline': _spline, 'lissajous_ratio': _lissajous_ratio,
         'course': _course, 'speed_profile': _speed_profile}


def _plain(value):
    """Return ``value`` with numpy scalars and arrays turned into Python ones (YAML-able)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


def _draw(env, rng, kind, duration, margin=MARGIN):
    """Return ``(spec, envelope report)`` of a reference of ``kind`` inside the envelope."""
    if kind not in _DRAW:
        raise TrajectoryError(f'random_reference: kind must be one of {list(ALL_KINDS)}, '
                              f'got {kind!r}')
    last = None
    for _ in range(_TRIES):
        spec = _DRAW[kind](env, rng, duration, margin)
        if spec is None:
            continue
        spec = _plain(spec)
        for _stretch in range(8):
            try:
                rep = envelope_report(build_reference(spec), env)
            except TrajectoryError as exc:
                last = exc
                break
            if inside_envelope(rep, env, margin):
                return spec, rep
            last = rep
            if kind not in _STRETCH or rep.get('roll_rate_ratio', 0.0) <= margin:
                break
            # too quick a lean change: stretch the geometry by the excess (roll rate ~ 1/f)
            f = min(max(rep['roll_rate_ratio'] / margin, 1.1), 4.0)
            spec = _plain(_STRETCH[kind](spec, f))
    raise TrajectoryError(f'random_reference: no {kind} inside the envelope of {env.name} '
                          f'in {_TRIES} draws (last: {last})')


def random_reference(env, rng, kind: Optional[str] = None, mode: str = 'tracking',
                     duration: float = 30.0, margin: float = MARGIN) -> Dict[str, Any]:
    """
    Return a random reference mapping inside the envelope (see the module docstring).

    The mode does not change the draw: a path-following reference is driven at most at its
    own speed (the velocity field's time suspension only slows it), so the same bounds hold.

    :param env: the envelope
    :param rng: a ``numpy.random.Generator``
    :param kind: one of :data:`KINDS` (None: a random one)
    :param mode: ``'tracking'`` or ``'path_following'``
    :param duration: how long the reference must last (open kinds) [s]
    :param margin: fraction of each envelope limit the reference may use (0, 1]
    """
    if mode not in MODES:
        raise TrajectoryError(f'random_reference: mode must be one of {list(MODES)}, '
                              f'got {mode!r}')
    _check_margin(margin)
    if kind is None:
        kind = str(rng.choice(KINDS))
    return _draw(env, rng, kind, duration, margin)[0]


def _check_margin(margin: float) -> None:
    if not 0.0 < margin <= 1.0:
        raise TrajectoryError(f'margin must be in (0, 1], got {margin!r}')


def random_suite(env, n: int, seed: int, modes: Sequence[str] = MODES,
                 duration: float = 30.0, bike: Optional[str] = None,
                 kinds: Sequence[str] = KINDS, margin: float = MARGIN) -> List[Dict[str, Any]]:
    """
    Return ``n`` sweep cases, cycling over the kinds and then the modes.

    Case ``i`` has kind ``kinds[i % len(kinds)]`` and mode
    ``modes[(i // len(kinds)) % len(modes)]``, so every kind meets every mode. Its ``seed``
    comes from ``numpy.random.SeedSequence(seed)`` and alone reproduces the case: the
    reference is drawn from ``default_rng(case seed)``, and the runner uses the same seed for
    the sensor noise. Each case is a plain dict: ``index, bike, kind, mode, entry, seed,
    duration, spec`` and ``design`` (the :func:`envelope_report` of the reference). Case ``i``
    is :func:`random_case` ``(env, i, seed, ...)``, whatever ``n``: the cases can be drawn
    one by one, anywhere (the sweep draws them on its workers).

    :param env: the envelope
    :param n: number of cases [1]
    :param seed: suite seed [1]
    :param modes: controller modes to cycle over
    :param duration: run length of each case [s]
    :param bike: parameter-set name for the runner (default ``env.name``)
    :param kinds: kinds to cycle over (:data:`KINDS`; :data:`ALL_KINDS` adds the others)
    :param margin: fraction of each envelope limit a reference may use (0, 1]; the default
        0.8 is the README's suite, 1.0 draws up to the envelope's edge
    """
    _check_suite(modes, margin)
    return [random_case(env, i, seed, modes, duration, bike, kinds, margin) for i in range(n)]


def random_case(env, index: int, seed: int, modes: Sequence[str] = MODES,
                duration: float = 30.0, bike: Optional[str] = None,
                kinds: Sequence[str] = KINDS, margin: float = MARGIN) -> Dict[str, Any]:
    """
    Return case ``index`` of :func:`random_suite` ``(env, n, seed, ...)`` (any ``n > index``).

    Its seed is that of child ``index`` of ``numpy.random.SeedSequence(seed)``
    (``SeedSequence(seed).spawn(n)[index]``, the same as ``SeedSequence(seed,
    spawn_key=(index,))``); the arguments are :func:`random_suite`'s.
    """
    _check_suite(modes, margin)
    ss = np.random.SeedSequence(int(seed), spawn_key=(int(index),))
    case_seed = int(ss.generate_state(1)[0]) & 0x7FFFFFFF     # a scenario's seed range
    rng = np.random.default_rng(case_seed)
    i = int(index)
    kind = kinds[i % len(kinds)]
    mode = modes[(i // len(kinds)) % len(modes)]
    spec, rep = _draw(env, rng, kind, duration, margin)
    entry = 'straight' if kind in _OPEN else str(rng.choice(['straight', 'steady']))
    return {'index': i, 'bike': bike or env.name, 'kind': kind, 'mode': mode,
            'entry': entry, 'seed': case_seed, 'duration': float(duration),
            'spec': spec, 'design': rep}


def _check_suite(modes, margin) -> None:
    _check_margin(margin)
    for m in modes:
        if m not in MODES:
            raise TrajectoryError(f'random_suite: mode must be one of {list(MODES)}, got {m!r}')
