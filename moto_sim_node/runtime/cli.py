"""
Command-line conventions of every executable (no ROS imports): exit codes, one-line errors.

Exit codes (README, "Exit codes"): a node that cannot start (bad parameter or ROS argument)
exits :data:`EXIT_STARTUP` (1) after one ``cannot start: ...`` line; a tool given bad input
(arguments, parameter, scenario, bag) exits :data:`EXIT_BAD_INPUT` (2) after one
``<tool>: error: ...`` line; a tool stopped by Ctrl-C exits :data:`EXIT_INTERRUPTED` (130)
after ``<tool>: interrupted``. :class:`ArgumentParser` is argparse with one-line errors.
:func:`install_interrupt_hooks` keeps a Ctrl-C during the imports, or in a C library's callback
(numba's compiler), from printing a traceback (and, in a callback, from being lost).
:func:`quiet_broken_pipe` ends a ``main()`` whose output is piped into a reader that closed
early (``| head``) with :data:`EXIT_BROKEN_PIPE` and nothing on stderr. :func:`node_help` is
a node's ``--help``: the usage and its parameter table (:mod:`.parameters`).
The rclpy side (``rclpy.init``, spin, undeclared parameters) is :mod:`moto_sim_node.runtime.start`.
"""

import _thread
import argparse
import functools
import os
import shutil
import signal
import sys
import textwrap
import threading

__all__ = ['ArgumentParser', 'EXIT_BAD_INPUT', 'EXIT_BROKEN_PIPE', 'EXIT_INTERRUPTED',
           'EXIT_STARTUP', 'EXIT_TERMINATED', 'install_interrupt_hooks', 'node_help',
           'parameter_help', 'parameter_line', 'quiet_broken_pipe', 'silence_stdout',
           'split_ros_args', 'wants_help']

#: exit code of a node that cannot start (bad parameter or ROS argument)
EXIT_STARTUP = 1
#: exit code of a tool given bad input (arguments, parameter, scenario, bag)
EXIT_BAD_INPUT = 2
#: exit code of a tool stopped by Ctrl-C (128 + SIGINT)
EXIT_INTERRUPTED = 130
#: exit code of a tool stopped by SIGTERM (128 + SIGTERM)
EXIT_TERMINATED = 143
#: exit code of a tool whose reader closed the pipe early (128 + SIGPIPE, as ``head``'s writer)
EXIT_BROKEN_PIPE = 141


class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line errors: ``prog: error: message (see --help)``, exit 2."""

    def error(self, message):
        """Print one line and exit with :data:`EXIT_BAD_INPUT`."""
        self.exit(EXIT_BAD_INPUT, f'{self.prog}: error: {message} (see --help)\n')


#: delay before a swallowed Ctrl-C is raised again [s]
_REDELIVER_S = 0.05


def _ours() -> bool:
    """Return True when the running program is one of this package's executables."""
    argv0 = sys.argv[0] if sys.argv else ''
    return 'moto_sim_node' in os.path.normpath(os.path.abspath(argv0)).split(os.sep)


def _excepthook(default):
    def hook(exc_type, exc, tb):
        if issubclass(exc_type, KeyboardInterrupt) and _ours():
            exe = os.path.splitext(os.path.basename(sys.argv[0]))[0]
            print(f'{exe}: interrupted while starting', file=sys.stderr)
            return
        default(exc_type, exc, tb)
    hook.moto_interrupt = True
    return hook


def _unraisablehook(default):
    def hook(unraisable):
        if (unraisable.exc_type is not None and issubclass(unraisable.exc_type, KeyboardInterrupt)
                and _ours()):
            # the callback's caller (C) cannot raise it: raise it again in the main thread
            # once the callback has returned (again, if it lands in the next callback);
            # an interrupt class names its signal in ``signum`` (SIGINT if not)
            signum = getattr(unraisable.exc_type, 'signum', signal.SIGINT)
            timer = threading.Timer(_REDELIVER_S, _thread.interrupt_main, (signum,))
            timer.daemon = True
            timer.start()
            return
        default(unraisable)
    hook.moto_interrupt = True
    return hook


def install_interrupt_hooks() -> None:
    """
    Make a Ctrl-C quiet wherever it lands in an executable (moto_sim_node/__init__.py calls it).

    - During the module imports (numpy, scipy, rclpy, numba: seconds on a loaded machine,
      before ``main()`` can catch anything) an uncaught KeyboardInterrupt ends the program
      with one ``<exe>: interrupted while starting`` line instead of a traceback.
    - A SIGINT is handled at the next Python instruction; while numba compiles (seconds, on
      an empty cache) that is often llvmlite's ctypes callback, whose caller cannot raise:
      Python prints ``Exception ignored on calling ctypes callback function ...
      KeyboardInterrupt`` and goes on as if no Ctrl-C came. Here the interrupt is raised
      again in the main thread 50 ms later, after the callback, and stops the program.

    Both act only when the running program is one of this package's executables (its path
    holds ``moto_sim_node``), not in another program that imports the package.
    """
    if not getattr(sys.excepthook, 'moto_interrupt', False):
        sys.excepthook = _excepthook(sys.excepthook)
    if not getattr(sys.unraisablehook, 'moto_interrupt', False):
        sys.unraisablehook = _unraisablehook(sys.unraisablehook)


def split_ros_args(argv):
    """
    Split a command line into the tool's own arguments and rclpy's.

    Everything from ``--ros-args`` on goes to ``rclpy.init``; the rest is parsed by the tool.
    (``rclpy.utilities.remove_ros_args`` would also eat the tool's ``FROM:=TO`` arguments,
    which rcl takes for legacy remapping rules.)

    :param argv: full command line, program name first
    :returns: ``(own, ros)``: both start with the program name
    """
    argv = list(argv) or ['']
    if '--ros-args' in argv:
        i = argv.index('--ros-args')
        return argv[:i], [argv[0]] + argv[i:]
    return argv, [argv[0]]


def silence_stdout() -> None:
    """Point stdout at /dev/null: what is still buffered or printed later goes nowhere."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):   # no real file descriptor (a test's captured stdout)
        pass


def quiet_broken_pipe(main):
    """
    Wrap an executable's ``main()``: a reader that closes the pipe early ends it quietly.

    ``tool | head -3``: once ``head`` has its lines, the next write (or the final flush)
    raises ``BrokenPipeError``; the wrapped ``main()`` then returns :data:`EXIT_BROKEN_PIPE`
    with nothing on stderr (no traceback, no ``Exception ignored`` at exit).
    """
    @functools.wraps(main)
    def wrapper(*args, **kwargs):
        try:
            code = main(*args, **kwargs)
            sys.stdout.flush()      # a closed pipe shows here for the last buffered lines
            return code
        except BrokenPipeError:
            silence_stdout()
            return EXIT_BROKEN_PIPE
    return wrapper


def wants_help(argv) -> bool:
    """Return True when the arguments before ``--ros-args`` ask for ``-h`` or ``--help``."""
    own, _ = split_ros_args(argv)
    return any(a in ('-h', '--help') for a in own[1:])


_TYPES = {bool: 'bool', int: 'integer', float: 'double', str: 'string', list: 'string_array',
          tuple: 'string_array'}


def _value(value) -> str:
    """Return a parameter value as ``-p NAME:=VALUE`` or a YAML file writes it."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(repr(str(v)) for v in value) + ']'
    return repr(value)


def _bound(value) -> str:
    return str(value) if isinstance(value, int) else f'{value:g}'


def parameter_line(row) -> str:
    """Return the head line of a parameter in a node's ``--help``: name, type, default, limits."""
    name, default, _text, rng, read_only, *choices = row
    parts = [_TYPES[type(default)], f'default {_value(default)}']
    if rng is not None:
        parts.append(f'range [{_bound(rng[0])}, {_bound(rng[1])}]')
    if choices:
        parts.append('one of: ' + ', '.join(choices[0]))
    if read_only:
        parts.append('read-only')
    return f'{name} ({"; ".join(parts)})'


def _width() -> int:
    return max(60, min(99, shutil.get_terminal_size((100, 24)).columns - 1))


def parameter_help(table) -> str:
    """
    Return the parameter list of a node's ``--help``: per row a head line and its description.

    :param table: rows ``(name, default, description, range, read_only[, choices])``
        (:mod:`moto_sim_node.runtime.parameters`)
    """
    width = _width()
    lines = []
    for row in table:
        lines.append(textwrap.fill(parameter_line(row), width, initial_indent='  ',
                                   subsequent_indent=' ' * 4, break_long_words=False))
        lines.append(textwrap.fill(row[2].replace('``', ''), width, initial_indent=' ' * 6,
                                   subsequent_indent=' ' * 6))
    return '\n'.join(lines)


#: how a node's parameters are set, in its ``--help``
SETTING_PARAMETERS = (
    'Set a parameter with --ros-args -p NAME:=VALUE (a double needs a decimal point: '
    '-p rate_hz:=50.0; a string array is [a, b]), or many at once with --ros-args '
    '--params-file FILE, a YAML file "/**: {ros__parameters: {NAME: VALUE, ...}}". '
    '-r FROM:=TO remaps a topic, -r __ns:=/bike1 moves the node into a namespace. A parameter '
    'the node does not declare, or a value of the wrong type, outside its range or not one '
    'of its choices, stops the node with one line (exit 1). Read-only parameters are fixed '
    'once the node runs. rclpy adds use_sim_time (bool, default false: follow /clock).')


def node_help(prog: str, summary: str, table) -> str:
    """
    Return a node's ``--help`` text: usage, summary, how to set parameters, every parameter.

    :param prog: the executable's name
    :param summary: what the node does (one paragraph)
    :param table: its parameter rows (:mod:`moto_sim_node.runtime.parameters`)
    """
    width = _width()
    usage = (f'usage: {prog} [-h] [--ros-args [-p NAME:=VALUE ...] [--params-file FILE] '
             '[-r FROM:=TO ...]]')
    return '\n\n'.join([
        textwrap.fill(usage, width, subsequent_indent=' ' * (len(prog) + 8)),
        textwrap.fill(' '.join(summary.replace('``', '').split()), width),
        textwrap.fill(SETTING_PARAMETERS, width),
        'parameters:\n' + parameter_help(table)]) + '\n'
