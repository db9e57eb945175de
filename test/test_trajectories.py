"""
References (moto_control.references): analytic derivatives, C^4 smoothing, feasibility.

Derivatives are checked against sympy (Lissajous) and against central differences of the
next-lower derivative (every kind); geometry against its construction (radii, turn angles,
closure, waypoints); the check must refuse raw line-arc junctions and infeasible speeds.
"""

import math

from moto_control.errors import InfeasibleReferenceError, ReferenceNotSmoothError
from moto_control.errors import TrajectoryError
from moto_control.references import (
    Arc, check_reference, Circle, eq68, eq69, figure_eight, general_track, Line, Lissajous,
    ReferenceLimits, stadium, straights_and_arcs, waypoint_path, waypoint_trajectory)
import numpy as np
import pytest
import sympy as sp

WAYPOINTS = [(0, 0), (50, 0), (80, 20), (90, 50), (60, 70), (10, 50), (-20, 20)]


def _fd_check(traj, ts, rel=2e-5):
    """Each stated derivative equals the central difference of the one below it."""
    for t in ts:
        h = 1e-3
        Dp, Dm = traj.evaluate(t + h), traj.evaluate(t - h)
        D = traj.evaluate(t)
        for k in range(4):
            fd = (Dp[k] - Dm[k]) / (2 * h)
            scale = np.max(np.abs(D[k + 1])) + 1e-3
            np.testing.assert_allclose(fd, D[k + 1], atol=rel * scale * 50 + 1e-7,
                                       err_msg=f'{traj.name} order {k + 1} at t={t}')


def test_lissajous_matches_sympy_and_paper_start():
    """Eqs. (68)-(69): values and four derivatives equal sympy's; (68) starts at (0, 40)."""
    tau = sp.symbols('tau')
    for traj, ax, wx, ay, wy in ((eq68(), 25, 0.1, 40, 0.05), (eq69(), 7.5, 0.5, 15, 0.25)):
        X = ax * sp.sin(wx * sp.pi * tau)
        Y = ay * sp.cos(wy * sp.pi * tau)
        for tv in (0.0, 1.3, 7.77, 33.1):
            D = traj.evaluate(tv)
            for k in range(5):
                ref = [float(sp.diff(X, tau, k).subs(tau, tv)),
                       float(sp.diff(Y, tau, k).subs(tau, tv))]
                np.testing.assert_allclose(D[k], ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(eq68().evaluate(0.0)[0], [0.0, 40.0])
    np.testing.assert_allclose(eq69().evaluate(0.0)[0], [0.0, 15.0])
    assert eq68().period == pytest.approx(40.0)
    assert eq69().period == pytest.approx(8.0)
    assert math.isinf(Lissajous(1.0, 1.0, 1.0, math.sqrt(2.0)).period)


def test_circle_geometry():
    """A circle tangent at the origin: constant speed, radius R, centre on the +Y side."""
    c = Circle.tangent_at(0.0, 0.0, 0.0, radius=40.0, speed=8.0)
    D = c.evaluate_many(np.linspace(0.0, c.period, 50))
    np.testing.assert_allclose(c.evaluate(0.0)[:2], [[0.0, 0.0], [8.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(np.hypot(D[:, 1, 0], D[:, 1, 1]), 8.0)
    np.testing.assert_allclose(np.hypot(D[:, 2, 0], D[:, 2, 1]), 64.0 / 40.0)
    np.testing.assert_allclose(np.hypot(D[:, 0, 0], D[:, 0, 1] - 40.0), 40.0)
    np.testing.assert_allclose(c.evaluate(0.3), c.evaluate_many([0.3])[0])
    assert c.arc_length(0.0, c.period) == pytest.approx(2 * math.pi * 40.0, rel=1e-10)


@pytest.mark.parametrize('make', [stadium, general_track, figure_eight,
                                  lambda: waypoint_trajectory(WAYPOINTS, speed=6.0)])
def test_smoothed_paths_are_c4_and_closed(make):
    """Every smoothed kind passes the C^4 check, has consistent derivatives and closes."""
    traj = make()
    rep = check_reference(traj)
    assert rep.v_min > 0.0
    _fd_check(traj, np.linspace(0.1, traj.period - 0.1, 23))
    # periodic: the state at the end of a lap is the state at its start
    np.testing.assert_allclose(traj.evaluate(traj.period - 1e-7), traj.evaluate(0.0),
                               atol=1e-5 * (1 + np.abs(traj.evaluate(0.0)).max()))


def test_raw_line_arc_junction_is_refused():
    """Without transitions the curvature steps: the check names the acceleration jump."""
    items = [Line(50), Arc(30, math.pi), Line(100), Arc(30, math.pi), Line(50)]
    raw = straights_and_arcs(items, 8.0, transition=0.0)
    with pytest.raises(ReferenceNotSmoothError, match=r'acceleration.*t = 6\.2'):
        check_reference(raw)
    smooth = straights_and_arcs(items, 8.0, transition=8.0)
    check_reference(smooth)


def test_wrong_stated_derivative_is_refused():
    """A reference whose snap is wrong (here: zero) is not C^4 by its own account."""
    class BadSnap(Circle):
        def evaluate(self, t):
            D = super().evaluate(t)
            D[4] = 0.0
            return D

        def evaluate_many(self, ts):
            return np.array([self.evaluate(t) for t in ts])

    with pytest.raises(ReferenceNotSmoothError, match='snap'):
        check_reference(BadSnap(20.0, 5.0, name='bad'))


def test_segment_path_keeps_radii_and_turn_angles():
    """Arcs keep 1/R in their cores; a centred transition keeps the total heading change."""
    traj = general_track()
    path = traj.path
    kap = np.array([path.curvature(s) for s in np.arange(0.0, path.length, 0.5)])
    for R in (40.0, 30.0, 25.0, 50.0, 60.0):
        assert np.min(np.abs(np.abs(kap) - 1.0 / R)) < 1e-12, R
    th_end = path.heading_curvature(path.length - 1e-9)[0]
    assert th_end - path.heading_curvature(0.0)[0] == pytest.approx(2 * math.pi, abs=1e-8)
    # closed in position, and the tangent there is the start tangent
    np.testing.assert_allclose(path.derivatives(path.length - 1e-9)[:2],
                               path.derivatives(0.0)[:2], atol=1e-7)


def test_general_track_speed_follows_curvature():
    """General track: v_max on straights, sqrt(a_lat R) in the tightest turn, |a_t| bounded."""
    traj = general_track(v_max=14.0, a_lat_max=1.5, a_long_max=1.5)
    rep = check_reference(traj)
    assert rep.v_max == pytest.approx(14.0, abs=1e-9)
    assert rep.v_min == pytest.approx(math.sqrt(1.5 * 25.0), rel=1e-3)
    assert rep.a_long_max <= 1.5 * (1 + 1e-3)
    # lateral acceleration of the plateau speeds stays at the design value
    D = traj.evaluate_many(np.linspace(0.0, traj.period, 4001))
    v = np.hypot(D[:, 1, 0], D[:, 1, 1])
    a_n = np.abs(D[:, 1, 0] * D[:, 2, 1] - D[:, 1, 1] * D[:, 2, 0]) / v
    assert a_n.max() <= 1.5 * 1.01


def test_figure_eight_of_25m_loops():
    """The "8": starts at the crossing (origin), two loops of R = 25 m, speed 3.5-8.5 m/s."""
    traj = figure_eight()
    rep = check_reference(traj)
    np.testing.assert_allclose(traj.evaluate(0.0)[0], [0.0, 0.0], atol=1e-9)
    kap = [traj.path.curvature(s) for s in np.linspace(0, traj.path.length, 2001)]
    assert max(kap) == pytest.approx(1 / 25.0) and min(kap) == pytest.approx(-1 / 25.0)
    assert (rep.v_min, rep.v_max) == pytest.approx((3.5, 8.5), abs=1e-6)
    # steady-roll estimate at 8.5 m/s on 25 m: atan(v^2/(g R)) = 16.4 deg (paper: about 15)
    assert math.degrees(rep.roll_max) == pytest.approx(16.4, abs=0.3)
    # the second crossing is the origin again (the loops are mirror images)
    mid = traj.closest_point(0.0, 0.0, t_hint=0.5 * traj.period, window=5.0)
    assert mid.distance < 1e-6


def test_waypoint_spline_interpolates_and_has_unit_speed():
    """Smoothing 0 passes through every waypoint; the arc-length spline has |P_s| = 1."""
    path = waypoint_path(WAYPOINTS, closed=True)
    for p in WAYPOINTS:
        s = np.linspace(0, path.length, 20001)
        d = min(math.hypot(*(path.derivatives(x)[0] - p)) for x in s[::20])
        assert d < 0.5
    traj = waypoint_trajectory(WAYPOINTS, speed=5.0)
    for p in WAYPOINTS:
        assert traj.closest_point(*p).distance < 1e-6
    ps = np.array([np.hypot(*path.derivatives(x)[1]) for x in np.linspace(0, path.length, 97)])
    np.testing.assert_allclose(ps, 1.0, atol=1e-5)
    with pytest.raises(TrajectoryError, match='at least 7'):
        waypoint_path(WAYPOINTS[:5])


def test_infeasible_references_are_refused_with_the_number():
    """Roll and steer limits: the message names the value, the limit and the time."""
    with pytest.raises(InfeasibleReferenceError, match=r'roll 55\.7\d deg .* limit 40\.00'):
        check_reference(Circle(10.0, 12.0))          # atan(14.4/9.81) = 55.7 deg
    with pytest.raises(InfeasibleReferenceError, match='steer angle'):
        check_reference(Circle(1.5, 1.0))            # sigma = l/R = 0.91
    with pytest.raises(InfeasibleReferenceError, match='roll'):
        check_reference(eq69())                      # 63 deg at tau_dot = 1
    rep = check_reference(eq69(), mode='path')       # geometry only
    assert 0.5 < rep.tau_dot_max < 0.8               # the time suspension must slow it down
    rep = check_reference(eq68(), mode='path', limits=ReferenceLimits(roll_max=0.5))
    assert rep.tau_dot_max > 1.0


def test_closest_point_and_cross_track_sign():
    """Circle: distance |r - R| with the sign of the normal; eq. 68 keeps the branch."""
    c = Circle(40.0, 8.0)                                 # centre (0, 0), start at (40, 0)
    cp = c.closest_point(45.0, 1.0)
    assert cp.distance == pytest.approx(math.hypot(45, 1) - 40.0, rel=1e-9)
    assert cp.lateral < 0.0                               # outside a +turn: -normal side
    assert c.closest_point(30.0, 0.0).lateral == pytest.approx(10.0)
    traj = eq68()
    # near the crossing (0, 0) at tau = 10 and 30: the hint picks the branch
    for t0 in (10.0, 30.0):
        cp = traj.closest_point(0.3, 0.2, t_hint=t0, window=2.0)
        assert abs(cp.t - t0) < 0.2
    quad = traj.arc_length(0.0, 40.0)
    ts = np.linspace(0.0, 40.0, 200001)
    D = traj.evaluate_many(ts)
    trap = np.trapezoid(np.hypot(D[:, 1, 0], D[:, 1, 1]), ts)
    assert quad == pytest.approx(trap, rel=1e-8)


def test_closed_waypoints_at_the_curvature_speed_pass_the_c4_check():
    """
    Closed waypoint loops at the curvature speed profile pass the C^4 check.

    Regression: the controller node refused them (their snap has kinks where a speed ramp
    ends; the check's mismatch there shrinks as O(dt) on finer grids, a jump's does not).
    """
    for n, R, asp, vm in ((8, 60.0, 0.6, 8.0), (9, 100.0, 0.5, 10.0), (10, 150.0, 0.7, 12.0)):
        a = 2.0 * math.pi * np.arange(n) / n
        pts = [(R * math.cos(t), asp * R * math.sin(t) * (1.0 + 0.2 * math.sin(3.0 * t)))
               for t in a]
        traj = waypoint_trajectory(pts, closed=True, v_max=vm)
        assert traj.speed.bumps                 # the speed changes along it
        check_reference(traj)


def test_segment_path_position_is_continuous_at_its_nodes():
    """The position from the node before s uses the nodes' own rule: no jump at a node."""
    items = [Line(4.4), Arc(10.7, 2.31), Arc(7.7, 2.14), Arc(7.2, -0.73), Line(8.1)]
    path = straights_and_arcs(items, 1.3, transition=1.86, closed=False).path
    for s_node in path.node_s[1:-1]:
        before = np.array(path.position(s_node - 1e-9))
        after = np.array(path.position(s_node + 1e-9))
        assert np.abs(after - before).max() < 1e-8, s_node
