"""
bike_operator: arm, disarm, stop and watch a controller without the ``ros2`` CLI.

A pip install of this package has no ``ros2`` command; this tool is the operator's side of the
controller's safety inputs (``moto/arm``, ``moto/estop``) and its ``diagnostics``::

    bike_operator arm                  # moto/arm true: the controller may drive
    bike_operator disarm               # moto/arm false: the safe stop
    bike_operator estop                # moto/estop true: stop now (it latches)
    bike_operator release              # moto/estop false; then a new arm is needed
    bike_operator status               # the newest status of each diagnostics name
    bike_operator status --follow      # every change, until Ctrl-C
    bike_operator arm --namespace bike1          # a bike under /bike1
    bike_operator arm --ros-args -r __ns:=/bike1  # the same, with a ROS remapping

(``python -m moto_sim_node.bike_operator ...`` is the same.) Every name is relative, so
``--namespace`` or ``--ros-args -r __ns:=`` addresses a bike under a namespace; with both,
the ROS remapping wins.

- ``arm`` / ``disarm`` call the service ``moto/arm`` (std_srvs/SetBool, ``true`` arms). The
  tool waits up to ``--timeout`` for the service and as long again for its answer, and prints
  one line ``arm: ok: <message>`` or ``arm: refused: <message>``. Exit 0 when the answer says
  success, 1 when it refuses, 2 when no service answered.
- ``estop`` / ``release`` publish ``true`` / ``false`` on ``moto/estop`` (std_msgs/Bool,
  reliable, transient local, depth 1), wait up to ``--timeout`` until a subscriber has
  matched the publisher, and then until ``controller_node`` is among the subscribers and
  each subscriber on the graph has matched (a recorder may match first), stay
  :data:`LINGER` s more (subscribers discovered meanwhile get the sample too), and wait
  until each has acknowledged it. The line printed names the nodes it reached. Exit 0 when
  ``controller_node`` was among them, 2 when no subscriber matched, none acknowledged it, or
  none was ``controller_node``. The sample is latched only
  while this tool runs: a controller that starts after it has exited does not hear it
  (transient local lives with the publisher). The stop latches in the controller instead:
  until ``release`` and a new ``arm``; and a controller started later starts disarmed anyway
  (``auto_arm`` false on the bike).
- ``status`` subscribes ``diagnostics`` (diagnostic_msgs/DiagnosticArray, reliable
  KEEP_LAST 100, the publishers' QoS in this package) and prints one line per status:
  ``LEVEL name: message``; a status with a ``state`` value (the controller's
  ``controller_node: control``: disarmed, armed, engaged, degraded, stopping or fallen)
  shows it first: ``armed OK controller_node: control: ...``. Without ``--follow`` it listens
  for ``--timeout`` seconds, prints the newest status of each name (sorted by name) and exits
  0, or 2 when it saw none. With ``--follow`` it prints each status whose level, message or
  state changed, as it arrives, until Ctrl-C.

Bad arguments: one line, exit 2; ``--help`` prints the usage and starts nothing. Ctrl-C: one
line ``bike_operator: interrupted``, exit 130 (no traceback).
"""

import os
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import InvalidNamespaceException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.validate_namespace import validate_namespace
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

from .msgs.contract import TOPIC_DIAGNOSTICS, TOPIC_ESTOP
from .runtime.cli import (ArgumentParser, EXIT_BAD_INPUT, EXIT_INTERRUPTED, quiet_broken_pipe,
                          split_ros_args)
from .runtime.qos import DIAGNOSTICS_QOS, LATCHED_QOS
from .runtime.start import ros_init

__all__ = ['COMMANDS', 'format_status', 'LINGER', 'main', 'PROG']

PROG = 'bike_operator'
#: the service that arms (true) and disarms (false) the controller
SERVICE_ARM = 'moto/arm'
#: the e-stop topic (true: stop now; false: release)
#: the controller's node name: estop / release wait until it subscribes
CONTROLLER_NODE = 'controller_node'
#: the e-stop's QoS: reliable, transient local, depth 1 (a late-joining controller gets it)
ESTOP_QOS = LATCHED_QOS
#: time the e-stop publisher stays after the controller matched, so that subscribers still
#: being discovered (a second controller process, a recorder) get the sample too [s]
LINGER = 1.0
#: default of ``--timeout`` [s]
DEFAULT_TIMEOUT = 5.0
COMMANDS = ('arm', 'disarm', 'estop', 'release', 'status')
#: exit code of a refused arm / disarm
EXIT_REFUSED = 1
#: exit code when nothing answered (no service, no subscriber, no diagnostics)
EXIT_NO_ANSWER = 2
_LEVELS = {ord(DiagnosticStatus.OK): 'OK', ord(DiagnosticStatus.WARN): 'WARN',
           ord(DiagnosticStatus.ERROR): 'ERROR', ord(DiagnosticStatus.STALE): 'STALE'}
_SPIN = 0.05        # executor wait [s]


def _level(level) -> str:
    value = level[0] if isinstance(level, (bytes, bytearray)) else int(level)
    return _LEVELS.get(value, f'LEVEL{value}')


def format_status(status: DiagnosticStatus) -> str:
    """
    Return a status as one line: ``[state ]LEVEL name: message``.

    :param status: a diagnostics status; its ``state`` value, if any, comes first
    """
    values = {kv.key: kv.value for kv in status.values}
    line = f'{_level(status.level)} {status.name}: {status.message}'
    return f"{values['state']} {line}" if 'state' in values else line


def _parse(argv):
    parser = ArgumentParser(
        prog=PROG, description='Arm, disarm, stop and watch a moto_sim_node controller '
        '(the moto/arm service, the moto/estop topic, diagnostics).',
        epilog='ROS arguments go after --ros-args, e.g. --ros-args -r __ns:=/bike1. Exit '
        'codes: 0 done; 1 arm/disarm refused; 2 bad arguments or nothing answered; 130 '
        'Ctrl-C.')
    parser.add_argument('command', choices=COMMANDS,
                        help='arm / disarm: call moto/arm; estop / release: publish '
                             'moto/estop true / false; status: print the diagnostics')
    parser.add_argument('--timeout', type=float, default=DEFAULT_TIMEOUT, metavar='S',
                        help='wait this long for the service, the subscriber or the '
                             'diagnostics [s] (default: %(default)g)')
    parser.add_argument('--namespace', default='', metavar='NS',
                        help="the bike's namespace, e.g. bike1 (default: the root, or "
                             'the __ns of --ros-args)')
    parser.add_argument('--follow', action='store_true',
                        help='status: print every change until Ctrl-C (default: the newest '
                             'status of each name within --timeout, then exit)')
    opts = parser.parse_args(argv)
    if not opts.timeout > 0.0:
        parser.error(f'--timeout must be > 0, got {opts.timeout:g}')
    if opts.follow and opts.command != 'status':
        parser.error('--follow goes with status only')
    given = opts.namespace
    opts.namespace = '/' + given.strip('/') if given.strip('/') else ''
    if opts.namespace:
        try:
            validate_namespace(opts.namespace)
        except InvalidNamespaceException as exc:
            reason = str(exc).splitlines()[0].removeprefix('Invalid namespace: ').rstrip(':')
            parser.error(f'--namespace {given!r}: {reason}')
    return opts


def _fail(message: str) -> int:
    print(f'{PROG}: {message}', file=sys.stderr, flush=True)
    return EXIT_NO_ANSWER


def _arm(node: Node, executor, opts) -> int:
    client = node.create_client(SetBool, SERVICE_ARM)
    name = node.resolve_service_name(SERVICE_ARM)
    if not client.wait_for_service(timeout_sec=opts.timeout):
        return _fail(f'{opts.command}: no {name} service within {opts.timeout:g} s (is '
                     'controller_node running, in this namespace and ROS domain?)')
    future = client.call_async(SetBool.Request(data=opts.command == 'arm'))
    executor.spin_until_future_complete(future, timeout_sec=opts.timeout)
    if not future.done() or future.result() is None:
        return _fail(f'{opts.command}: {name} did not answer within {opts.timeout:g} s')
    answer = future.result()
    verdict = 'ok' if answer.success else 'refused'
    print(f'{opts.command}: {verdict}: {answer.message}', flush=True)
    return 0 if answer.success else EXIT_REFUSED


def _estop(node: Node, executor, opts) -> int:
    pub = node.create_publisher(Bool, TOPIC_ESTOP, ESTOP_QOS)
    topic = node.resolve_topic_name(TOPIC_ESTOP)
    value = opts.command == 'estop'
    pub.publish(Bool(data=value))       # transient local: a subscriber that matches later gets it
    deadline = time.monotonic() + opts.timeout
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=_SPIN)
    if pub.get_subscription_count() == 0:
        return _fail(f'{opts.command}: no subscriber of {topic} within {opts.timeout:g} s: '
                     'nobody heard it (is controller_node running, in this namespace and ROS '
                     'domain?)')

    # discovery trickles in, the graph's names after the matching: wait until the controller
    # is among the subscribers and each subscriber the graph knows has matched
    def settled():
        infos = node.get_subscriptions_info_by_topic(topic)
        return (any(i.node_name == CONTROLLER_NODE for i in infos)
                and pub.get_subscription_count() >= len(infos))

    while not settled() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=_SPIN)
    end = time.monotonic() + LINGER     # subscribers that match meanwhile get it too
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=_SPIN)
    acked = pub.wait_for_all_acked(Duration(seconds=max(deadline - time.monotonic(), 1.0)))
    readers = sorted({i.node_name for i in node.get_subscriptions_info_by_topic(topic)})
    sent = f'{opts.command}: {topic} {str(value).lower()}'
    if not acked:
        return _fail(f"{sent} not acknowledged by {', '.join(readers)} within "
                     f'{opts.timeout:g} s')
    if CONTROLLER_NODE not in readers:
        return _fail(f"{sent} delivered to {', '.join(readers) or 'a subscriber'}, but no "
                     f'{CONTROLLER_NODE} among them within {opts.timeout:g} s')
    after = '; the controller needs a new arm (bike_operator arm)' if not value else ''
    print(f"{sent} delivered to {', '.join(readers)}{after}", flush=True)
    return 0


def _status(node: Node, executor, opts) -> int:
    newest = {}         # name -> status
    shown = {}          # name -> the line last printed (follow)

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for st in msg.status:
            newest[st.name] = st
            if opts.follow:
                line = format_status(st)
                if shown.get(st.name) != line:
                    shown[st.name] = line
                    print(line, flush=True)

    node.create_subscription(DiagnosticArray, TOPIC_DIAGNOSTICS, on_diagnostics,
                             DIAGNOSTICS_QOS)
    if opts.follow:
        while True:
            executor.spin_once(timeout_sec=_SPIN)
    deadline = time.monotonic() + opts.timeout
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=_SPIN)
    if not newest:
        return _fail(f'status: no diagnostics on {node.resolve_topic_name(TOPIC_DIAGNOSTICS)} '
                     f'within {opts.timeout:g} s')
    for name in sorted(newest):
        print(format_status(newest[name]), flush=True)
    return 0


@quiet_broken_pipe
def main(args=None) -> int:
    """Run one operator command; return its exit code (see the module docstring)."""
    own, ros_args = split_ros_args(sys.argv if args is None else args)
    opts = _parse(own[1:])
    problem = ros_init(ros_args)
    if problem:
        print(f'{PROG}: error: {problem}', file=sys.stderr)
        return EXIT_BAD_INPUT
    node = None
    executor = None
    code = 0
    try:
        node = Node(f'{PROG}_{os.getpid()}', namespace=opts.namespace or None,
                    start_parameter_services=False)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        run = {'arm': _arm, 'disarm': _arm, 'estop': _estop, 'release': _estop,
               'status': _status}[opts.command]
        code = run(node, executor, opts)
    except (KeyboardInterrupt, ExternalShutdownException):
        print(f'{PROG}: interrupted', file=sys.stderr, flush=True)
        code = EXIT_INTERRUPTED
    finally:
        try:
            if executor is not None:
                executor.shutdown()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
        except KeyboardInterrupt:   # a second Ctrl-C during the clean-up: leave at once
            code = EXIT_INTERRUPTED
    return code


if __name__ == '__main__':
    sys.exit(main())
