"""Full steering dynamics (16) with the servo torque: signs, the trail moment, rate tracking."""

import math

from moto_control.balance import lean_steer_rate
from moto_dynamics.lagrangian.model import evaluate, initial_state, LagrangianPlant, OUT, S
from moto_dynamics.params import load_params
import numpy as np
import pytest

PARAMS = {name: load_params(name).__class__(**{**load_params(name).__dict__,
                                               'steer_dynamic': 1.0})
          for name in ('table1_racing', 'pocket_bike')}


def _eval(p, x, u):
    dx = np.empty(len(S))
    out = np.empty(len(OUT))
    evaluate(x, np.asarray(u, dtype=float), p.to_array(), dx, out)
    return dx, out


@pytest.mark.parametrize('name', sorted(PARAMS))
@pytest.mark.parametrize('phi', [-0.2, 0.1, 0.3])
def test_standstill_steering_falls_into_the_lean(name, phi):
    """At rest, J_s steer_acc = M_s + trail gravity moment; a lean steers into the lean."""
    p = PARAMS[name]
    x = initial_state(p, v0=0.0, phi=phi)
    dx, out = _eval(p, x, [0.0, 0.0, 0.0])
    tau_g = p.m * p.g * p.b * p.l_t * math.cos(p.xi) ** 2 * math.sin(phi) / (p.l * math.cos(phi))
    assert out[OUT.tau_s] == 0.0
    assert dx[S.steer_rate] == pytest.approx((tau_g + out[OUT.M_s]) / p.J_s, rel=1e-12)
    assert math.copysign(1.0, dx[S.steer_rate]) == math.copysign(1.0, phi)
    pl = LagrangianPlant(p, x)
    pl.step([0.0, 0.0, 0.0], 0.05)
    assert math.copysign(1.0, pl.x[S.steer]) == math.copysign(1.0, phi)


@pytest.mark.parametrize('name', sorted(PARAMS))
def test_servo_tracks_the_rate_command_against_the_aligning_moment(name):
    """At speed the torque servo's angle follows the integrated rate command within 5 mrad."""
    p = PARAMS[name]
    v = 8.0
    pl = LagrangianPlant(p, initial_state(p, v0=v))
    w = v / p.r
    pl.step([0.3, w, w], 0.1)
    o = pl.outputs()
    assert pl.status == 0
    assert abs(o['M_s']) > 0.0                       # the tyre is pushing back
    assert pl.x[S.steer_ref] == pytest.approx(0.03, rel=1e-9)
    assert abs(pl.x[S.steer] - 0.03) < 5e-3
    assert pl.x[S.steer_rate] == pytest.approx(0.3, rel=0.12)
    assert abs(o['tau_s']) <= p.tau_s_max


@pytest.mark.parametrize('dynamic', [0.0, 1.0])
def test_lean_steer_law_balances_both_steering_models(dynamic):
    """The same rate-command law balances the kinematic (17) and the dynamic (16) steering."""
    base = load_params('table1_racing')
    p = base.__class__(**{**base.__dict__, 'steer_dynamic': dynamic})
    pl = LagrangianPlant(p, initial_state(p, v0=8.0, phi=0.05))
    w = 8.0 / p.r
    for _ in range(1000):
        x = pl.x
        pl.step([lean_steer_rate(x[S.phi], x[S.phi_dot], x[S.steer]), w, w], 0.01)
    assert pl.status == 0
    assert abs(pl.x[S.phi]) < 1e-3
