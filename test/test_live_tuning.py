"""
Live tuning of a running controller_node through its parameter services (``ros2 param set``).

One real ``controller_node`` process (default parameters, wall clock, no plant: its timer still
runs, which is where a set is applied) and an rclpy ``AsyncParameterClient`` in the test:

- a gain in ``CONTROLLER_LIVE_PARAMETERS`` is accepted, reads back, and is applied between
  steps (the ``live_sets`` count of ``/diagnostics`` goes up);
- a set that start-up would refuse is refused for the same reason, naming the parameter
  (a non-Hurwitz ``b1``, an unstable ``beta``, ``v_lat_hi`` below ``v_lat_lo``, the
  low-speed boost's ``v_int_hi`` below its ``v_int_lo``), and leaves
  the old value; a value outside the descriptor's range is refused by rclpy;
- the other parameters are read-only: their descriptor says so and a set is refused.
"""

from diagnostic_msgs.msg import DiagnosticArray
from helpers.ros import RosNode, start_tool, stop_group, wait_for
from moto_sim_node.runtime.parameters import CONTROLLER_LIVE_PARAMETERS, CONTROLLER_PARAMETERS
import pytest
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

#: the module's fixtures start the ROS processes its tests talk to
pytestmark = pytest.mark.ros_domain('module')

TIMEOUT = 45.0


@pytest.fixture(scope='module')
def controller(tmp_path_factory):
    """Start controller_node in its own process group; kill the group afterwards."""
    log = tmp_path_factory.mktemp('live') / 'controller.log'
    proc = start_tool('controller_node', '--ros-args', '-p', 'diagnostics_period:=0.2',
                      log=log, new_session=True)
    client = RosNode('live_tuning_client')
    diags = []
    client.node.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 10)
    params = AsyncParameterClient(client.node, 'controller_node')
    try:
        assert params.wait_for_services(timeout_sec=TIMEOUT), log.read_text()
        yield params, diags, proc
    finally:
        client.close()
        stop_group(proc)


def _result(future):
    assert wait_for(future.done, TIMEOUT), 'no answer from the parameter service'
    return future.result()


def _set(params, name, value):
    res = _result(params.set_parameters([Parameter(name, value=value)]))
    return res.results[0]


def _get(params, name):
    return _result(params.get_parameters([name])).values[0].double_value


def _live_sets(diags):
    for msg in reversed(diags):
        for st in msg.status:
            if st.name == 'controller_node: control':
                return int({kv.key: kv.value for kv in st.values}.get('live_sets', -1))
    return -1


def test_a_live_gain_is_accepted_and_applied(controller):
    """b3 and a noise level change while the node runs; applied at its next tick."""
    params, diags, proc = controller
    before = max(_live_sets(diags), 0)
    r = _set(params, 'b3', 4.5)
    assert r.successful, r.reason
    assert _get(params, 'b3') == 4.5
    assert _set(params, 'noise_roll', 0.01).successful
    assert wait_for(lambda: _live_sets(diags) >= before + 2, TIMEOUT), _live_sets(diags)
    assert proc.poll() is None


@pytest.mark.parametrize('name, value, words', [
    ('b1', 9000.0, ['b1', 'Hurwitz']),          # b1 > b2 b3 with the preset's b2, b3
    ('beta', 900.0, ['beta', 'unstable']),      # explicit Euler of (61) at 100 Hz
    ('v_lat_hi', 0.01, ['v_lat_hi', 'must exceed']),
    ('v_int_hi', 0.01, ['v_int_lo < v_int_hi']),   # below the preset's v_int_lo (1.7 v*)
    ('v_filter_hi', 0.01, ['v_filter_lo < v_filter_hi']),   # below the preset's 3 v*
])
def test_a_set_start_up_would_refuse_is_refused_naming_why(controller, name, value, words):
    """The same validation as at start-up; the old value stays."""
    params, _diags, proc = controller
    old = _get(params, name)
    r = _set(params, name, value)
    assert not r.successful
    for w in words:
        assert w in r.reason, r.reason
    assert _get(params, name) == old
    assert proc.poll() is None


def test_out_of_range_is_refused_by_the_descriptor(controller):
    """The FloatingPointRange of the descriptor before the callback."""
    params, _diags, _proc = controller
    r = _set(params, 'b2', 1e9)
    assert not r.successful and r.reason


def test_the_others_are_read_only_and_say_so(controller):
    """mode, reference, sync, rate_hz, params_file ...: read_only descriptors, sets refused."""
    params, _diags, _proc = controller
    names = [row[0] for row in CONTROLLER_PARAMETERS]
    descs = _result(params.describe_parameters(names)).descriptors
    for d in descs:
        live = d.name in CONTROLLER_LIVE_PARAMETERS
        assert d.read_only is (not live), d.name
        assert ('read-only' in d.description) is (not live), d.description
    for name, value in (('mode', 'tracking'), ('sync', 'latest'), ('rate_hz', 50.0),
                        ('reference', 'eq69'), ('length_scale', 1.0)):
        r = _set(params, name, value)
        assert not r.successful and 'read-only' in r.reason.lower(), (name, r.reason)
