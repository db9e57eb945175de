"""
References made on the ride (moto_control.references.ride): anchored at the bike, the stop line.

- Anchored: a rigid motion. The start lies at the bike, the start tangent along its heading;
  speed and curvature along the whole reference are those of the reference as written (the
  envelope check holds), and each derivative row is the numerical derivative of the one
  above it (finite differences, independent of the rotation code).
- StopLine: a straight line; the speed falls monotonically from v_0 to v_end with the peak
  deceleration asked, then stays at v_end; position, velocity and acceleration agree with
  finite differences; the distance covered is the integral of the speed.
"""

import math

from moto_control.errors import TrajectoryError
from moto_control.references import anchored, build_reference, start_pose, StopLine
import numpy as np
import pytest


def _curvature(D):
    v, a = D[..., 1, :], D[..., 2, :]
    return (v[..., 0] * a[..., 1] - v[..., 1] * a[..., 0]) / np.hypot(v[..., 0], v[..., 1]) ** 3


@pytest.mark.parametrize('spec', [
    {'type': 'circle', 'radius': 15.0, 'speed': 2.5},
    {'type': 'eq68'},
    {'type': 'slalom', 'speed': 3.0, 'amplitude': 0.5, 'wavelength': 12.0, 'cycles': 2},
])
@pytest.mark.parametrize('pose', [(3.0, -7.0, 0.4), (-120.0, 55.0, -2.9), (0.0, 0.0, math.pi)])
def test_anchored_is_a_rigid_motion_that_starts_at_the_bike(spec, pose):
    base = build_reference(spec)
    a = anchored(base, *pose)
    X, Y, h = start_pose(a)
    assert (X, Y) == pytest.approx(pose[:2], abs=1e-9)
    assert math.remainder(h - pose[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    ts = np.linspace(0.0, float(base.span), 400)
    Db, Da = base.evaluate_many(ts), a.evaluate_many(ts)
    np.testing.assert_allclose(np.hypot(*Da[:, 1, :].T), np.hypot(*Db[:, 1, :].T), rtol=1e-12)
    np.testing.assert_allclose(_curvature(Da), _curvature(Db), rtol=1e-9, atol=1e-12)
    # pairwise distances are kept (rigid), and evaluate == evaluate_many
    i, j = 17, 311
    assert np.linalg.norm(Da[i, 0] - Da[j, 0]) == pytest.approx(
        np.linalg.norm(Db[i, 0] - Db[j, 0]), rel=1e-12)
    np.testing.assert_allclose(a.evaluate(float(ts[i])), Da[i], atol=1e-12)
    # each row is the derivative of the one above (central differences)
    h_ = 1e-4
    t = float(ts[123])
    d = (a.evaluate(t + h_) - a.evaluate(t - h_)) / (2 * h_)
    np.testing.assert_allclose(d[:4], a.evaluate(t)[1:], rtol=1e-5, atol=1e-5)


def test_stop_line_brakes_with_the_peak_deceleration_then_holds_v_end():
    line = StopLine(2.0, -1.0, 0.7, v_0=4.0, v_end=1.25, decel=1.5)
    ts = np.linspace(0.0, line.ramp_time + 5.0, 20001)
    D = np.array([line.evaluate(float(t)) for t in ts])
    speed = np.hypot(D[:, 1, 0], D[:, 1, 1])
    assert speed[0] == pytest.approx(4.0)
    assert np.all(np.diff(speed) <= 1e-12)
    assert speed[-1] == pytest.approx(1.25)
    assert np.max(np.hypot(D[:, 2, 0], D[:, 2, 1])) == pytest.approx(1.5, rel=1e-3)
    # straight: every point on the line through the start along the heading
    u = np.array([math.cos(0.7), math.sin(0.7)])
    rel = D[:, 0, :] - np.array([2.0, -1.0])
    np.testing.assert_allclose(rel[:, 0] * u[1] - rel[:, 1] * u[0], 0.0, atol=1e-9)
    # the distance covered is the integral of the speed (trapezoid, independent)
    s = rel @ u
    np.testing.assert_allclose(s[-1], np.trapezoid(speed, ts), rtol=1e-6)
    # derivatives agree with finite differences inside and after the ramp
    for t in (0.3 * line.ramp_time, 0.8 * line.ramp_time, line.ramp_time + 1.0):
        h_ = 1e-5
        d = (line.evaluate(t + h_) - line.evaluate(t - h_)) / (2 * h_)
        np.testing.assert_allclose(d[:3], line.evaluate(t)[1:4], rtol=1e-5, atol=1e-6)


def test_stop_line_below_v_end_has_no_ramp_and_bad_input_is_refused():
    line = StopLine(0.0, 0.0, 0.0, v_0=0.5, v_end=1.25, decel=1.0)
    assert line.ramp_time == 0.0
    assert line.evaluate(2.0)[1, 0] == pytest.approx(1.25)
    with pytest.raises(TrajectoryError):
        StopLine(0.0, 0.0, 0.0, v_0=3.0, v_end=0.0, decel=1.0)
