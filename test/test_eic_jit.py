"""
The compiled EIC step (moto_control.eic.compiled) gives the reference's commands to 1e-9.

Step by step: along closed-loop runs driven by the plain-Python reference
(:func:`moto_control.eic.eic_step`), both modes (tracking and path following), both bikes,
with the paper's sensor noise, and the option sets that switch its branches (presets
``bike``, ``paper``, ``agile``; ``allocation='paper'``, ``front_drag`` measured and none,
``steer_map='exact'``, ``roll_a_ry='commanded'``, ``lat_limit='roll_margin'``), the compiled
step gets the same controller state, estimate and reference and must return the same new
state, commands and diagnostics to 1e-9 (relative, absolute below 1) and the same flags.
Then whole runs: the offline loop's log with the compiled step equals the reference's to
1e-9 over 20 s on both modes and bikes.
"""

import dataclasses
import math

from moto_control.eic import compiled as eic_jit
from moto_control.eic import eic_init, eic_step, EICConfig, EICOutput
from moto_control.estimator import estimator_init, estimator_update, EstimatorConfig
from moto_control.offline import run_closed_loop, sensor_reading
from moto_control.references import Circle, eq68, general_track, Lissajous
from moto_control.velocity_field import VelocityFieldGains, vf_step
from moto_dynamics.lagrangian.model import evaluate, initial_state, LagrangianPlant, OUT, S
from moto_dynamics.lagrangian.steady_turn import start_state
from moto_dynamics.params import load_params
from moto_dynamics.sensors import NoiseConfig, SensorModel
import numpy as np
import pytest

POCKET = load_params('pocket_bike')
TABLE1 = load_params('table1_racing')
TOL = 1e-9


def _close(a, b):
    """Return True if two floats agree to TOL (relative above 1, absolute below)."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= TOL * max(1.0, abs(a), abs(b))


def _compare_along_run(params, cfg, x0, T, reference=None, path=None, vf=None, seed=1):
    """Drive the loop with the reference step; compare the compiled step at every step."""
    plant = LagrangianPlant(params, x0)
    noise = NoiseConfig()
    sensors = SensorModel(params, noise, seed)
    est_cfg = EstimatorConfig(roll=noise.roll, yaw=noise.yaw, velocity=noise.velocity)
    o, dx = np.empty(len(OUT)), np.empty(len(S))
    evaluate(plant.x, plant.u, plant.p, dx, o)
    z = sensor_reading(sensors, plant.x, o)
    est = estimator_init(est_cfg, z)
    st = None
    tau, steps, limited = 0.0, 0, set()
    for k in range(int(round(T / 0.01))):
        if k > 0:
            evaluate(plant.x, plant.u, plant.p, dx, o)
            z = sensor_reading(sensors, plant.x, o)
        est, xb = estimator_update(est_cfg, est, z)
        if st is None:
            st = eic_init(cfg, xb)
        if path is not None:
            c, s = math.cos(xb.psi), math.sin(xb.psi)
            tau_n, ref, _ = vf_step(path, vf, tau, xb.X, xb.Y, 0.01,
                                    c * xb.v_rx - s * xb.v_ry, s * xb.v_rx + c * xb.v_ry)
        else:
            ref = reference.evaluate(k * 0.01)
        st_ref, out_ref = eic_step(cfg, st, xb, ref, 0.01)
        st_jit, out_jit = eic_jit.eic_step_jit(cfg, st, xb, ref, 0.01)
        for name, a, b in zip(st_ref._fields, st_ref, st_jit):
            assert _close(a, b), f'step {k}: state {name} {a!r} != {b!r}'
        for name in EICOutput._fields[:-1]:
            a, b = getattr(out_ref, name), getattr(out_jit, name)
            assert _close(a, b), f'step {k}: output {name} {a!r} != {b!r}'
        assert tuple(map(bool, out_ref.flags)) == tuple(out_jit.flags), f'step {k}: flags'
        limited.update(n for n, f in zip(out_ref.flags._fields, out_ref.flags) if f)
        steps += 1
        st = st_ref
        om_f = out_ref.omega_f if math.isfinite(out_ref.omega_f) else params.omega_max
        plant.step((out_ref.steer_rate, om_f, out_ref.omega_r), 0.01)
        if path is not None:
            tau = tau_n
        if plant.fallen:
            break
    return steps, limited


CIRCLE = Circle(5.0, 3.0)
SLOW_CIRCLE = Circle(10.0, 2.0)      # 1.52 v* of Table 1: inside [v_int_lo, v_int_hi]
EIGHT = Lissajous(12.0, 0.25, 18.0, 0.125)
TRACK = general_track()
CASES = [
    ('pocket tracking bike', POCKET, EICConfig.preset('bike', params=POCKET),
     start_state(POCKET, CIRCLE.evaluate(0.0)), {'reference': CIRCLE}),
    ('pocket path bike', POCKET, EICConfig.preset('bike', params=POCKET),
     start_state(POCKET, EIGHT.evaluate(0.0)),
     {'path': EIGHT, 'vf': VelocityFieldGains(jerk_feedforward=1.0)}),
    ('table1 tracking paper', TABLE1, EICConfig(params=TABLE1),
     start_state(TABLE1, TRACK.evaluate(0.0)), {'reference': TRACK}),
    ('table1 path paper from 0.1 m/s', TABLE1, EICConfig(params=TABLE1),
     initial_state(TABLE1, v0=0.1, X=0.0, Y=40.0), {'path': eq68(), 'vf': VelocityFieldGains()}),
    ('table1 path agile', TABLE1, EICConfig.preset('agile', params=TABLE1),
     initial_state(TABLE1, v0=0.1, X=0.0, Y=15.0),
     {'path': Lissajous(7.5, 0.5 * math.pi, 15.0, 0.25 * math.pi),
      'vf': VelocityFieldGains(beta1=0.00825, beta2=80.0, v_max=5.0, jerk_feedforward=1.0)}),
    ('table1 tracking allocation paper, exact steer map', TABLE1,
     EICConfig(params=TABLE1, allocation='paper', steer_map='exact'),
     start_state(TABLE1, TRACK.evaluate(0.0)), {'reference': TRACK}),
    ('table1 tracking front drag measured', TABLE1,
     EICConfig(params=TABLE1, front_drag='measured', roll_a_ry='physical'),
     start_state(TABLE1, TRACK.evaluate(0.0)), {'reference': TRACK}),
    ('table1 path front drag none, roll margin', TABLE1,
     EICConfig(params=TABLE1, front_drag='none', lat_limit='roll_margin',
               jerk_antiwindup=True), initial_state(TABLE1, v0=0.1, X=0.0, Y=40.0),
     {'path': eq68(), 'vf': VelocityFieldGains()}),
    ('table1 tracking bike at 1.5 v* (internal-pole boost)', TABLE1,
     EICConfig.preset('bike', params=TABLE1), start_state(TABLE1, SLOW_CIRCLE.evaluate(0.0)),
     {'reference': SLOW_CIRCLE}),
]


def test_compatible_with_the_configuration():
    """eic_jit knows every EICConfig and EICGains field (else the loop cannot use it)."""
    assert eic_jit.COMPATIBLE
    assert set(eic_jit.CONFIG_FIELDS) == {f.name for f in dataclasses.fields(EICConfig)} - {
        'params', 'gains'}


@pytest.mark.parametrize('name, params, cfg, x0, kw', CASES, ids=[c[0] for c in CASES])
def test_compiled_step_equals_reference_along_a_run(name, params, cfg, x0, kw):
    """Every step of a 12 s run: the compiled step's state, commands, flags = reference's."""
    steps, limited = _compare_along_run(params, cfg, x0, 12.0, **kw)
    assert steps == 1200, f'{name}: fell after {steps} steps'
    assert limited, 'no limit bound: the run does not reach the clipping branches'


@pytest.mark.parametrize('name, params, cfg, x0, kw', CASES[:4], ids=[c[0] for c in CASES[:4]])
def test_compiled_loop_equals_reference_loop(name, params, cfg, x0, kw):
    """Whole 20 s runs: the log (states, commands' effects, flags) agrees to 1e-9."""
    kw = dict(kw)
    if 'vf' in kw:
        kw['vf_gains'] = kw.pop('vf')
    a = run_closed_loop(params, cfg, x0, 20.0, noise=NoiseConfig(), seed=2, compiled=True,
                        **kw)
    b = run_closed_loop(params, cfg, x0, 20.0, noise=NoiseConfig(), seed=2, compiled=False,
                        **kw)
    assert a.data.shape == b.data.shape == (2000, 20)
    np.testing.assert_allclose(a.data, b.data, rtol=TOL, atol=TOL)


def test_compiled_step_refuses_a_non_finite_state():
    """A nan estimate raises ControllerError, as the reference does."""
    from moto_control.eic import BikeState
    from moto_control.errors import ControllerError
    cfg = EICConfig(params=TABLE1)
    x = BikeState(0.0, 0.0, 0.0, math.nan, 0.0, 5.0, 0.0, 0.0)
    st = eic_init(cfg, x._replace(phi=0.0))
    with pytest.raises(ControllerError):
        eic_jit.eic_step_jit(cfg, st, x, eq68().evaluate(0.0), 0.01)


def test_compiled_step_is_built_from_the_controllers_source():
    """One source: the compiled step and its callees are the controller's code objects."""
    from moto_control.eic import controller
    for name in ('_step', '_allocation', '_lateral_bound', '_long_stiffness', 'steer_roll_off'):
        compiled = eic_jit._H[name]
        assert getattr(compiled, 'py_func', compiled).__code__ is getattr(
            controller, name).__code__, name
