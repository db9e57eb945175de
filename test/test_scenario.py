"""Scenario files: every shipped one loads; a bad one fails naming the field and the file."""

import math

from moto_sim_node.scenario import list_scenarios, load_scenario, ScenarioError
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
