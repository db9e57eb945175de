"""Unit tests of moto_control.reengage: acquiring a reference from a moving bike (no ROS)."""

import math

from moto_control.reengage import acquire
from moto_control.references import Circle, eq68
import pytest


def test_keeps_the_reference_point_in_hand_when_it_is_near():
    """A bike on its reference point keeps tau: a run that never left it is unchanged."""
    path = eq68()
    x, y = path.evaluate(0.0)[0]
    a = acquire(path, x + 0.3, y, 0.1, 0.0, tau=0.0)
    assert a.kept and a.tau == 0.0 and a.jump == 0.0


@pytest.mark.parametrize('tau_true', [3.0, 17.5, 41.0])
def test_restart_at_tau_0_finds_the_nearest_point_ahead(tau_true):
    """A bike half-way round eq. 68 with tau 0 in hand gets the tau of its own position."""
    path = eq68()
    D = path.evaluate(tau_true)
    x, y = D[0] + 0.2 * D[1] / math.hypot(*D[1])      # 0.2 m ahead along the tangent
    a = acquire(path, x, y, D[1][0], D[1][1], tau=0.0)
    assert not a.kept
    assert a.distance < 0.05
    expected = tau_true + 0.2 / math.hypot(*D[1])
    assert (a.tau - expected + 1.0) % path.period == pytest.approx(1.0, abs=0.02)
    assert a.alignment > 0.99 and a.jump > 1.0


def test_a_crossing_is_taken_on_the_branch_the_bike_drives():
    """At the self-crossing of the eight the branch whose tangent agrees wins."""
    path = eq68()
    ts = [t * 0.01 for t in range(int(path.span * 100))]
    pts = path.evaluate_many(ts)[:, 0, :]
    # the crossing: two far-apart parameters at (almost) the same point
    best = None
    for i in range(0, len(ts), 5):
        for j in range(i + 500, len(ts), 5):
            d = math.hypot(*(pts[i] - pts[j]))
            if best is None or d < best[0]:
                best = (d, ts[i], ts[j])
    _, t1, t2 = best
    for t in (t1, t2):
        D = path.evaluate(t)
        a = acquire(path, D[0][0], D[0][1], D[1][0], D[1][1])
        assert a.alignment > 0.9, (t, a)
        assert a.distance < 0.5


def test_tracking_retimes_a_circle_and_refuses_nan():
    """On a circle the re-timed parameter puts the reference beside the bike."""
    c = Circle(radius=40.0, speed=8.0)
    D = c.evaluate(12.0)
    a = acquire(c, *D[0], *D[1], tau=0.0)
    assert a.distance < 1e-6
    assert (a.tau - 12.0) % c.period == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(ValueError):
        acquire(c, math.nan, 0.0, 0.0, 0.0)
