"""
Tool subprocesses, polling and rclpy nodes for the tests that run over real DDS.

DDS isolation comes from test/conftest.py (a ``ROS_DOMAIN_ID`` per test and localhost
discovery, inherited by subprocesses); every rclpy context here uses that domain. Every
subprocess starts with SIGINT at its default, as from a terminal, whatever the test runner
inherited (a background ``make test &`` of a script ignores SIGINT, and so would its
children): :func:`stop_group`'s SIGINT then reaches a tool even in its first instructions.
"""

import ast
from contextlib import contextmanager
import functools
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from builtin_interfaces.msg import Time
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

REPO = Path(__file__).resolve().parent.parent.parent
PYTHON = sys.executable


def domain_id():
    """Return the ROS domain of this test run (set by conftest.py)."""
    return int(os.environ.get('ROS_DOMAIN_ID', '0'))


def ros_env():
    """Return the environment for a tool subprocess (repo on the path, same domain)."""
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(
        [str(REPO)] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p])
    env['PYTHONUNBUFFERED'] = '1'
    env.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')
    return env


def sigint_default():
    """Put SIGINT back to its default in a child before it runs (a ``preexec_fn``)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@functools.lru_cache(maxsize=None)
def executable_module(name):
    """Return the module of executable ``name``, from setup.py's EXECUTABLES (the one table)."""
    tree = ast.parse((REPO / 'setup.py').read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == 'EXECUTABLES' for t in node.targets):
            return ast.literal_eval(node.value)[name]
    raise AssertionError('setup.py has no EXECUTABLES table')


def run_tool(module, *args, timeout=60):
    """Run executable ``module`` (``python -m`` its module) to completion; return the result."""
    return subprocess.run([PYTHON, '-m', executable_module(module), *map(str, args)],
                          env=ros_env(), capture_output=True, text=True, timeout=timeout,
                          cwd=REPO, preexec_fn=sigint_default)


def param_args(params):
    """Return ``['-p', 'name:=value', ...]`` of a parameter dict (bools lower case)."""
    out = []
    for k, v in params.items():
        v = ('true' if v else 'false') if isinstance(v, bool) else repr(v) \
            if isinstance(v, float) else str(v)
        out += ['-p', f'{k}:={v}']
    return out


def start_tool(module, *args, log=None, new_session=False, env=None):
    """
    Start executable ``module`` (``python -m`` its module); stdout and stderr go to ``log``.

    :param new_session: start it in a process group of its own (stop it with
        :func:`stop_group`)
    :param env: extra environment variables
    """
    out = open(log, 'w') if log else subprocess.DEVNULL
    return subprocess.Popen([PYTHON, '-m', executable_module(module), *map(str, args)],
                            env=dict(ros_env(), **(env or {})), stdout=out,
                            stderr=subprocess.STDOUT, cwd=REPO, start_new_session=new_session,
                            preexec_fn=sigint_default)


def start_node(module, params, log, ros_args=(), env=None):
    """
    Start ``python -m moto_sim_node.<module>`` in its own process group (stop: :func:`stop_group`).

    :param params: parameters, given as ``-p name:=value`` (``str(value)``)
    :param log: file for stdout and stderr
    :param ros_args: more ROS arguments, before the parameters
    :param env: extra environment variables
    """
    args = [PYTHON, '-m', f'moto_sim_node.{module}', '--ros-args', *ros_args]
    for k, v in params.items():
        args += ['-p', f'{k}:={v}']
    return subprocess.Popen(args, cwd=REPO, env=dict(ros_env(), **(env or {})),
                            stdout=log.open('w'), stderr=subprocess.STDOUT,
                            start_new_session=True, preexec_fn=sigint_default)


def stop_group(proc, timeout=10):
    """SIGINT the process group of ``proc`` (see :func:`start_tool`), then SIGKILL what is left."""
    try:
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=timeout)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        pass
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=timeout)


def wait_for(predicate, timeout, period=0.01):
    """Poll ``predicate`` until it is true or ``timeout`` [s] passes; return its last value."""
    deadline = time.monotonic() + timeout
    value = predicate()
    while not value and time.monotonic() < deadline:
        time.sleep(period)
        value = predicate()
    return value


def wait_until(pred, timeout=10.0, what='condition', period=0.002):
    """Poll ``pred`` until it is true; fail after ``timeout`` seconds."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return
        time.sleep(period)
    raise AssertionError(f'timed out waiting for {what}')


def stamp(ns):
    """Return a builtin_interfaces/Time of ``ns`` nanoseconds."""
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


class RosNode:
    """A node in its own rclpy context, spun by a background executor thread."""

    def __init__(self, name, node_class=None, **kwargs):
        """Create the context and the node; ``kwargs`` go to the node's constructor."""
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id())
        if node_class is None:
            self.node = rclpy.create_node(name, context=self.context, **kwargs)
        else:
            self.node = node_class(context=self.context, **kwargs)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while not self._stop.is_set() and self.context.ok():
            self.executor.spin_once(timeout_sec=0.02)

    def close(self):
        """Stop spinning, destroy the node and shut the context down."""
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@contextmanager
def ros_context():
    """Yield a fresh initialised context; shut it down afterwards."""
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


@contextmanager
def spinning(ctx, *nodes):
    """Spin ``nodes`` in a thread until the block ends; destroy them afterwards."""
    ex = SingleThreadedExecutor(context=ctx)
    for n in nodes:
        ex.add_node(n)
    thread = threading.Thread(target=ex.spin, daemon=True)
    thread.start()
    try:
        yield
    finally:
        ex.shutdown(timeout_sec=5.0)
        thread.join(5.0)
        for n in nodes:
            n.destroy_node()


def emulator_status(diags, name='driver_emulator: drivers'):
    """Return ``(message, {key: value})`` of the newest ``name`` status in ``diags``."""
    for msg in reversed(diags):
        for st in msg.status:
            if st.name == name:
                return st.message, {kv.key: kv.value for kv in st.values}
    return '', {}
