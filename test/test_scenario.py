"""Scenario files: every shipped one loads; a bad one fails naming the field and the file."""

import math

from moto_sim_node.logic.scenario import list_scenarios, load_scenario, ScenarioError
import pytest

REQUIRED = {'figure8_path_following', 'agile_figure8', 'general_track_tracking',
            'eight_r25_tracking', 'circle', 'lane_change'}


def test_the_required_scenarios_ship_and_load():
    """The six scenarios of the demo issue exist and validate."""
    assert REQUIRED <= set(list_scenarios())
    for name in list_scenarios():
        sc = load_scenario(name)
        assert sc.sim_parameters['mode'] == 'lockstep'
        assert sc.controller_parameters['use_sim_time'] is True


def test_default_scenario_is_the_papers_eq68_run():
    """eq. (68) from (0, 40) at 0.1 m/s, beta2 = 100, beta1 = 0.0025, Sec. 5.4 noise."""
    sc = load_scenario('figure8_path_following')
    s, c = sc.sim_parameters, sc.controller_parameters
    assert (s['x0'], s['y0'], s['v0']) == (0.0, 40.0, 0.1)
    assert (c['beta1'], c['beta2'], c['mode']) == (0.0025, 100.0, 'path_following')
    assert s['noise_velocity'] == 0.02 and s['noise_acceleration'] == 0.005
    assert math.isclose(s['noise_roll'], math.radians(0.3))
    assert math.isclose(s['noise_yaw'], math.radians(0.6))


def test_tracking_starts_on_the_reference():
    """``start: from_reference`` puts the bike on the reference with its heading and speed."""
    sc = load_scenario('circle')
    s = sc.sim_parameters
    assert (s['x0'], s['y0']) == (40.0, 0.0)
    assert math.isclose(s['v0'], 8.0)
    # in the steady left turn: C2 slides outwards (right), so the bike points a little inwards
    # of the tangent (pi / 2): yaw0 = course + |side-slip angle|
    assert s['curvature0'] == pytest.approx(1.0 / 40.0, rel=1e-9)
    assert 0.0 < s['yaw0'] - math.pi / 2 < 0.01
    # a straight start (lane_change at t = 0) keeps the tangent and no curvature
    s = load_scenario('lane_change').sim_parameters
    assert s['curvature0'] == 0.0 and s['yaw0'] == 0.0 and s['roll0'] == 0.0


@pytest.mark.parametrize('text,words', [
    ('reference: {type: eq68}\ncolour: red\n', 'unknown field'),
    ('reference: {type: eq68}\nduration: -1\n', 'duration'),
    ('reference: {type: eq68}\ncontroller: {mode: fly}\n', 'controller.mode'),
    ('reference: {type: eq68}\ncontroller: {gains: {zeta: 1}}\n', 'controller.gains'),
    ('reference: {type: circle, radius: 40}\n', 'needs field'),
    ('reference: {type: eq68}\nplant: {params: nope}\n', 'plant.params'),
    ('reference: {type: eq68}\nstart: {x: 0, speed: 3}\n', 'start'),
    ('reference: {type: eq68}\nnoise: {roll: fast}\n', 'noise.roll'),
    ('reference: {type: eq68}\nseed: 1.5\n', 'seed'),
    ('duration: 10\n', 'reference: missing'),
    ('reference: [1, 2\n', 'YAML'),
])
def test_bad_scenario_names_the_field_and_file(tmp_path, text, words):
    """A bad scenario is refused with the file and the field in the message."""
    f = tmp_path / 'bad.yaml'
    f.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    assert str(f) in str(info.value) and words in str(info.value), str(info.value)


def test_missing_scenario_lists_the_shipped_ones():
    """An unknown name says so and lists what exists."""
    with pytest.raises(ScenarioError, match='figure8_path_following'):
        load_scenario('no_such_scenario')


@pytest.mark.parametrize('text,field', [
    ('start: {x: 1.0e+300}\n', 'start.x'),
    ('controller: {gains: {beta2: 1.0e+300}}\n', 'controller.gains.beta2'),
    ('controller: {gains: {b1: -1.0}}\n', 'controller.gains.b1'),
    ('start: {v: 150.0}\n', 'start.v'),
    ('start: {yaw: 7.0}\n', 'start.yaw'),
    ('noise: {position: 200.0}\n', 'noise.position'),
    ('noise: {velocity: 20.0}\n', "noise.velocity (as the controller's noise_velocity)"),
])
def test_numbers_no_bike_can_have_are_refused_with_the_nodes_ranges(tmp_path, text, field):
    """The ranges the nodes check (runtime.parameters) refuse the field at load time."""
    f = tmp_path / 'bad.yaml'
    f.write_text('plant: {params: table1_racing}\nreference: {type: eq68}\n' + text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    msg = str(info.value)
    assert f'{f}: {field}: ' in msg and 'the range of' in msg, msg


def test_a_start_taken_from_the_reference_is_checked_too(tmp_path):
    f = tmp_path / 'far.yaml'
    f.write_text('reference: {type: circle, radius: 2.0e+6, speed: 5.0}\n')
    with pytest.raises(ScenarioError, match=r'start\.x \(from the reference\): .*sim_node '
                                            r'parameter x0'):
        load_scenario(f)


class _DeclaringNode:
    """Stands in for an rclpy node: keeps what declare_table declares."""

    def __init__(self):
        self.descriptors = {}

    def declare_parameter(self, name, value, descriptor):
        from types import SimpleNamespace
        self.descriptors[name] = descriptor
        return SimpleNamespace(value=value)


def test_scenario_ranges_are_the_node_descriptors_ranges():
    """One source: the nodes declare their descriptors from the tables the scenario checks."""
    from moto_sim_node import controller_node, sim_node
    from moto_sim_node.runtime import parameters
    from moto_sim_node.runtime.declare import declare_table
    assert controller_node.ControllerNode.PARAMETERS is parameters.CONTROLLER_PARAMETERS
    assert sim_node.SimNode.PARAMETERS is parameters.SIM_PARAMETERS
    for table in (parameters.SIM_PARAMETERS, parameters.CONTROLLER_PARAMETERS):
        node = _DeclaringNode()
        declare_table(node, table)
        for name, default, _, rng, read_only, *_ in table:
            desc = node.descriptors[name]
            declared = list(desc.floating_point_range) + list(desc.integer_range)
            assert desc.read_only is read_only, name
            if rng is None:
                assert not declared, name
            else:
                assert (declared[0].from_value, declared[0].to_value) == rng, name


def test_the_tables_and_the_scenario_check_need_no_ros():
    """parameters, scenario and cli import with rclpy and the message packages blocked."""
    import subprocess
    import sys
    code = ('import sys\n'
            "for m in ('rclpy', 'rcl_interfaces', 'sensor_msgs', 'nav_msgs', 'std_msgs'):\n"
            '    sys.modules[m] = None\n'
            'import moto_sim_node.runtime.cli, moto_sim_node.runtime.parameters\n'
            'import moto_sim_node.logic.scenario\n'
            "moto_sim_node.logic.scenario.load_scenario('figure8_path_following')\n")
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr


def test_a_duration_past_the_end_of_an_open_reference_is_refused(tmp_path):
    """An open (not periodic) reference ends: a longer run would leave the bike untracked."""
    f = tmp_path / 'long.yaml'
    f.write_text('plant: {params: pocket_bike}\ncontroller: {mode: tracking}\n'
                 'reference: {type: double_lane_change, speed: 4.0, scale: 0.5}\n'
                 'duration: 20.0\n')
    with pytest.raises(ScenarioError, match=r'duration: 20 s runs past the end of the '
                                            r'reference at 13.85 s'):
        load_scenario(f)
    f.write_text(f.read_text().replace('duration: 20.0', 'duration: 13.5'))
    assert load_scenario(f).duration == 13.5


def test_a_reference_the_controller_would_refuse_is_refused_before_the_demo_starts(tmp_path):
    """Not C^4 (raw line-arc junctions): the scenario names the controller node's refusal."""
    f = tmp_path / 'raw.yaml'
    f.write_text('plant: {model: lagrangian, params: table1_racing}\n'
                 'controller: {mode: tracking, gains: {envelope_check: false}}\n'
                 'reference: {type: straights_arcs, speed: 8.0, transition: 0.0, closed: false,\n'
                 '            items: [{line: 50}, {arc: {radius: 60, angle: 1.0}}, {line: 300}]}\n'
                 'duration: 20.0\n')
    with pytest.raises(ScenarioError, match=r'refused by controller_node: .*not C\^4'):
        load_scenario(f)


POCKET_CIRCLE = ('controller: {mode: tracking}\nreference: {type: circle, radius: 5.0, '
                 'speed: 3.0}\nduration: 10.0\n')


def _my_bike(path, mass=52.0):
    from moto_dynamics.params import config_dir
    text = (config_dir() / 'params' / 'pocket_bike.yaml').read_text()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text.replace('m: 50.0', f'm: {mass}'))
    return path


def test_a_relative_bike_path_is_taken_from_the_scenario_file(tmp_path, monkeypatch):
    """plant.params: bikes/my.yaml is next to the scenario, wherever the demo is started."""
    bike = _my_bike(tmp_path / 'runs' / 'bikes' / 'my.yaml')
    sc_file = tmp_path / 'runs' / 'my_circle.yaml'
    sc_file.write_text('plant: {params: bikes/my.yaml}\n' + POCKET_CIRCLE)
    elsewhere = tmp_path / 'elsewhere'
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    (elsewhere / 'bikes').mkdir()       # a same-named file under the working directory is
    _my_bike(elsewhere / 'bikes' / 'my.yaml', mass=500.0)   # not the one the scenario means
    sc = load_scenario(sc_file)
    assert sc.sim_parameters['params_file'] == str(bike)
    assert sc.controller_parameters['params_file'] == str(bike)
    assert sc.plant_params == str(bike)
    # the nodes get an absolute path: it loads from any working directory
    from moto_dynamics.params import load_params
    monkeypatch.chdir(tmp_path)
    assert load_params(sc.sim_parameters['params_file']).m == 52.0


def test_home_paths_in_a_scenario_and_of_the_scenario(tmp_path, monkeypatch):
    """``~`` is expanded in plant.params, controller.params and the scenario's own path."""
    monkeypatch.setenv('HOME', str(tmp_path))
    bike = _my_bike(tmp_path / 'bikes' / 'my.yaml')
    ctl = _my_bike(tmp_path / 'bikes' / 'model.yaml', mass=51.0)
    (tmp_path / 'sc.yaml').write_text('plant: {params: ~/bikes/my.yaml}\n'
                                      'controller: {mode: tracking, params: ~/bikes/model.yaml}\n'
                                      + POCKET_CIRCLE.replace('controller: {mode: tracking}\n',
                                                              ''))
    sc = load_scenario('~/sc.yaml')
    assert sc.path == tmp_path / 'sc.yaml'
    assert sc.sim_parameters['params_file'] == str(bike)
    assert sc.controller_parameters['params_file'] == str(ctl)
    assert sc.controller_parameters['reference_file'] == str(tmp_path / 'sc.yaml')
    # shipped names stay names
    assert load_scenario('pocket_circle').sim_parameters['params_file'] == 'pocket_bike'


def test_a_missing_bike_file_names_the_path_tried_from_the_scenario(tmp_path):
    """The error names the scenario field and the resolved path, on one line."""
    f = tmp_path / 'sc.yaml'
    f.write_text('plant: {params: ../nope/bike.yaml}\n' + POCKET_CIRCLE)
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    msg = str(info.value)
    assert '\n' not in msg and f'{f}: plant.params: ' in msg
    assert str((tmp_path / '..' / 'nope' / 'bike.yaml')) in msg and 'not found' in msg
