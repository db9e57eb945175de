"""
Start-up and shutdown of the ROS executables: bad input is one line, never a traceback.

- :func:`run_node` is the ``main()`` of a node (talker pattern, CONVENTIONS.md item 9):
  ``-h``/``--help`` prints the usage and the node's parameter table (the factory's
  ``PARAMETERS``, :mod:`.parameters`) and returns 0 before ``rclpy.init`` (no node, no DDS);
  otherwise ``rclpy.init``, construct, spin (in the loop the node's ``event_loop`` parameter names:
  :mod:`~.event_loop`), clean up. Bad ROS arguments (a malformed ``-p``, a missing
  ``--params-file``), a bad or undeclared parameter (:class:`StartupError`,
  ``ParameterException``) become one FATAL line ``cannot start: ...`` and exit code
  :data:`~.cli.EXIT_STARTUP` (1). Ctrl-C (SIGINT) ends the node quietly with 0,
  also when a second SIGINT arrives during the clean-up.
- :func:`ros_init` does the ``rclpy.init`` part for the tools with their own loops.
- :func:`refuse_undeclared` refuses a parameter override that names no declared parameter
  (a typo such as ``-p ratehz:=50.0`` would otherwise be ignored silently).
"""

import difflib
import inspect
import re
import sys

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException

from .cli import EXIT_STARTUP, node_help, quiet_broken_pipe, wants_help
from .event_loop import declare_event_loop, make_loop
from .parameters import EVENT_LOOP_PARAMETERS
from ..errors import StartupError

__all__ = ['print_node_help', 'rcl_message', 'refuse_undeclared', 'ros_init', 'run_node',
           'startup_message', 'undeclared_parameters']

#: override prefixes that rclpy itself consumes (QoS overrides of publishers/subscriptions)
_RCLPY_PREFIXES = ('qos_overrides.',)
_SOURCE_LOCATION = re.compile(r',? at [^,]+\.(?:c|cpp|hpp|h):\d+')


def rcl_message(exc: BaseException) -> str:
    """Return an rcl error as one line, without the C source locations rcl appends."""
    text = ' '.join(str(exc).split())
    return _SOURCE_LOCATION.sub('', text)


def _fatal(name: str, message: str) -> None:
    rclpy.logging.get_logger(name).fatal(message)


def ros_init(args=None, **kwargs) -> str:
    """
    Call ``rclpy.init``; return '' or, on bad ROS arguments, the problem in one line.

    :param args: command line (``None``: ``sys.argv``)
    :param kwargs: passed to ``rclpy.init`` (e.g. ``signal_handler_options``)
    """
    # rcl logs its own "Failed to parse global arguments" before raising: the caller's line
    # says it all, so rcl's logger is muted during the call
    rclpy.logging.set_logger_level('rcl', rclpy.logging.LoggingSeverity.FATAL)
    try:
        rclpy.init(args=args, **kwargs)
    except KeyboardInterrupt:
        raise
    except Exception as exc:   # noqa: B902 - rclpy raises RCLError (not importable) and others
        return f'bad ROS arguments: {rcl_message(exc)}'
    finally:
        rclpy.logging.set_logger_level('rcl', rclpy.logging.LoggingSeverity.UNSET)
    return ''


def undeclared_parameters(node) -> list:
    """
    Return the names of the parameter overrides (``-p``, ``--params-file``) not declared.

    rclpy keeps the overrides in ``Node._parameter_overrides`` (there is no public accessor);
    ``use_sim_time`` and ``start_type_description_service`` are declared by rclpy itself.
    """
    overrides = getattr(node, '_parameter_overrides', None) or {}
    return sorted(n for n in overrides
                  if not node.has_parameter(n) and not n.startswith(_RCLPY_PREFIXES))


def refuse_undeclared(node) -> None:
    """
    Raise :class:`StartupError` naming the first undeclared parameter override.

    Every node calls it at the end of its construction, so it first declares the
    ``event_loop`` parameter that :func:`run_node` (or the tool's ``main()``) reads
    (:func:`moto_sim_node.runtime.event_loop.declare_event_loop`).

    :raises StartupError: ``parameter 'foo': not a parameter of <node> ...``
    """
    declare_event_loop(node)
    names = undeclared_parameters(node)
    if not names:
        return
    close = difflib.get_close_matches(names[0], list(node.get_parameters_by_prefix('')), n=1)
    hint = f"; did you mean '{close[0]}'?" if close else ''
    others = f' (also undeclared: {", ".join(names[1:])})' if len(names) > 1 else ''
    raise StartupError(names[0], f'not a parameter of {node.get_name()}{hint}{others}')


def startup_message(exc: Exception) -> str:
    """Return the ``parameter '<name>': problem`` text of a start-up refusal."""
    if isinstance(exc, ParameterException) and not isinstance(exc, StartupError):
        problem, _, name = str(exc).rpartition(': ')
        if problem and name and ' ' not in name:
            return f'parameter {name!r}: {problem}'
    return str(exc)


def _summary(factory) -> str:
    """Return the first paragraph of the docstring of the factory's module."""
    doc = inspect.getdoc(inspect.getmodule(factory)) or inspect.getdoc(factory) or ''
    return doc.strip().split('\n\n')[0]


@quiet_broken_pipe
def print_node_help(factory, name: str) -> int:
    """
    Print the ``--help`` of the node ``factory`` builds; return 0 (no rclpy, no DDS).

    :param factory: the node class; its ``PARAMETERS`` table (plus ``event_loop``) is listed
    :param name: the executable's name
    """
    table = tuple(getattr(factory, 'PARAMETERS', ())) + EVENT_LOOP_PARAMETERS
    sys.stdout.write(node_help(name, _summary(factory), table))
    return 0


def run_node(factory, name: str, args=None, *, before_spin=None) -> int:
    """
    Construct the node with ``factory()`` and spin it until Ctrl-C or shutdown.

    ``-h`` or ``--help`` before ``--ros-args``: print the usage and the parameters
    (:func:`print_node_help`) and return 0, without ``rclpy.init``.

    :param factory: callable returning the node (called after ``rclpy.init``); its
        ``PARAMETERS`` attribute is the table the node declares (for ``--help``)
    :param name: the node's name (logger of the one-line refusal)
    :param args: command line for ``rclpy.init`` (``None``: ``sys.argv``)
    :param before_spin: optional callable run once the node is built (e.g. ``gc.freeze``)
    :returns: 0, or :data:`EXIT_STARTUP` after a ``cannot start: ...`` line
    """
    if wants_help(sys.argv if args is None else args):
        return print_node_help(factory, name)
    problem = ros_init(args)
    if problem:
        _fatal(name, f'cannot start: {problem}')
        return EXIT_STARTUP
    node = None
    loop = None
    code = 0
    try:
        node = factory()
        loop = make_loop(node)      # the event_loop parameter (moto_sim_node.runtime.event_loop)
        refuse_undeclared(node)
        if before_spin is not None:
            before_spin()
        loop.spin()
    except (StartupError, ParameterException) as exc:
        _fatal(name, f'cannot start: {startup_message(exc)}')
        code = getattr(exc, 'exit_code', EXIT_STARTUP)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:   # noqa: B902 - a callback racing the SIGINT shutdown (context invalid)
        if rclpy.ok():
            raise
    finally:
        try:
            if loop is not None:
                loop.shutdown()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
        except KeyboardInterrupt:   # a second Ctrl-C during the clean-up: leave at once
            pass
    return code
