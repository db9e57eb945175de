"""
Command-line conventions of every executable (no ROS imports): exit codes, one-line errors.

Exit codes (README, "Exit codes"): a node that cannot start (bad parameter or ROS argument)
exits :data:`EXIT_STARTUP` (1) after one ``cannot start: ...`` line; a tool given bad input
(arguments, parameter, scenario, bag) exits :data:`EXIT_BAD_INPUT` (2) after one
``<tool>: error: ...`` line; a tool stopped by Ctrl-C exits :data:`EXIT_INTERRUPTED` (130)
after ``<tool>: interrupted``. :class:`ArgumentParser` is argparse with one-line errors.
:func:`install_interrupt_hooks` keeps a Ctrl-C during the imports, or in a C library's callback
(numba's compiler), from printing a traceback (and, in a callback, from being lost).
The rclpy side (``rclpy.init``, spin, undeclared parameters) is :mod:`moto_sim_node.runtime.start`.
"""

import _thread
import argparse
import os
import signal
import sys
import threading

__all__ = ['ArgumentParser', 'EXIT_BAD_INPUT', 'EXIT_INTERRUPTED', 'EXIT_STARTUP',
           'install_interrupt_hooks', 'split_ros_args']

#: exit code of a node that cannot start (bad parameter or ROS argument)
EXIT_STARTUP = 1
#: exit code of a tool given bad input (arguments, parameter, scenario, bag)
EXIT_BAD_INPUT = 2
#: exit code of a tool stopped by Ctrl-C (128 + SIGINT)
EXIT_INTERRUPTED = 130
#: exit code of a tool stopped by SIGTERM (128 + SIGTERM)
EXIT_TERMINATED = 143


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
