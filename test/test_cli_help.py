"""
Every executable's ``--help`` (usage, a node's parameters with defaults), and ``| head -1``.

``--help`` exits 0 without starting a node; a reader that closes the pipe early ends a
program quietly.

"No node" is checked through rcl's logging: ``rclpy.init`` opens a log file in
``ROS_LOG_DIR``, so a ``--help`` that never called it leaves that directory absent; and no
ROS log line (``[INFO] [...]``) is printed.
"""

import ast
import fcntl
import os
from pathlib import Path
import re
import subprocess
import sys
import time
from types import SimpleNamespace

from helpers.ros import REPO, ros_env
from moto_sim_node.runtime import parameters as P
import pytest

pytestmark = pytest.mark.timeout(300)

HELP_TIMEOUT = 60.0     # [s] the imports alone take 1-2 s, more on a loaded machine
_ROS_LOG_LINE = re.compile(r'^\[(DEBUG|INFO|WARN|ERROR|FATAL)\] \[\d+\.\d+\]', re.M)


def _executables():
    tree = ast.parse((REPO / 'setup.py').read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == 'EXECUTABLES' for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError('setup.py has no EXECUTABLES table')


EXECUTABLES = _executables()
#: how each program is started: ``python -m`` its module, or a tools/ script
PROGRAMS = {name: ['-m', module] for name, module in EXECUTABLES.items()}
PROGRAMS.update({'rehearsal': ['-m', 'moto_sim_node.rehearsal'],
                 'envelope': ['-m', 'moto_control.envelope']})
PROGRAMS.update({f'tools/{p.name}': [str(p)] for p in sorted((REPO / 'tools').glob('*.py'))})
#: the nodes and the table their --help lists (every node also has event_loop)
NODE_TABLES = {'sim_node': P.SIM_PARAMETERS, 'controller_node': P.CONTROLLER_PARAMETERS,
               'driver_emulator': P.DRIVER_EMULATOR_PARAMETERS,
               'ros2_control_bridge': P.BRIDGE_PARAMETERS,
               'lean_steer_node': P.LEAN_STEER_PARAMETERS,
               'bag_recorder': P.RECORDER_PARAMETERS, 'bag_player': P.PLAYER_PARAMETERS}
_TYPES = {bool: 'bool', int: 'integer', float: 'double', str: 'string', list: 'string_array'}


def _env(tmp_path):
    env = ros_env()
    env['ROS_LOG_DIR'] = str(tmp_path / 'ros_log')
    env['COLUMNS'] = '100'
    return env


def _run(tmp_path, name, *args):
    started = time.monotonic()
    proc = subprocess.run([sys.executable, *PROGRAMS[name], *args], cwd=tmp_path,
                          env=_env(tmp_path), capture_output=True, text=True,
                          timeout=HELP_TIMEOUT)
    return proc, time.monotonic() - started


@pytest.fixture(scope='module')
def helps(tmp_path_factory):
    """
    Return ``help(name, flag)``: the run of ``name flag``, made once per module.

    Each run has a directory of its own (``.dir``: its ``ros_log`` must stay absent), and the
    usage test and the parameter-listing test read the same ``--help`` run.
    """
    made = {}

    def help_(name, flag):
        if (name, flag) not in made:
            where = tmp_path_factory.mktemp('help')
            proc, took = _run(where, name, flag)
            made[name, flag] = SimpleNamespace(proc=proc, took=took, dir=where)
        return made[name, flag]
    return help_


def _shown(value) -> str:
    """Return a default as the help should show it (as -p NAME:=VALUE or YAML writes it)."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list):
        return '[' + ', '.join(repr(v) for v in value) + ']'
    return repr(value)


def test_every_program_is_covered():
    """The nodes of EXECUTABLES are those whose table the help must list; tools are found."""
    assert set(NODE_TABLES) <= set(EXECUTABLES)
    assert any(name.startswith('tools/') for name in PROGRAMS)


@pytest.mark.parametrize('name', sorted(PROGRAMS))
def test_help_prints_the_usage_and_starts_no_node(helps, name):
    """--help: exit 0, a usage, no ROS log line, rclpy never initialised; nodes: -h too."""
    flags = ('--help', '-h') if name in NODE_TABLES else ('--help',)
    for flag in flags:
        run = helps(name, flag)
        proc = run.proc
        out = proc.stdout + proc.stderr
        assert proc.returncode == 0, (flag, out)
        assert 'usage' in proc.stdout.lower(), out
        assert 'Traceback' not in out, out
        assert not _ROS_LOG_LINE.search(out), out
        assert not (run.dir / 'ros_log').exists(), f'{name} {flag} called rclpy.init'
        print(f'{name} {flag}: {run.took:.1f} s')


@pytest.mark.parametrize('name', sorted(NODE_TABLES))
def test_node_help_lists_every_parameter_with_type_default_and_range(helps, name):
    """A node's --help: each parameter of its table (and event_loop), type, default, range."""
    proc = helps(name, '--help').proc
    assert proc.returncode == 0, proc.stdout + proc.stderr
    text = ' '.join(proc.stdout.split())    # wrapped lines joined
    assert '--ros-args -p NAME:=VALUE' in text and '--params-file FILE' in text
    for row in NODE_TABLES[name] + P.EVENT_LOOP_PARAMETERS:
        pname, default, description, rng, read_only = row[:5]
        head = f'{pname} ({_TYPES[type(default)]}; default {_shown(default)}'
        assert head in text, (name, head)
        start = text.index(head)
        seg = text[start:text.index(')', start + len(head)) + 1]    # the head line
        if rng is not None:
            lo, hi = (str(v) if isinstance(v, int) else f'{v:g}' for v in rng)
            assert f'; range [{lo}, {hi}]' in seg, (name, pname, seg)
        if len(row) > 5:
            assert f"; one of: {', '.join(row[5])}" in seg, (name, pname, seg)
        assert seg.endswith('; read-only)') is read_only, (name, pname, seg)
        assert ' '.join(description.split()) in text, (name, pname)


def test_the_product_bike_is_the_default():
    """sim_node (lagrangian), controller_node and driver_emulator default to the pocket bike."""
    from moto_sim_node import sim_node
    defaults = {t: {row[0]: row[1] for row in table} for t, table in NODE_TABLES.items()}
    assert sim_node.DEFAULT_PARAMS == {'lagrangian': 'pocket_bike', 'multibody': 'nehaoua_2013'}
    assert defaults['sim_node']['params_file'] == ''        # '' is the model's default
    assert defaults['controller_node']['params_file'] == 'pocket_bike'
    assert defaults['driver_emulator']['params_file'] == 'pocket_bike'
    # make demo runs a pocket-bike scenario; a scenario naming no set gets the pocket bike too
    from moto_sim_node.demo import DEFAULT_SCENARIO
    from moto_sim_node.logic.scenario import load_scenario
    assert load_scenario(DEFAULT_SCENARIO).sim_parameters['params_file'] == 'pocket_bike'
    assert load_scenario(DEFAULT_SCENARIO).controller_parameters['params_file'] == 'pocket_bike'


def test_recorder_chunk_range_is_the_writers():
    """bag_recorder's chunk_size range is what the bag writer accepts."""
    from moto_sim_node.bag.writer import MIN_CHUNK, ROSBAGS_MAX_CHUNK
    assert P.RECORDER_CHUNK_RANGE == (MIN_CHUNK, ROSBAGS_MAX_CHUNK)


#: programs that print more than a pipe holds (its size set to one page below), and how
#: (envelope: about 5.2 kB, each table takes a second of dlc_speed_limit)
PIPED = {'envelope': ['pocket_bike', 'table1_racing'] * 2,
         'controller_node': ['--help'], 'sim_node': ['--help'], 'driver_emulator': ['--help']}


@pytest.mark.parametrize('name', sorted(PIPED))
def test_a_reader_that_closes_early_ends_the_program_quietly(tmp_path, name):
    """`program | head -1`: one line read, the pipe closed; exit 141, nothing on stderr."""
    read_fd, write_fd = os.pipe()
    fcntl.fcntl(write_fd, 1031, 4096)       # F_SETPIPE_SZ: one page, less than the output
    env = _env(tmp_path)
    # buffered, as in a shell: unbuffered (-u) a partial write to a closed pipe is dropped
    # silently, no error to handle
    env.pop('PYTHONUNBUFFERED', None)
    try:
        proc = subprocess.Popen([sys.executable, *PROGRAMS[name], *PIPED[name]], cwd=tmp_path,
                                env=env, stdout=write_fd, stderr=subprocess.PIPE,
                                text=True, start_new_session=True)
    finally:
        os.close(write_fd)
    line = b''
    try:
        while not line.endswith(b'\n'):
            chunk = os.read(read_fd, 1)     # unbuffered: exactly one line leaves the pipe
            assert chunk, 'the program printed no line'
            line += chunk
    finally:
        os.close(read_fd)
    try:
        _, err = proc.communicate(timeout=HELP_TIMEOUT)
    finally:
        try:
            os.killpg(proc.pid, 9)
        except ProcessLookupError:
            pass
    assert line.strip()
    for word in ('Traceback', 'BrokenPipe', 'Exception ignored'):
        assert word not in err, err
    assert err.strip() == '', err
    assert proc.returncode == 141, (proc.returncode, err)


def test_node_help_with_ros_args_after_it_still_starts_nothing(tmp_path):
    """`sim_node --help --ros-args -p mode:=lockstep`: the help, not a node."""
    proc, _ = _run(tmp_path, 'sim_node', '--help', '--ros-args', '-p', 'mode:=lockstep')
    assert proc.returncode == 0 and 'usage: sim_node' in proc.stdout
    assert not Path(tmp_path / 'ros_log').exists()
