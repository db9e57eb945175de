"""
Identification from rides (no ROS): channels against the sensor models, the grid, the fit.

- The predicted channels (:func:`moto_control.identification.simulate.measure`) equal the
  simulator's noise-free IMU, odometry and encoder samples read back through the same
  converters ``identify`` reads a bag with (an independent path: ``moto_dynamics.sensors``
  builds them in ROS axes).
- The grid holds each command over its period and marks a gap.
- A noise-free ride of a perturbed bike, closed loop with the excitation, identifies the
  perturbed values (the pendulum length to 1 %, the rest to a few %); a ride that is too
  short is refused in one line.
- The written set is complete: it loads by path, equals the estimate, and keeps the initial
  set's envelope block.
"""

import dataclasses
import math

from moto_control.identification import ride as R
from moto_control.identification.excitation import Excitation, excitation_command
from moto_control.identification.fit import fit, pendulum_length
from moto_control.identification.report import parameter_set, table
from moto_control.identification.simulate import measure
from moto_dynamics import frames
from moto_dynamics.lagrangian.model import evaluate, initial_state
from moto_dynamics.params import load_params, read_param_file
from moto_dynamics.sensors import encoder_truth, imu_truth, NoiseConfig, odom_truth
from moto_dynamics.simulator import ACTUATED_NAMES, InitialState, Simulator
import numpy as np
import pytest
import yaml

FACTORS = {'h': 1.2, 'I_x': 0.7, 'l_t': 1.2, 'k_gamma': 0.75, 'k_phi': 1.3, 'k_lambda': 1.3,
           'tau_steer': 1.4, 'tau_wheel': 0.7}


def _random_state(rng, p):
    x = initial_state(p, v0=float(rng.uniform(1.5, 5.0)))
    x[3] = rng.uniform(-0.5, 0.5)
    x[4] = rng.uniform(-1.0, 1.0)
    x[6] = rng.uniform(-0.1, 0.1)
    x[7] = rng.uniform(-0.3, 0.3)
    x[8] = rng.uniform(-1.0, 1.0)
    x[11] = rng.uniform(-0.05, 0.05)
    x[12] = rng.uniform(-0.05, 0.05)
    x[13] = rng.uniform(-1.0, 1.0)
    return x


def test_predicted_channels_are_the_sensor_models_samples():
    p = load_params('pocket_bike')
    pv = p.to_array()
    rng = np.random.default_rng(4)
    for _ in range(50):
        x = _random_state(rng, p)
        dx, out, y = np.empty(15), np.empty(27), np.empty(len(R.CHANNELS))
        evaluate(x, np.zeros(3), pv, dx, out)
        measure(x, out, pv, y)
        imu = imu_truth(x, out, p)
        od = odom_truth(x, out)
        enc = encoder_truth(x)
        ch = {}
        ch.update(R.imu_channels(imu.orientation, imu.angular_velocity, imu.linear_acceleration))
        ch.update(R.odom_channels(od.v_x, od.v_y))
        ch.update(R.joint_channels(enc.steer, enc.steer_rate, enc.front_rate, enc.rear_rate))
        for name, i in R.CH.items():
            assert y[i] == pytest.approx(ch[name], abs=1e-9), name


def test_the_multisine_scales_with_the_square_of_the_speed_below_v_full():
    """Same roll excitation at every speed: the steering's roll moment grows with v^2."""
    exc, full = Excitation(v_full=3.0), Excitation()
    t = np.linspace(6.0, 9.0, 301)          # after the fade-in
    ref = np.array([full.steer_rate(x) for x in t])
    rms = float(np.sqrt(np.mean(ref ** 2)))
    assert 0.3 < rms < 0.5                  # about the RMS asked (a short window)
    for v, scale in ((1.5, 0.25), (-1.5, 0.25), (3.0, 1.0), (4.5, 1.0), (0.0, 0.0)):
        got = np.array([exc.steer_rate(x, v) for x in t])
        np.testing.assert_allclose(got, scale * ref, rtol=1e-12, atol=1e-15)
    # the speed steps are not scaled; without a speed the multisine is full
    assert excitation_command(exc, 7.0, 0.2, 1.0)[1] == excitation_command(full, 7.0, 0.2)[1]
    assert excitation_command(exc, 7.0, 0.2)[0] == full.steer_rate(7.0)


def test_grid_holds_each_command_over_its_period_and_marks_gaps():
    t = np.arange(0, 100) * 0.01
    t = np.delete(t, [50, 51, 52])          # a gap of 4 periods
    u = np.column_stack([np.arange(len(t)), np.zeros(len(t)), np.ones(len(t))]).astype(float)
    imu = {'t': t, 'phi': np.zeros(len(t)), 'w_x': np.zeros(len(t))}
    joints = {'t': t, 'steer': np.zeros(len(t))}
    ride = R.ride_from_streams({'t': t, 'u': u}, imu, None, joints)
    assert ride.period == pytest.approx(0.01)
    assert len(ride.t) == 100
    assert ride.u[10, 0] == 10.0              # the command stamped t_10 holds on [t_10, t_11)
    assert not ride.valid[51] and not ride.valid[52] and ride.valid[49] and ride.valid[53]
    assert math.isnan(ride.y[51, R.CH['phi']])
    with pytest.raises(R.IdentificationError, match='no commands'):
        R.ride_from_streams({'t': t[:3], 'u': u[:3]}, imu, None, joints)


def synthetic_ride(true_p, ctl_p, T, noise, seed=1, exc=Excitation()):
    """Ride the excitation offline: the simulator core, the node's controller, the sensors."""
    from moto_control.eic import eic_init, eic_step_function
    from moto_control.estimator import estimator_init, estimator_update, reading_from_samples
    from moto_control.offline.cases import controller_for
    from moto_control.offline.loop import _estimator_config, _LastEvaluation, _reference_point
    from moto_control.references.tracks import figure_eight
    path = figure_eight(radius=6.0, center_distance=16.0, transition=3.0, v_mean=3.0,
                        v_amplitude=1.0)
    d = path.evaluate(0.0)
    sim = Simulator(true_p, InitialState(v0=float(math.hypot(d[1][0], d[1][1])),
                                         yaw=frames.yaw_to_ros(math.atan2(d[1][1], d[1][0]))),
                    noise=noise, seed=seed)
    cfg, vf = controller_for(ctl_p, {})
    step = eic_step_function(True)
    dt = float(sim.period)
    est_cfg = _estimator_config(NoiseConfig(), dt)
    path = _LastEvaluation(path)
    tau, est, st = 0.0, None, None
    imu, odom, joints, cmd = [], [], [], []
    for k in range(int(round(T / dt))):
        s = sim.sample()
        imu.append(R.imu_channels(s.imu.orientation, s.imu.angular_velocity,
                                  s.imu.linear_acceleration))
        odom.append(R.odom_channels(s.odom.v_x, s.odom.v_y))
        e = s.encoders
        joints.append(R.joint_channels(e.steer, e.steer_rate, e.front_rate, e.rear_rate))
        z = reading_from_samples(s.imu, s.odom, s.encoders)
        est, xb = estimator_update(est_cfg, est or estimator_init(est_cfg, z), z)
        st = st or eic_init(cfg, xb)
        tau, ref, _ = _reference_point(None, path, vf, tau, xb, k * dt, dt)
        st, out = step(cfg, st, xb, ref, dt)
        dsr, dom = excitation_command(exc, k * dt, true_p.r)
        u = frames.command_from_sae((out.steer_rate + dsr, out.omega_f, out.omega_r + dom))
        sim.command(ACTUATED_NAMES, [float(u[0]), float(u[2])])
        cmd.append(R.command_channels(u[0], 0.0, u[2]))
        sim.advance()
        assert not sim.fallen
    tt = np.arange(len(cmd)) * dt

    def stack(rows):
        return dict(t=tt, **{key: np.array([r[key] for r in rows]) for key in rows[0]})
    return R.ride_from_streams({'t': tt, 'u': np.array(cmd)}, stack(imu), stack(odom),
                               stack(joints))


@pytest.fixture(scope='module')
def perturbed_ride():
    nominal = load_params('pocket_bike')
    true = dataclasses.replace(nominal, **{k: getattr(nominal, k) * f
                                           for k, f in FACTORS.items()})
    return nominal, true, synthetic_ride(true, nominal, 40.0, NoiseConfig.noiseless())


def test_a_noise_free_ride_identifies_the_perturbed_bike(perturbed_ride):
    nominal, true, ride = perturbed_ride
    res = fit(nominal, ride)
    e = res.estimates
    assert e['L'].value == pytest.approx(pendulum_length(true), rel=0.01)
    assert e['L'].initial == pytest.approx(pendulum_length(nominal))
    for name, tol in (('h', 0.03), ('l_t', 0.05), ('k_gamma', 0.10), ('tau_steer', 0.02),
                      ('tau_wheel', 0.05)):
        assert e[name].determined, name
        assert e[name].value == pytest.approx(getattr(true, name), rel=tol), name
    # measured values stay; the fit improves on the initial set on held-out segments
    for name in ('m', 'l', 'b', 'r'):
        assert getattr(res.params, name) == getattr(nominal, name)
    assert res.cost < 0.05 * res.cost_initial
    assert res.fit_validation['phi'] > res.fit_validation_initial['phi']
    assert res.fit_validation['w_x'] > 90.0


def test_fixed_values_are_held_and_reported(perturbed_ride):
    nominal, true, ride = perturbed_ride
    res = fit(nominal, ride, fixed={'h': true.h})
    assert res.params.h == true.h
    assert res.estimates['h'].why == 'fixed by --fix'
    assert res.estimates['L'].value == pytest.approx(pendulum_length(true), rel=0.01)
    # I_x follows from L and the fixed h
    assert res.params.I_x == pytest.approx(true.h * true.m * (res.estimates['L'].value
                                                              - true.h))


def test_too_short_a_ride_is_refused_in_one_line(perturbed_ride):
    nominal, _, ride = perturbed_ride
    short = ride.subset(ride.t < 10.0)
    with pytest.raises(R.IdentificationError, match=r'too little riding: \d+ s') as err:
        fit(nominal, short)
    assert '\n' not in str(err.value)


def test_the_written_set_is_complete_and_loads_by_path(perturbed_ride, tmp_path):
    nominal, true, ride = perturbed_ride
    res = fit(nominal, ride, candidates=('L', 'h', 'tau_steer'))
    _, mapping = read_param_file('pocket_bike')
    data = parameter_set(res, mapping, 'my_bike', ['bag_a'], {})
    f = tmp_path / 'my_bike.yaml'
    f.write_text(yaml.safe_dump(data, sort_keys=False))
    loaded = load_params(str(f))
    for fld in dataclasses.fields(loaded):
        assert getattr(loaded, fld.name) == pytest.approx(getattr(res.params, fld.name),
                                                          rel=1e-5), fld.name
    block = data['_identification']
    for key in ('L', 'h', 'I_x', 'tau_steer'):
        assert set(block[key]) == {'value', 'std', 'determined', 'why'}
    assert data['_envelope'] == mapping['_envelope']
    from moto_control.envelope import load_envelope
    assert load_envelope(str(f)).name
    assert any(line.startswith('h ') for line in table(res, {}))
