"""
The pocket-bike variant of the multibody plant (config/params/pocket_bike_multibody.yaml).

The set is the Nehaoua geometry Froude-scaled to a 50 kg riderless pocket bike (see the
YAML ``sources`` and docs/multibody.md). Checks: it loads and validates, its size, the static
load split of eq. (60), M SPD at random states, straight running at 5 m/s through the inner
loops of its ``_sim`` block, and the IMU reading +g at rest.
"""

import dataclasses

from moto_control.balance import lean_steer_rate
from moto_dynamics import frames
from moto_dynamics.multibody import model as mb
from moto_dynamics.multibody.actuators import ActuatorParams
from moto_dynamics.multibody.params import load_multibody_params
from moto_dynamics.multibody.sim_plant import MultibodySimConfig, MultibodySimPlant
from moto_dynamics.params import config_dir
from moto_dynamics.sensors import NoiseConfig
from moto_dynamics.simulator import COMMAND_NAMES, InitialState, Simulator
from moto_dynamics.units import deg_to_rad, G_STANDARD
import numpy as np
import pytest
import yaml

S = mb.S
NAME = 'pocket_bike_multibody'
NAMES = list(COMMAND_NAMES)


@pytest.fixture(scope='module')
def model():
    """Return ``(params, front, rear)`` of the pocket-bike set."""
    return load_multibody_params(NAME)


def _sim_config() -> MultibodySimConfig:
    """Build the inner loops and IMU mount of the YAML's ``_sim`` block, by hand."""
    data = yaml.safe_load((config_dir() / 'params' / f'{NAME}.yaml').read_text())['_sim']
    ap = {k: deg_to_rad(v['deg']) if isinstance(v, dict) else v
          for k, v in data['actuators'].items()}
    return MultibodySimConfig(actuators=ActuatorParams(**ap), imu_x=data['imu_x'],
                              imu_z=data['imu_z'])


def test_make_plant_uses_the_sets_own_inner_loops():
    """``make_plant('multibody', NAME)`` reads the ``_sim`` block (not the full-size loops)."""
    from moto_dynamics.simulator import make_plant
    plant = make_plant('multibody', NAME)
    assert plant.config == _sim_config()
    assert plant.config.actuators != ActuatorParams()


@pytest.fixture(scope='module')
def plant(model):
    """Return one simulator plant with the pocket bike's own inner loops."""
    return MultibodySimPlant(*model, _sim_config())


def _world(x, p):
    """Return world CoM positions (6, 3) of the bodies."""
    jv = np.zeros((6, 3, 11))
    jw = np.zeros((6, 3, 11))
    rot = np.zeros((6, 3, 3))
    pos = np.zeros((6, 3))
    ctc = np.zeros((2, 5, 3))
    sus = np.zeros(3)
    mb.kinematics(x[3], x[4], x[5], x[6], x[7], x[8], p, jv, jw, rot, pos, ctc, sus)
    c, s = np.cos(x[S.psi]), np.sin(x[S.psi])
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return pos @ rz.T + np.array([x[S.x], x[S.y], 0.0])


def test_set_loads_validates_and_has_the_pocket_bike_size(model):
    """Total mass 40-60 kg, wheelbase 0.9-1.0 m, 0.141 m wheels, every value sourced."""
    params, front, rear = model
    masses = mb.body_masses(params)
    assert 40.0 <= masses.sum() <= 60.0
    assert masses.sum() == pytest.approx(50.0)
    p, _, _ = mb.pack(params, front, rear)
    pos = _world(mb.initial_state(0.0), p)
    wheelbase = pos[mb.BODY.Rf, 0] - pos[mb.BODY.Rr, 0]
    assert 0.9 <= wheelbase <= 1.0
    assert wheelbase == pytest.approx(0.95, abs=1e-3)
    # wheel centres sit one radius above the ground at zero travel
    assert pos[mb.BODY.Rr, 2] == pytest.approx(params.rho_r, abs=1e-3)
    assert pos[mb.BODY.Rf, 2] == pytest.approx(params.rho_f, abs=1e-3)
    assert params.rho_f == params.rho_r == 0.141
    data = yaml.safe_load((config_dir() / 'params' / f'{NAME}.yaml').read_text())
    for key in ('scaling_law', 'geometry', 'masses', 'inertias', 'suspension', 'tyres'):
        assert key in data['sources']


def test_static_load_split_matches_eq60(model):
    """After settling, F_zf = W (x_G - x_cr) / l (eq. 60, F_B = 0) and F_zr = W - F_zf."""
    params = model[0]
    p, _, _ = mb.pack(*model)
    plant = mb.MultibodyPlant(*model)
    plant.step(np.zeros(4), 4.0)
    out = plant.outputs()
    masses = mb.body_masses(params)
    weight = masses.sum() * params.g
    pos = _world(plant.x, p) - np.array([plant.x[S.x], plant.x[S.y], 0.0])
    x_g = masses @ pos[:, 0] / masses.sum()
    x_cf, x_cr = out['x_cf'], out['x_cr']
    wheelbase = x_cf - x_cr
    fzf = weight * (x_g - x_cr) / wheelbase
    np.testing.assert_allclose(out['Fz_f'], fzf, rtol=1e-6)
    np.testing.assert_allclose(out['Fz_r'], weight - fzf, rtol=1e-6)
    # the documented split: about 47 % front (pocket_bike.yaml b = 0.45 m of 0.95 m)
    assert out['Fz_f'] / weight == pytest.approx(0.45 / 0.95, abs=0.005)
    assert np.all(np.abs(out['dx'][11:22]) < 1e-3)
    # the same static travel as a fraction of the size as nehaoua_2013 (k ~ r_F / L,
    # F0 ~ r_F: lambda ~ L), a few mm
    full = mb.MultibodyPlant(*load_multibody_params('nehaoua_2013'))
    full.step(np.zeros(4), 4.0)
    scale = 0.95 / 1.365
    assert plant.x[S.lam_f] == pytest.approx(scale * full.x[S.lam_f], rel=0.1)
    assert out['lam_r'] == pytest.approx(scale * full.outputs()['lam_r'], rel=0.1)


def test_mass_matrix_symmetric_positive_definite(model):
    """M is symmetric positive definite at random states; M[0, 0] is the total mass."""
    p, _, _ = mb.pack(*model)
    rng = np.random.default_rng(5)
    for _ in range(50):
        x = mb.initial_state(rng.uniform(0.0, 15.0))
        x[S.psi] = rng.uniform(-np.pi, np.pi)
        x[S.z] = rng.uniform(-0.01, 0.01)
        x[S.phi:S.mu + 1] = rng.uniform(-1.0, 1.0, 5) * np.array([0.5, 0.1, 0.4, 0.02, 0.1])
        x[S.v_x:S.zeta_r_dot + 1] = rng.normal(size=11) * np.array(
            [5.0, 1.0, 0.5, 0.3, 1.0, 0.5, 1.0, 0.2, 0.5, 30.0, 30.0])
        m = mb.mass_matrix(x, p)
        np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12)
        assert np.linalg.eigvalsh(m).min() > 1e-4
        np.testing.assert_allclose(m[0, 0], 50.0, rtol=1e-12)


def test_straight_running_at_5_m_s_holds_speed_without_falling(plant, model):
    """Through the inner loops with a lean-steer balancer, 5 m/s is held for 3 s, upright."""
    rho_r = model[0].rho_r
    sim = Simulator(plant, InitialState(v0=5.0, roll=0.01), noise=NoiseConfig.noiseless())
    cmd = 5.0 / rho_r
    rolls = []
    for _ in range(300):                 # 10 ms command period, 3 s
        d = dict(zip(sim.truth_names, sim.sample().truth))
        rate_sae = lean_steer_rate(frames.roll_from_ros(d['roll [rad]']),
                                   d['roll_rate [rad/s]'], frames.steer_from_ros(d['steer [rad]']))
        sim.command(NAMES, [frames.steer_to_ros(rate_sae), cmd, cmd])
        sim.advance()
        rolls.append(d['roll [rad]'])
    s = sim.sample()
    d = dict(zip(sim.truth_names, s.truth))
    assert not s.fallen
    assert s.odom.v_x == pytest.approx(5.0, rel=0.02)
    assert max(abs(r) for r in rolls[-100:]) < 0.01       # the initial lean is taken out
    assert abs(s.odom.y) < 0.5 and abs(s.truth_odom.yaw) < 0.1
    assert d['normal_load_front [N]'] > 0.0 and d['normal_load_rear [N]'] > 0.0


def test_at_rest_the_imu_reads_plus_g(plant):
    """Upright at rest the level-mounted IMU reads (0, 0, +g) (REP 145)."""
    sim = Simulator(plant, InitialState(v0=0.0, yaw=0.3), noise=NoiseConfig.noiseless())
    for _ in range(50):
        sim.command(NAMES, [0.0, 0.0, 0.0])
        sim.advance()
    s = sim.sample()
    np.testing.assert_allclose(s.imu.linear_acceleration, [0.0, 0.0, G_STANDARD], atol=1e-3)
    np.testing.assert_allclose(s.imu.angular_velocity, 0.0, atol=1e-6)
    assert s.truth_odom.yaw == pytest.approx(0.3, abs=1e-9) and abs(s.truth_odom.roll) < 1e-9


def _coast(plant, rho_r, front_cmd, n=50):
    """Run 0.5 s at 5 m/s with the lean-steer balancer and front_cmd; return the truths."""
    sim = Simulator(plant, InitialState(v0=5.0), noise=NoiseConfig.noiseless())
    rows = []
    for _ in range(n):
        d = dict(zip(sim.truth_names, sim.sample().truth))
        rate_sae = lean_steer_rate(frames.roll_from_ros(d['roll [rad]']),
                                   d['roll_rate [rad/s]'], frames.steer_from_ros(d['steer [rad]']))
        sim.command(NAMES, [frames.steer_to_ros(rate_sae), front_cmd, 5.0 / rho_r])
        sim.advance()
        rows.append(d)
    rows.append(dict(zip(sim.truth_names, sim.sample().truth)))
    return rows


def test_passive_front_has_no_brake(plant, model):
    """The set's front is passive: a full front-brake command gives no torque, free rolling."""
    assert plant.config.actuators.front_passive and plant.params.front_passive
    rho_r = model[0].rho_r
    free = _coast(plant, rho_r, plant.config.actuators.omega_max)
    braked = _coast(plant, rho_r, 0.0)
    assert all(d['brake_torque_front [N m]'] == 0.0 for d in braked)
    for a, b in zip(free, braked):
        assert a == b
    assert abs(braked[-1]['slip_ratio_front [1]']) < 0.01
    # the same bike with a front brake: the command brakes the front wheel
    ap = dataclasses.replace(plant.config.actuators, front_passive=False)
    active = MultibodySimPlant(*model, dataclasses.replace(plant.config, actuators=ap))
    rows = _coast(active, rho_r, 0.0)
    assert max(d['brake_torque_front [N m]'] for d in rows) > 1.0
