"""
Slalom, double lane change and closed spline references built from mappings.

Built by moto_control.references.spec. Each kind must pass the C^4 check and have the
geometry its fields state: the slalom body's peaks are the amplitude, the double lane change's
side lane is offset by 3.5 m times the scale, a closed spline is periodic in all five rows.
"""

import math

from moto_control.errors import TrajectoryError
from moto_control.references import build_reference, check_reference, ISO3888_SECTIONS
from moto_control.references import REFERENCE_TYPES, slalom_baseline, slalom_body
import numpy as np
import pytest


def _lateral(traj, theta_0=0.0, X_0=0.0, Y_0=0.0, n=6001):
    """Return (along, lateral) of the sampled path in the baseline frame [m]."""
    D = traj.evaluate_many(np.linspace(0.0, traj.t_end, n))
    dx, dy = D[:, 0, 0] - X_0, D[:, 0, 1] - Y_0
    c, s = math.cos(theta_0), math.sin(theta_0)
    return c * dx + s * dy, -s * dx + c * dy


def test_new_kinds_are_listed():
    """The two new kinds are known types."""
    assert {'slalom', 'double_lane_change'} <= set(REFERENCE_TYPES)


def test_slalom_geometry_and_smoothness():
    """
    Body peaks equal the amplitude, 2 cycles give 4 of them, ramps below it, straight ends, C^4.

    The body is the sine-generated curve of the amplitude and wavelength (its peaks exactly
    the amplitude, half a wavelength apart along the baseline); each ramp adds a peak of about
    half the amplitude and one of about the amplitude (the last ramp peak may exceed it by
    1.5 %), and 1.5 wavelengths and a little of baseline.
    """
    A, lam, cycles = 1.5, 24.0, 2
    spec = {'type': 'slalom', 'speed': 5.0, 'amplitude': A, 'wavelength': lam,
            'cycles': cycles, 'lead': 10.0, 'theta_0': {'deg': 30.0}, 'X_0': 3.0, 'Y_0': -2.0}
    traj = build_reference(spec)
    rep = check_reference(traj)
    assert rep.smooth_residual < 1e-3
    np.testing.assert_allclose([rep.v_min, rep.v_max], 5.0, rtol=1e-4)
    x, y = _lateral(traj, math.radians(30.0), 3.0, -2.0)
    assert np.max(np.abs(y)) <= 1.02 * A
    # baseline: lead 10 m + the slalom's (ramps, cycles wavelengths) + tail 10 m
    base = slalom_baseline(A, lam, cycles)
    assert x[-1] == pytest.approx(10.0 + base + 10.0, rel=1e-6)
    assert 3.0 * lam < base - cycles * lam < 3.2 * lam
    np.testing.assert_allclose(y[x < 10.0], 0.0, atol=1e-6)
    np.testing.assert_allclose(y[x > x[-1] - 10.0], 0.0, atol=1e-6)
    # the local extrema of the offset: two per ramp, then the body's 2 cycles of the amplitude
    mid = (x > 10.0) & (x < x[-1] - 10.0)
    xm, ym = x[mid], y[mid]
    ext = np.flatnonzero((np.diff(np.sign(np.diff(ym))) != 0)) + 1
    ext = ext[np.abs(ym[ext]) > 1e-3 * A]
    peaks = ym[ext]
    assert len(peaks) == 2 + 2 * cycles + 2
    assert peaks[0] > 0.0 and np.all(np.sign(peaks[1:]) == -np.sign(peaks[:-1]))
    body = slice(2, 2 + 2 * cycles)
    np.testing.assert_allclose(np.abs(peaks[body]), A, rtol=1e-3)
    np.testing.assert_allclose(np.diff(xm[ext][body]), 0.5 * lam, rtol=5e-3)   # grid 0.02 m
    assert abs(peaks[0]) < 0.6 * A and abs(peaks[-1]) < 0.6 * A
    # the body's curvature theta_m k is the largest (the ramps do not exceed it); it is a
    # little below the sine's A k^2
    theta_m, k = slalom_body(A, lam)
    assert rep.kappa_max == pytest.approx(theta_m * k, rel=2e-3)
    assert theta_m * k < A * (2.0 * math.pi / lam) ** 2


def test_slalom_rejects_bad_cycles():
    """Cycles must be a positive multiple of 0.5; unknown fields are named."""
    base = {'type': 'slalom', 'speed': 5.0, 'amplitude': 1.0, 'wavelength': 20.0}
    with pytest.raises(TrajectoryError, match='cycles'):
        build_reference(dict(base, cycles=1.3))
    with pytest.raises(TrajectoryError, match='cycles'):
        build_reference(base)
    with pytest.raises(TrajectoryError, match='bogus'):
        build_reference(dict(base, cycles=1, bogus=1))


@pytest.mark.parametrize('scale', [1.0, 0.4])
def test_double_lane_change_iso_shape(scale):
    """The side lane is offset 3.5 scale (1 %), the sections are ISO 3888-1's times scale."""
    speed = 10.0 * math.sqrt(scale)
    traj = build_reference({'type': 'double_lane_change', 'speed': speed, 'scale': scale})
    rep = check_reference(traj)
    assert rep.smooth_residual < 1e-3
    x, y = _lateral(traj)
    entry, change, side, back, exit_ = (scale * L for L in ISO3888_SECTIONS)
    assert x[-1] == pytest.approx(scale * sum(ISO3888_SECTIONS), rel=1e-6)
    lane = (x > entry + change) & (x < entry + change + side)
    np.testing.assert_allclose(y[lane], 3.5 * scale, rtol=0.01)
    assert np.max(y) == pytest.approx(3.5 * scale, rel=0.01)
    np.testing.assert_allclose(y[x < entry], 0.0, atol=1e-6 * scale)
    np.testing.assert_allclose(y[x > x[-1] - exit_], 0.0, atol=1e-6 * scale)
    # the lanes are straight: curvature vanishes there
    D = traj.evaluate(float(np.interp(entry + change + 0.5 * side, x,
                                      np.linspace(0.0, traj.t_end, len(x)))))
    assert abs(D[1, 0] * D[2, 1] - D[1, 1] * D[2, 0]) < 1e-6


def test_double_lane_change_lead_and_tail():
    """Lead and tail lengthen the entry and exit straights only."""
    traj = build_reference({'type': 'double_lane_change', 'speed': 8.0, 'scale': 0.5,
                            'lead': 20.0, 'tail': 40.0})
    x, y = _lateral(traj)
    assert x[-1] == pytest.approx(20.0 + 0.5 * 80.0 + 40.0, rel=1e-6)
    np.testing.assert_allclose(y[x < 20.0], 0.0, atol=1e-6)
    assert np.max(y) == pytest.approx(1.75, rel=0.01)


def test_closed_spline_is_periodic_and_c4():
    """Waypoints on a perturbed ellipse, closed: a periodic C^4 curve through the points."""
    n = 8
    ang = 2.0 * math.pi * np.arange(n) / n
    r = 1.0 + 0.1 * np.cos(3.0 * ang)
    pts = np.column_stack([40.0 * r * np.cos(ang), 25.0 * r * np.sin(ang)]).tolist()
    traj = build_reference({'type': 'waypoints', 'points': pts, 'closed': True, 'speed': 6.0})
    check_reference(traj)
    T = traj.period
    assert math.isfinite(T)
    a, b = traj.evaluate(0.0), traj.evaluate(T - 1e-9)
    for k in range(5):
        np.testing.assert_allclose(b[k], a[k], atol=1e-5 * (1.0 + np.abs(a[k]).max()))
    # it passes through every waypoint
    P = traj.evaluate_many(np.linspace(0.0, T, 4001))[:, 0]
    for p in pts:
        assert np.min(np.hypot(*(P - p).T)) < 0.05
