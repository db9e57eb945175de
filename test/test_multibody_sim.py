"""
The multibody plant behind the simulator core and sim_node: inner loops, REP 145, contract signs.

Covers moto_dynamics/multibody/actuators.py (pure inner loops),
moto_dynamics/multibody/sim_plant.py
(the plant adapter) through moto_dynamics/simulator.py, and a short sim_node lockstep run with
``model:=multibody``.
"""

from contextlib import contextmanager
import math
import threading
import time

from moto_control.balance import lean_steer_rate
from moto_dynamics import frames
from moto_dynamics.multibody.actuators import (ActuatorParams, InnerLoops, ServoState,
                                               steering_servo, wheel_speed_loops,
                                               WheelLoopState)
from moto_dynamics.multibody.sim_plant import GROUND_TRUTH_NAMES, load_multibody_sim_plant
from moto_dynamics.sensors import NoiseConfig
from moto_dynamics.simulator import (COMMAND_NAMES, InitialState, make_plant, Simulator)
from moto_dynamics.units import G_STANDARD
import numpy as np
import pytest

NAMES = list(COMMAND_NAMES)
AP = ActuatorParams()
RHO_R = 0.297      # rear wheel radius of nehaoua_2013 [m]


@pytest.fixture(scope='module')
def plant():
    """Return one multibody simulator plant, shared by the module (trim and JIT once)."""
    return load_multibody_sim_plant('nehaoua_2013')


def _truth(sim, sample):
    return dict(zip(sim.truth_names, sample.truth))


# ----------------------------------------------------------------------------- pure loops
def test_servo_follows_a_rate_command_on_a_pure_inertia():
    """On J = 0.763 kg m^2 the steer follows a 0.5 rad/s ramp within 2 mrad and 2 %."""
    j, delta, rate, st = 0.763, 0.0, 0.0, ServoState()
    for _ in range(200):
        st, tau = steering_servo(st, 0.5, delta, rate, AP)
        rate += tau / j * AP.dt
        delta += rate * AP.dt
    assert delta == pytest.approx(0.1, abs=2e-3)
    assert rate == pytest.approx(0.5, rel=0.02)


def test_servo_torque_is_limited_and_the_reference_does_not_wind_up():
    """Against a blocked steer the torque stays at the limit; the reference stays near."""
    st = ServoState()
    for _ in range(2000):
        st, tau = steering_servo(st, 3.0, 0.0, 0.0, AP)
    assert tau == pytest.approx(AP.steer_torque_max)
    assert st.delta_ref <= AP.steer_torque_max / AP.steer_kp + 1e-12
    st, tau = steering_servo(ServoState(), -100.0, 0.0, 0.0, AP)   # clamped to steer_rate_max
    assert st.delta_ref == pytest.approx(-AP.steer_rate_max * AP.dt)
    assert tau == -AP.steer_torque_max


def test_wheel_loops_drive_brake_and_front_brakes_only():
    """Slow rear: drive; fast rear: rear brake; the front only ever brakes."""
    _, d, bf, br = wheel_speed_loops(WheelLoopState(), 10.0, 10.0, 10.0, 9.0, AP)
    assert d > 0.0 and bf == 0.0 and br == 0.0
    _, d, bf, br = wheel_speed_loops(WheelLoopState(), 10.0, 10.0, 10.0, 11.0, AP)
    assert d == 0.0 and br > 0.0 and bf == 0.0
    _, d, bf, br = wheel_speed_loops(WheelLoopState(), 8.0, 10.0, 10.0, 10.0, AP)
    assert bf == pytest.approx(AP.front_brake_kp * 2.0) and d == br == 0.0
    _, d, bf, br = wheel_speed_loops(WheelLoopState(), 50.0, 10.0, 10.0, 10.0, AP)
    assert bf == 0.0                     # commanding above free rolling: the front rolls free
    _, d, bf, br = wheel_speed_loops(WheelLoopState(), 0.0, 0.0, 1e3, 1e3, AP)
    assert bf == AP.front_brake_max and br == AP.rear_brake_max and d == 0.0
    loops = InnerLoops(AP)
    assert loops.torques((0.0, 10.0, 10.0), 0.0, 0.0, 10.0, 10.0) == (0.0, 0.0, 0.0, 0.0)


def test_actuator_params_are_validated():
    """A negative gain or a zero period is refused."""
    with pytest.raises(ValueError, match='steer_kd'):
        ActuatorParams(steer_kd=-1.0)
    with pytest.raises(ValueError, match='dt'):
        ActuatorParams(dt=0.0)


# ----------------------------------------------------------------------------- simulator core
def test_make_plant_names_the_models():
    """make_plant builds both models and refuses others."""
    assert make_plant('lagrangian').truth_names[0] == 'x [m]'
    with pytest.raises(ValueError, match='multibody'):
        make_plant('wheelbarrow')


def test_upright_at_rest_reads_plus_g_on_imu_z(plant):
    """REP 145 through the multibody chain: (0, 0, +g) at rest, pure-yaw orientation."""
    sim = Simulator(plant, InitialState(v0=0.0, x=3.0, y=-2.0, yaw=0.7), seed=1)
    acc = []
    for _ in range(100):
        sim.command(NAMES, [0.0, 0.0, 0.0])
        sim.advance()
        s = sim.sample()
        acc.append(s.imu.linear_acceleration)
    acc = np.array(acc)
    np.testing.assert_allclose(acc.mean(axis=0), [0.0, 0.0, G_STANDARD], atol=0.002)
    assert abs(acc[:, 2].std() - 0.005) < 0.0015
    t = s.truth_odom
    assert (t.x, t.y) == pytest.approx((3.0, -2.0), abs=1e-6)
    assert t.yaw == pytest.approx(0.7, abs=1e-9) and abs(t.roll) < 1e-9
    d = _truth(sim, s)
    assert d['normal_load_front [N]'] == pytest.approx(1085.5, abs=0.5)
    assert d['normal_load_rear [N]'] == pytest.approx(1042.2, abs=0.5)
    assert d['wheel_lift_front [1]'] == d['wheel_lift_rear [1]'] == 0.0
    values = dict(s.plant_values)
    for key in ('suspension_travel_front [m]', 'suspension_travel_rear [m]',
                'normal_load_front [N]', 'normal_load_rear [N]', 'wheel_lift_front [1]',
                'wheel_lift_rear [1]'):
        assert key in values and key in sim.truth_names


def test_wheel_speed_loop_holds_a_commanded_speed(plant):
    """From 5 m/s, a rear command of 8 m/s / rho_r settles within 0.5 % (upright, straight)."""
    sim = Simulator(plant, InitialState(v0=5.0), noise=NoiseConfig.noiseless())
    cmd = 8.0 / RHO_R
    for _ in range(800):
        sim.command(NAMES, [0.0, 1.2 * cmd, cmd])
        sim.advance()
    s = sim.sample()
    d = _truth(sim, s)
    assert s.encoders.rear_rate == pytest.approx(cmd, rel=0.005)
    assert s.odom.v_x == pytest.approx(8.0, rel=0.01)
    assert d['brake_torque_front [N m]'] == 0.0     # front command above free rolling
    assert not s.fallen


def test_wheel_loop_holds_a_commanded_braking_slip(plant):
    """
    At 8 m/s a rear command 7 % below free rolling gives about 7 % braking slip within 0.3 s.

    The EIC allocates forces as slips through the wheel-speed commands, so the loop must hold
    a slip against the tyre (gains of 60 N m s/rad reached only 20 % of it; docs/multibody.md).
    """
    sim = Simulator(plant, InitialState(v0=8.0), noise=NoiseConfig.noiseless())
    slips = []
    for _ in range(30):
        d = _truth(sim, sim.sample())
        v = d['v_rx [m/s]']
        sim.command(NAMES, [0.0, 2.0 * v / RHO_R, 0.93 * v / RHO_R])
        sim.advance()
        slips.append(_truth(sim, sim.sample())['slip_ratio_rear [1]'])
    assert slips[9] > 0.8 * 0.056       # 0.1 s: most of it (the plant's rolling radius < rho_r)
    assert slips[-1] == pytest.approx(0.066, abs=0.006)
    assert _truth(sim, sim.sample())['brake_torque_rear [N m]'] > 100.0


def test_steering_servo_follows_a_rate_command(plant):
    """
    At 6 m/s a 0.2 rad/s steer-rate command for 0.2 s turns the bar 0.04 rad left.

    The servo lags its reference by about 20 ms under the tyre and trail moments (like the
    Lagrangian plant's 20 ms servo), so the steer is 0.036 rad.
    """
    sim = Simulator(plant, InitialState(v0=6.0), noise=NoiseConfig.noiseless())
    for _ in range(20):
        sim.command(NAMES, [0.2, 6.0 / RHO_R, 6.0 / RHO_R])
        sim.advance()
    s = sim.sample()
    assert 0.04 - 0.2 * 0.03 < s.encoders.steer < 0.04
    assert s.encoders.steer_rate == pytest.approx(0.2, abs=0.03)
    d = _truth(sim, s)
    assert d['servo_steer_ref [rad]'] == pytest.approx(0.04, abs=1e-9)


def test_steady_left_turn_signs_follow_the_contract(plant):
    """Balanced in a left lean: yaw rate > 0, roll < 0, steer > 0 (ROS), y grows."""
    sim = Simulator(plant, InitialState(v0=6.0), noise=NoiseConfig.noiseless())
    y0 = sim.sample().odom.y
    for _ in range(800):
        s = sim.sample()
        d = _truth(sim, s)
        rate_sae = lean_steer_rate(frames.roll_from_ros(d['roll [rad]']) + 0.15,
                                   d['roll_rate [rad/s]'], frames.steer_from_ros(d['steer [rad]']))
        sim.command(NAMES, [frames.steer_to_ros(rate_sae), 6.0 / RHO_R, 6.0 / RHO_R])
        sim.advance()
    s = sim.sample()
    d = _truth(sim, s)
    assert not s.fallen
    assert s.odom.yaw_rate > 0.1 and s.imu.angular_velocity[2] > 0.1
    assert s.imu.roll < -0.1 and s.truth_odom.roll < -0.1 and d['roll [rad]'] < -0.1
    assert s.encoders.steer > 0.01 and d['steer [rad]'] > 0.01
    assert s.odom.y > y0 + 1.0
    v, w = s.truth_odom.v_x, s.truth_odom.yaw_rate
    assert v * w == pytest.approx(G_STANDARD * math.tan(abs(d['roll [rad]'])), rel=0.1)
    # IMU rates are the rear body's: (roll rate, yaw rate sin roll, yaw rate cos roll)
    np.testing.assert_allclose(s.imu.angular_velocity[1:],
                               [w * math.sin(d['roll [rad]']), w * math.cos(d['roll [rad]'])],
                               atol=2e-3)
    assert d['normal_load_front [N]'] > 0.0 and d['normal_load_rear [N]'] > 0.0


def test_fall_then_lying_still(plant):
    """With the steer held at 0 the bike capsizes; samples then show it lying still."""
    sim = Simulator(plant, InitialState(v0=2.0, roll=0.05), noise=NoiseConfig.noiseless())
    for _ in range(600):
        sim.command(NAMES, [0.0, 2.0 / RHO_R, 2.0 / RHO_R])
        sim.advance()
        if sim.fallen:
            break
    assert sim.fallen
    s0 = sim.sample()
    for _ in range(5):
        sim.advance()
    s1 = sim.sample()
    assert s1.status == 1 and _truth(sim, s1)['fallen [1]'] == 1.0
    np.testing.assert_array_equal(s1.truth, s0.truth)
    assert np.linalg.norm(s1.imu.linear_acceleration) == pytest.approx(G_STANDARD, rel=1e-9)
    assert s1.odom.v_x == 0.0 and s1.encoders.rear_rate == 0.0
    sim.reset(InitialState(v0=1.0))
    assert not sim.fallen


def test_same_seed_is_bit_identical(plant):
    """Two runs with the same seed give identical samples."""
    def run():
        sim = Simulator(plant, InitialState(v0=5.0), seed=4)
        out = []
        for k in range(100):
            sim.command(NAMES, [0.1 * math.sin(0.1 * k), 5.0 / RHO_R, 5.0 / RHO_R])
            sim.advance()
            s = sim.sample()
            out.append(s.imu.linear_acceleration.tobytes() + s.truth.tobytes())
        return out
    assert run() == run()


# ----------------------------------------------------------------------------- sim_node
@contextmanager
def _node_and_probe(overrides):
    """Run sim_node with a probe that answers every sample (lockstep), in a fresh context."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from helpers.sim import Probe
    from moto_sim_node.sim_node import SimNode
    ctx = Context()
    rclpy.init(context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    node = probe = thread = None
    try:
        node = SimNode(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
        probe = Probe(ctx, lambda k, p: [0.0, 5.0 / RHO_R, 5.0 / RHO_R], node.sim.period_ns)
        executor.add_node(node)
        executor.add_node(probe)
        thread = threading.Thread(target=executor.spin, daemon=True)
        thread.start()
        yield node, probe
    finally:
        if probe is not None:
            probe.respond = None
        executor.shutdown(timeout_sec=5.0)
        if thread is not None:
            thread.join(5.0)
        for n in (probe, node):
            if n is not None:
                n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_sim_node_lockstep_with_the_multibody_plant_publishes_every_topic():
    """model:=multibody (params_file default: nehaoua_2013): every topic, names, diagnostics."""
    overrides = {'model': 'multibody', 'mode': 'lockstep', 'v0': 5.0,
                 'diagnostics_period': 0.1}
    with _node_and_probe(overrides) as (node, probe):
        end = time.monotonic() + 30.0
        while node.sim.k < 100 and time.monotonic() < end:
            time.sleep(0.01)
        assert node.sim.k >= 100, node.sim.k
        time.sleep(0.2)
        msgs = {t: probe.get(t) for t in ('/imu/data', '/odom', '/joint_states', '/clock',
                                          '/ground_truth/odom', '/ground_truth/state',
                                          '/diagnostics')}
    for topic, got in msgs.items():
        assert len(got) >= (5 if topic == '/diagnostics' else 50), topic
    gt = msgs['/ground_truth/state'][-1]
    assert tuple(gt.name[:len(GROUND_TRUTH_NAMES)]) == GROUND_TRUTH_NAMES
    d = dict(zip(gt.name, gt.position))
    assert d['v_rx [m/s]'] == pytest.approx(5.0, abs=0.05) and d['fallen [1]'] == 0.0
    assert d['normal_load_rear [N]'] > 900.0
    imu = msgs['/imu/data'][-1]
    assert imu.linear_acceleration.z == pytest.approx(G_STANDARD, abs=0.05)
    assert imu.header.frame_id == 'imu_link'
    plant = [st for a in msgs['/diagnostics'] for st in a.status if st.name == 'sim_node: plant']
    keys = {kv.key for kv in plant[-1].values}
    for key in ('suspension_travel_front [m]', 'suspension_travel_rear [m]',
                'normal_load_front [N]', 'normal_load_rear [N]', 'wheel_lift_front [1]',
                'wheel_lift_rear [1]'):
        assert key in keys


def test_figure8_multibody_scenario_loads(tmp_path):
    """The shipped scenario selects the multibody plant, which needs a controller.params set."""
    from moto_sim_node.logic.scenario import load_scenario, ScenarioError
    sc = load_scenario('figure8_multibody')
    assert sc.sim_parameters['model'] == 'multibody'
    assert sc.sim_parameters['params_file'] == 'nehaoua_2013'
    assert sc.controller_parameters['params_file'] == 'nehaoua_2013_eic'
    bad = tmp_path / 'bad.yaml'
    bad.write_text('plant: {model: multibody}\ncontroller: {mode: path_following}\n'
                   'reference: {type: eq68}\n')
    with pytest.raises(ScenarioError, match='controller.params'):
        load_scenario(bad)
