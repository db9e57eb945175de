"""
SIGINT in this package's executables: always a KeyboardInterrupt, never half an import.

- A program started as a background job of a script (``sim_node &``, ``make test &``)
  inherits SIGINT *ignored*; Python then installs no handler, and a ``kill -INT`` (or the
  Ctrl-C a supervisor forwards) was lost until ``rclpy.init`` put rclpy's handler in place,
  and for good in the tools that keep their own (the demo, the recorder).
  :func:`install_sigint_handler` (``moto_sim_node/__init__.py`` calls it) installs
  :data:`sigint_handler` when the running program is one of the package's executables, so
  SIGINT stops it whatever it inherited.
- Python raises KeyboardInterrupt at the next instruction, wherever it is. Inside the
  initialisation of a C extension module (numpy's, while it imports ``datetime``) the
  extension turns it into an ``ImportError`` and a page of traceback. :data:`sigint_handler`
  holds a SIGINT back while an extension module initialises and raises it 50 ms later,
  again and again until the initialisation is over (at most the length of one extension's
  import). :func:`interrupt_handler` makes such a handler for another signal (the demo's
  SIGTERM).
"""

import _thread
import importlib.machinery
import os
import signal
import sys
import threading

__all__ = ['install_sigint_handler', 'interrupt_handler', 'in_extension_init', 'sigint_handler',
           'started_as_ours']

#: delay before a held-back signal is delivered again [s]
REDELIVER_S = 0.05

#: the code of the import steps that run an extension module's C initialisation
_EXTENSION_INIT = frozenset(getattr(importlib.machinery.ExtensionFileLoader, name).__code__
                            for name in ('create_module', 'exec_module'))


def in_extension_init(frame) -> bool:
    """Return True when ``frame`` runs inside the initialisation of a C extension module."""
    while frame is not None:
        if frame.f_code in _EXTENSION_INIT:
            return True
        frame = frame.f_back
    return False


def _later(signum: int) -> None:
    timer = threading.Timer(REDELIVER_S, _thread.interrupt_main, (signum,))
    timer.daemon = True
    timer.start()


def interrupt_handler(exc_type=KeyboardInterrupt):
    """
    Return a signal handler that raises ``exc_type``, held back while an extension initialises.

    :param exc_type: a KeyboardInterrupt class (its ``signum`` attribute, if any, names the
        signal it stands for)
    """
    def handler(signum, frame):
        if in_extension_init(frame):
            _later(signum)      # delivered to the handler then in place, once the C part is done
            return
        raise exc_type()
    handler.moto_interrupt = exc_type
    return handler


#: the SIGINT handler of the package's executables: KeyboardInterrupt, outside an extension's
#: initialisation
sigint_handler = interrupt_handler(KeyboardInterrupt)


def _module_of(orig_argv) -> str:
    """Return MODULE of ``python [options] -m MODULE ...``, '' for a script or ``-c``."""
    args = iter(orig_argv[1:])
    for arg in args:
        if arg.startswith('--'):
            if arg == '--check-hash-based-pycs':     # the one long option with a value
                next(args, None)
            continue
        if not arg.startswith('-') or arg == '-':   # a script, or the program on stdin
            return ''
        flags = arg[1:]
        for i, flag in enumerate(flags):
            rest = flags[i + 1:]
            if flag == 'm':
                return rest or next(args, '')
            if flag == 'c':
                return ''
            if flag in 'WX':        # an option with a value: the rest, or the next argument
                if not rest:
                    next(args, None)
                break
    return ''


def started_as_ours() -> bool:
    """
    Return True when the running program is one of this package's executables.

    Its path (``sys.argv[0]``) holds ``moto_sim_node`` (``ros2 run``, a colcon install,
    ``python moto_sim_node/...``), or it runs as ``python -m moto_sim_node.<module>``
    (while the package is imported ``sys.argv[0]`` is ``-m``; ``sys.orig_argv`` names it).
    """
    argv0 = sys.argv[0] if sys.argv else ''
    if argv0 == '-m':
        return _module_of(getattr(sys, 'orig_argv', [])).split('.')[0] == 'moto_sim_node'
    return 'moto_sim_node' in os.path.normpath(os.path.abspath(argv0)).split(os.sep)


def install_sigint_handler() -> bool:
    """
    Install :data:`sigint_handler` in one of the package's executables; return True if done.

    Only in the main thread, and only in place of Python's default, SIG_DFL or SIG_IGN: a
    handler the program installed itself is left alone, and another program importing the
    package keeps its own SIGINT disposition.
    """
    if not started_as_ours() or threading.current_thread() is not threading.main_thread():
        return False
    if signal.getsignal(signal.SIGINT) not in (signal.default_int_handler, signal.SIG_DFL,
                                               signal.SIG_IGN):
        return False
    signal.signal(signal.SIGINT, sigint_handler)
    return True
