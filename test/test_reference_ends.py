"""
The ends of a reference are no harsher than its body.

Every reference kind of moto_control.references.spec, and every kind of the random
references (moto_control.references.random_refs), is drawn with seeded random parameters
inside the pocket bike's operating envelope. Along its nominal motion (constant or profiled
speed v, path curvature kappa) the steady-turn roll is ``atan(v^2 kappa / g)``; its time
derivative, the roll rate, is computed from the stated derivatives (no differences). Over
the first and the last stretch (lead-in and lead-out: the straight before a manoeuvre and
the blend into it, the start of an open path) the peak |curvature| and the peak |roll rate|
must be at most the body's, within 5 %:

- slalom: the ends lie before the first and after the last full-amplitude curvature peak
  (|kappa| >= 99 % of its largest); the body is between them;
- double lane change: the ends are the straights and the outer quarter of the two changes;
- open lines and arcs (lane changes, courses): the straights and the outer quarter of the
  first and last curvature transitions;
- open waypoints (on a curve from straight to straight): the first and the last waypoint
  interval;
- closed references (circle, Lissajous, eq68/eq69, tracks, closed splines) have no body
  apart from their ends: they must close seamlessly (curvature and roll rate at the end of
  the lap are those at its start).
"""

import math
import re

from moto_control.envelope import check_envelope, load_envelope
from moto_control.errors import EnvelopeError
from moto_control.references.random_refs import (ALL_KINDS, envelope_report, inside_envelope,
                                                 R_lo, random_reference)
from moto_control.references.spec import build_reference
import numpy as np
import pytest

ENV = load_envelope('pocket_bike')
G = 9.80665
TOL = 0.05
SEEDS = (11, 12, 13)
#: a gentle slalom: 0.5 m at a 10 m wavelength and 4 m/s
GENTLE = {'type': 'slalom', 'speed': 4.0, 'amplitude': 0.5, 'wavelength': 10.0, 'cycles': 3}


def nominal(traj, t=None):
    """Return t, arc length, positions, signed curvature and roll rate of the nominal motion."""
    t = np.linspace(0.0, traj.span, 8001) if t is None else np.asarray(t, dtype=float)
    D = traj.evaluate_many(t)
    v1, v2, v3 = D[:, 1], D[:, 2], D[:, 3]
    sp = np.hypot(v1[:, 0], v1[:, 1])
    cross = v1[:, 0] * v2[:, 1] - v1[:, 1] * v2[:, 0]
    dcross = v1[:, 0] * v3[:, 1] - v1[:, 1] * v3[:, 0]
    dsp = (v1[:, 0] * v2[:, 0] + v1[:, 1] * v2[:, 1]) / sp
    kappa = cross / sp ** 3
    a_n = cross / sp                         # v^2 kappa
    da_n = dcross / sp - cross * dsp / sp ** 2
    roll_rate = (da_n / G) / (1.0 + (a_n / G) ** 2)
    s = np.concatenate(([0.0], np.cumsum(0.5 * (sp[1:] + sp[:-1]) * np.diff(t))))
    return t, s, D[:, 0], kappa, roll_rate


def _slalom_ends(kappa):
    """Return the ends mask: before the first and after the last full-amplitude kappa peak."""
    a = np.abs(kappa)
    peak = np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:])
                          & (a[1:-1] >= 0.99 * a.max())) + 1
    assert len(peak) >= 2, 'a slalom of at least one cycle has two full peaks'
    idx = np.arange(len(a))
    return (idx < peak[0]) | (idx > peak[-1])


def ends_mask(spec, traj, t, s, pos, kappa):
    """Return the mask of the ends of an open reference (see the module docstring)."""
    kind = spec['type']
    if kind == 'slalom':
        return _slalom_ends(kappa)
    if kind == 'double_lane_change':
        scale = spec.get('scale', 1.0)
        x1 = spec.get('lead', 15.0 * scale)
        x2 = x1 + 55.0 * scale
        x = pos[:, 0]
        return (x < x1 + 0.25 * 30.0 * scale) | (x > x2 + 0.75 * 25.0 * scale)
    if kind == 'straights_arcs':
        q = 0.25 * spec.get('transition', 10.0)
        lead, tail = spec['items'][0]['line'], spec['items'][-1]['line']
        return (s < lead - q) | (s > s[-1] - tail + q)
    if kind == 'waypoints':
        pts = spec['points']
        t1 = traj.closest_point(*pts[1]).t
        t2 = traj.closest_point(*pts[-2]).t
        return (t <= t1) | (t >= t2)
    raise AssertionError(f'no ends for {kind}')


def _inside(spec):
    return inside_envelope(envelope_report(build_reference(spec), ENV), ENV)


def _draw(rng, make):
    for _ in range(50):
        spec = make(rng)
        if spec is not None and _inside(spec):
            return spec
    raise AssertionError('no draw inside the envelope')


def _stadium(rng):
    v = float(rng.uniform(ENV.v_min, ENV.v_max))
    R = R_lo(ENV, v) * float(rng.uniform(1.2, 3.0))
    L = float(rng.uniform(5.0, 30.0))
    tr = float(rng.uniform(0.3, 0.9)) * min(L, math.pi * R)
    return {'type': 'straights_arcs', 'speed': v, 'closed': True, 'transition': tr,
            'items': [{'line': 0.5 * L}, {'arc': {'radius': R, 'angle': math.pi}},
                      {'line': L}, {'arc': {'radius': R, 'angle': math.pi}},
                      {'line': 0.5 * L}]}


def _open_waypoints(rng):
    """Waypoints on a random curve from straight to straight (sums of sin^4 bumps)."""
    n = int(rng.integers(7, 12))
    x = np.linspace(0.0, 1.0, n)
    x[1:-1] += rng.uniform(-0.25, 0.25, n - 2) / (n - 1)
    a = rng.normal(0.0, 0.08, 3)
    y = sum(aj * np.sin((j + 1) * math.pi * x) ** 4 for j, aj in enumerate(a))
    unit = np.column_stack([x, y])
    v = float(rng.uniform(ENV.v_min, ENV.v_max))
    probe = build_reference({'type': 'waypoints', 'points': (100.0 * unit).tolist(),
                             'closed': False, 'speed': v})
    k_max = float(np.max(np.abs(nominal(probe)[3])))
    size = 100.0 * k_max * R_lo(ENV, v) * float(rng.uniform(1.2, 2.5))
    size = max(size, 20.0 * (n - 1))
    return {'type': 'waypoints', 'closed': False, 'speed': v,
            'points': (size * unit).tolist()}


def _general_track(rng):
    v_max = float(rng.uniform(0.5, 1.0)) * ENV.v_max
    return {'type': 'general_track', 'v_max': v_max,
            'a_lat_max': float(rng.uniform(0.5, 1.5)),
            'a_long_max': float(rng.uniform(0.3, 1.5))}


def _eight(rng):
    amp = float(rng.uniform(0.0, 1.5))
    v_mean = float(rng.uniform(ENV.v_min + amp, ENV.v_max - amp))
    return {'type': 'eight_r25', 'radius': float(rng.uniform(15.0, 28.0)), 'v_mean': v_mean,
            'v_amplitude': amp}


def _slalom_spec(rng):
    """Draw a slalom from its own fields (lead, tail and heading too)."""
    spec = random_reference(ENV, rng, kind='slalom')
    spec['theta_0'] = float(rng.uniform(-math.pi, math.pi))
    spec['lead'] = float(rng.uniform(0.0, 2.0)) * spec['wavelength']
    spec['tail'] = float(rng.uniform(0.0, 2.0)) * spec['wavelength']
    return spec


OWN = {'straights_arcs_closed': _stadium, 'waypoints_open': _open_waypoints,
       'general_track': _general_track, 'eight_r25': _eight, 'slalom_spec': _slalom_spec}
CASES = ([('random', k, seed) for k in ALL_KINDS for seed in SEEDS]
         + [('own', k, seed) for k in OWN for seed in SEEDS]
         + [('fixed', 'eq68', 0), ('fixed', 'eq69', 0), ('fixed', 'gentle_slalom', 0)])


def _spec(source, kind, seed):
    rng = np.random.default_rng(seed)
    if source == 'random':
        return random_reference(ENV, rng, kind=kind)
    if source == 'own':
        return _draw(np.random.default_rng(1000 + seed), OWN[kind])
    return dict(GENTLE) if kind == 'gentle_slalom' else {'type': kind}


def _closed(spec):
    return spec['type'] in ('circle', 'lissajous', 'eq68', 'eq69', 'general_track',
                            'eight_r25') or spec.get('closed') is True


@pytest.mark.parametrize('source,kind,seed', CASES)
def test_the_ends_are_no_harsher_than_the_body(source, kind, seed):
    """Peak |curvature| and roll rate of the ends are at most the body's (5 %)."""
    spec = _spec(source, kind, seed)
    traj = build_reference(spec)
    t, s, pos, kappa, rate = nominal(traj)
    if _closed(spec):
        # no body apart from the ends: the lap closes on itself, no start transient
        assert math.isfinite(traj.period)
        _, _, _, k_end, r_end = nominal(traj, [0.0, traj.period * (1.0 - 1e-7)])
        scale_k = np.max(np.abs(kappa)) + 1e-12
        scale_r = np.max(np.abs(rate)) + 1e-12
        assert abs(k_end[1] - k_end[0]) <= 1e-3 * scale_k
        assert abs(r_end[1] - r_end[0]) <= 1e-3 * scale_r
        return
    ends = ends_mask(spec, traj, t, s, pos, kappa)
    body = ~ends
    assert ends.any() and body.any()
    k_e, k_b = np.abs(kappa[ends]).max(), np.abs(kappa[body]).max()
    r_e, r_b = np.abs(rate[ends]).max(), np.abs(rate[body]).max()
    deg = 180.0 / math.pi
    assert k_e <= (1.0 + TOL) * k_b, (
        f'{kind}: peak curvature of the ends {k_e:.4f} 1/m > body {k_b:.4f} 1/m')
    assert r_e <= (1.0 + TOL) * r_b, (
        f'{kind}: peak roll rate of the ends {r_e * deg:.1f} deg/s > body {r_b * deg:.1f} deg/s')


def test_the_gentle_slalom_is_inside_the_pocket_bikes_envelope():
    """0.5 m at a 10 m wavelength and 4 m/s: inside; its roll rate peaks in the body."""
    traj = build_reference(GENTLE)
    rep = check_envelope(traj, ENV)
    assert rep.roll_rate_use < 1.0
    assert rep.turn_use < 1.0
    t, s, pos, kappa, rate = nominal(traj)
    ends = _slalom_ends(kappa)
    assert np.abs(rate[ends]).max() <= np.abs(rate[~ends]).max() * (1.0 + 1e-3)


def test_a_slalom_beyond_the_envelope_is_refused_where_its_body_is():
    """A body too quick for the roll-rate limit: the refusal names a point of the body."""
    spec = dict(GENTLE, amplitude=0.8, wavelength=9.0, speed=4.5)
    traj = build_reference(spec)
    with pytest.raises(EnvelopeError, match='roll rate') as err:
        check_envelope(traj, ENV)
    t_at = float(re.search(r'at t = ([0-9.]+) s', str(err.value)).group(1))
    t, s, pos, kappa, rate = nominal(traj)
    ends = _slalom_ends(kappa)
    body_t = t[~ends]
    assert body_t.min() - 0.05 <= t_at <= body_t.max() + 0.05, (t_at, body_t.min(), body_t.max())
