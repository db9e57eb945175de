"""
bike_operator over real DDS: the tool runs as a subprocess against a fake controller here.

The fake controller is an rclpy node in this process, under a namespace of its own (so every
call also checks that the tool's names are relative): a ``moto/arm`` SetBool server that
refuses to arm while the e-stop is latched, a ``moto/estop`` subscriber (reliable, transient
local, as the contract asks), and a ``diagnostics`` publisher whose ``controller_node:
control`` status carries the KeyValue ``state``. Each started process group is stopped in
``finally``.
"""

import os
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from helpers.ros import RosNode, run_tool, start_tool, stop_group, wait_for
import moto_sim_node.bike_operator as operator
from moto_sim_node.runtime.qos import DIAGNOSTICS_QOS, LATCHED_QOS
import pytest
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

#: the processes it starts run against the wall clock (conftest: realtime)
pytestmark = pytest.mark.realtime

#: namespaces of this run (other test runs on the machine may share the ROS domain)
NS = f'op{os.getpid()}'
NS2 = f'op{os.getpid()}_late'
TIMEOUT = 30.0


class FakeController:
    """moto/arm, moto/estop and diagnostics of a controller, in namespace ``ns``."""

    def __init__(self, ns=NS, *, service=True, estop=True, diagnostics=True):
        """Create the node and the interfaces asked for."""
        self.ros = RosNode('controller_node', namespace=ns)
        node = self.ros.node
        self.state = 'disarmed'
        self.estops = []
        self.requests = []
        if service:
            node.create_service(SetBool, 'moto/arm', self._on_arm)
        if estop:
            node.create_subscription(Bool, 'moto/estop', self._on_estop, LATCHED_QOS)
        if diagnostics:
            self._pub = node.create_publisher(DiagnosticArray, 'diagnostics', DIAGNOSTICS_QOS)
            node.create_timer(0.1, self._publish)

    def _on_arm(self, request, response):
        self.requests.append(request.data)
        if request.data and self.estops and self.estops[-1]:
            response.success, response.message = False, 'e-stop latched: release it first'
        elif request.data:
            self.state = 'armed'
            response.success, response.message = True, 'armed'
        else:
            self.state = 'disarmed'
            response.success, response.message = True, 'disarmed: stopping'
        return response

    def _on_estop(self, msg):
        self.estops.append(msg.data)
        if msg.data:
            self.state = 'stopping'

    def _publish(self):
        control = DiagnosticStatus(name='controller_node: control', level=DiagnosticStatus.OK,
                                   message=f'{self.state} on eq68',
                                   values=[KeyValue(key='rate [Hz]', value='100'),
                                           KeyValue(key='state', value=self.state)])
        plant = DiagnosticStatus(name='driver_emulator: drivers', level=DiagnosticStatus.WARN,
                                 message='on the stand')
        self._pub.publish(DiagnosticArray(status=[control, plant]))

    def close(self):
        """Destroy the node."""
        self.ros.close()


def _operator(*args, timeout=60):
    return run_tool('bike_operator', *args, timeout=timeout)


def test_help_and_bad_arguments_start_no_node(monkeypatch, capsys):
    """--help: the usage with the defaults, exit 0, no rclpy.init; bad arguments: exit 2."""
    def no_init(*_args, **_kwargs):
        raise AssertionError('rclpy.init called')
    monkeypatch.setattr(operator, 'ros_init', no_init)
    with pytest.raises(SystemExit) as exc:
        operator.main(['bike_operator', '--help'])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith('usage: bike_operator') and '(default: 5)' in out
    for command in operator.COMMANDS:
        assert command in out
    for bad in (['jump'], ['arm', '--timeout', 'soon'], ['arm', '--follow'], [],
                ['status', '--namespace', '1bike'], ['estop', '--timeout', '-1']):
        with pytest.raises(SystemExit) as exc:
            operator.main(['bike_operator', *bad])
        assert exc.value.code == 2, bad
        err = capsys.readouterr().err
        assert err.startswith('bike_operator: error: ') and err.count('\n') == 1, err
    # the same through the executable
    result = _operator('--help')
    assert result.returncode == 0 and result.stdout.startswith('usage: bike_operator')
    result = _operator('jump')
    assert result.returncode == 2 and len(result.stderr.splitlines()) == 1, result.stderr


def test_arm_disarm_and_refusal():
    """Arm and disarm answer with success and message; a refusal exits 1; __ns remapping works."""
    ctrl = FakeController()
    try:
        result = _operator('arm', '--namespace', NS)
        assert (result.returncode, result.stdout) == (0, 'arm: ok: armed\n'), result
        assert ctrl.state == 'armed'
        result = _operator('disarm', '--ros-args', '-r', f'__ns:=/{NS}')
        assert (result.returncode, result.stdout) == (0, 'disarm: ok: disarmed: stopping\n')
        ctrl.estops.append(True)                        # latched: the arm is refused
        result = _operator('arm', '--namespace', f'/{NS}')
        assert result.returncode == 1, result
        assert result.stdout == 'arm: refused: e-stop latched: release it first\n'
        assert ctrl.requests == [True, False, True]
    finally:
        ctrl.close()


def test_no_service_no_subscriber_no_diagnostics_exit_2():
    """Nothing under the namespace: each command says what it waited for and exits 2."""
    for command in ('arm', 'estop', 'status'):
        t0 = time.monotonic()
        result = _operator(command, '--timeout', '1', '--namespace', f'{NS}_nobody')
        assert result.returncode == 2, (command, result)
        assert f'/{NS}_nobody/' in result.stderr, result.stderr
        assert 'Traceback' not in result.stderr, result.stderr
        assert result.stdout == ''
        assert time.monotonic() - t0 < 20.0


def test_estop_reaches_the_controller_while_the_tool_runs_not_after():
    """
    E-stop true is delivered (exit 0), also to a controller that subscribes while it waits.

    Transient local lives with the publisher: a subscriber that joins after the tool exited
    gets nothing (while a latched sample of a publisher that still lives reaches it).
    release publishes false and says that a new arm is needed.
    """
    ctrl = FakeController(service=False, diagnostics=False)
    late = latch = None
    try:
        result = _operator('estop', '--namespace', NS)
        assert result.returncode == 0, result
        assert result.stdout == f'estop: /{NS}/moto/estop true delivered to controller_node\n'
        assert wait_for(lambda: ctrl.estops == [True], 5.0), ctrl.estops
        # a subscriber that joins after the tool exited: nothing (the publisher is gone) ...
        after = []
        late = RosNode('restarted_controller', namespace=NS)
        late.node.create_subscription(Bool, 'moto/estop', after.append, LATCHED_QOS)
        assert not wait_for(lambda: after, 3.0)
        # ... though it does take a latched sample from a publisher that still lives
        latch = RosNode('latch', namespace=f'{NS}_latch')
        pub = latch.node.create_publisher(Bool, f'/{NS}/moto/estop', LATCHED_QOS)
        pub.publish(Bool(data=True))
        assert wait_for(lambda: after, TIMEOUT)
        latch.close()
        latch = None
        result = _operator('release', '--namespace', NS)
        assert result.returncode == 0, result
        assert 'false delivered to controller_node' in result.stdout, result.stdout
        assert 'needs a new arm' in result.stdout
        assert wait_for(lambda: ctrl.estops[-1:] == [False], 5.0), ctrl.estops
    finally:
        for node in (ctrl, late, latch):
            if node is not None:
                node.close()
    # a controller that starts while the tool waits for it gets the latched sample
    proc = start_tool('bike_operator', 'estop', '--namespace', NS2, '--timeout', '20',
                      new_session=True)
    ctrl = None
    try:
        time.sleep(2.0)
        assert proc.poll() is None                  # still waiting for a subscriber
        ctrl = FakeController(NS2, service=False, diagnostics=False)
        assert proc.wait(timeout=TIMEOUT) == 0
        assert wait_for(lambda: ctrl.estops == [True], 5.0), ctrl.estops
    finally:
        stop_group(proc)
        if ctrl is not None:
            ctrl.close()


def test_estop_that_reaches_no_controller_exits_2():
    """Only a recorder-like subscriber: the tool names it and exits 2 after --timeout."""
    other = RosNode('bag_recorder', namespace=f'{NS}_rec')
    got = []
    other.node.create_subscription(Bool, 'moto/estop', got.append, LATCHED_QOS)
    try:
        result = _operator('estop', '--namespace', f'{NS}_rec', '--timeout', '3')
        assert result.returncode == 2, result
        assert 'delivered to bag_recorder, but no controller_node' in result.stderr, result
        assert wait_for(lambda: [m.data for m in got] == [True], 5.0)
    finally:
        other.close()


def test_status_prints_the_newest_status_of_each_name():
    """status: one line per name, the controller's state first; exit 0."""
    ctrl = FakeController()
    try:
        ctrl.state = 'armed'
        result = _operator('status', '--namespace', NS)
        assert result.returncode == 0, result
        assert result.stdout.splitlines() == [
            'armed OK controller_node: control: armed on eq68',
            'WARN driver_emulator: drivers: on the stand']
    finally:
        ctrl.close()


def test_status_follow_prints_each_change_until_ctrl_c(tmp_path):
    """Status --follow: each change once, as it comes; Ctrl-C exits 130 without a traceback."""
    ctrl = FakeController()
    log = tmp_path / 'follow.log'
    proc = start_tool('bike_operator', 'status', '--follow', '--ros-args', '-r',
                      f'__ns:=/{NS}', log=log, new_session=True)
    try:
        first = 'disarmed OK controller_node: control: disarmed on eq68'
        assert wait_for(lambda: first in log.read_text(), TIMEOUT), log.read_text()
        ctrl.state = 'armed'
        assert wait_for(lambda: 'armed OK controller_node: control: armed on eq68'
                        in log.read_text(), TIMEOUT), log.read_text()
        ctrl.state = 'engaged'
        assert wait_for(lambda: 'engaged OK' in log.read_text(), TIMEOUT), log.read_text()
        time.sleep(0.5)
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(timeout=TIMEOUT) == 130
    finally:
        stop_group(proc)
        ctrl.close()
    text = log.read_text()
    assert 'Traceback' not in text, text
    lines = text.splitlines()
    assert lines == [first, 'WARN driver_emulator: drivers: on the stand',
                     'armed OK controller_node: control: armed on eq68',
                     'engaged OK controller_node: control: engaged on eq68',
                     'bike_operator: interrupted'], lines
