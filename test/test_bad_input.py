"""
Bad input and Ctrl-C, as a user meets them: one line and a non-zero exit, no traceback.

Every executable is started as a subprocess (``python -m moto_sim_node.<module>``) on this
test run's DDS domain (test/conftest.py). Nodes that cannot start exit 1 after one
``cannot start: ...`` line; tools given bad input exit 2 after one ``<tool>: error: ...``
line; ``demo`` stopped by Ctrl-C exits 130 after ``demo: interrupted``. Processes started
with ``start_new_session`` are killed as a group at the end. Each child starts with SIGINT at its
default, as from a terminal, whatever the test runner inherited (a background ``make test &``
ignores SIGINT, and so would its children); a Ctrl-C is sent on a condition seen in the
process (a library it has loaded, a line it has printed), never after a fixed delay.
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from helpers.ros import executable_module, REPO, ros_env, sigint_default
import pytest

pytestmark = pytest.mark.timeout(240)

# (module, arguments, exit code, words the one line must hold)
CASES = {
    'sim_rate_hz': ('sim_node', ['--ros-args', '-p', 'rate_hz:=-5.0'], 1,
                    ["cannot start: parameter 'rate_hz'", 'out of range']),
    'sim_mode': ('sim_node', ['--ros-args', '-p', 'mode:=foo'], 1,
                 ["cannot start: parameter 'mode'", "'foo'"]),
    'sim_undeclared': ('sim_node', ['--ros-args', '-p', 'ratehz:=50.0'], 1,
                       ["cannot start: parameter 'ratehz'", 'not a parameter of sim_node',
                        "did you mean 'rate_hz'"]),
    'sim_bad_ros_args': ('sim_node', ['--ros-args', '-p', 'rate_hz'], 1,
                         ['cannot start: bad ROS arguments', "'-p rate_hz'"]),
    'sim_no_params_file': ('sim_node', ['--ros-args', '--params-file', '/no/such.yaml'], 1,
                           ['cannot start: bad ROS arguments', '/no/such.yaml']),
    'controller_undeclared': ('controller_node', ['--ros-args', '-p', 'foo:=1'], 1,
                              ["cannot start: parameter 'foo'",
                               'not a parameter of controller_node']),
    'lean_steer_range': ('lean_steer_node', ['--ros-args', '-p', 'speed:=-1.0'], 1,
                         ["cannot start: parameter 'speed'", 'out of range']),
    'lean_steer_type': ('lean_steer_node', ['--ros-args', '-p', 'k_phi:=5'], 1,
                        ["cannot start: parameter 'k_phi'", 'DOUBLE']),
    'bridge_interface': ('ros2_control_bridge', ['--ros-args', '-p',
                                                 'steering_interface:=effort'], 1,
                         ["cannot start: parameter 'steering_interface'", "'effort'"]),
    'bridge_range': ('ros2_control_bridge', ['--ros-args', '-p', 'steer_limit:=9.0'], 1,
                     ["cannot start: parameter 'steer_limit'"]),
    'emulator_rate': ('driver_emulator', ['--ros-args', '-p', 'imu_rate:=300.0'], 1,
                      ["cannot start: parameter 'imu_rate'", 'whole number']),
    'emulator_undeclared': ('driver_emulator', ['--ros-args', '-p', 'imu_rat:=200.0'], 1,
                            ["cannot start: parameter 'imu_rat'",
                             "did you mean 'imu_rate'"]),
    'recorder_undeclared': ('bag_recorder', ['-o', '{tmp}/rec', '--ros-args', '-p',
                                             'chunksize:=4096'], 2,
                            ["bag_recorder: error: parameter 'chunksize'",
                             "did you mean 'chunk_size'"]),
    'recorder_bad_ros_args': ('bag_recorder', ['-o', '{tmp}/rec2', '--ros-args', '-p'], 2,
                              ['bag_recorder: error: bad ROS arguments']),
    'recorder_bad_option': ('bag_recorder', ['--chunk-size', 'big'], 2,
                            ['bag_recorder: error:', '--chunk-size']),
    'player_undeclared': ('bag_player', ['{tmp}/nobag', '--ros-args', '-p', 'foo:=1'], 2,
                          ["bag_player: error: parameter 'foo'"]),
    'player_bad_option': ('bag_player', ['--rate', 'fast'], 2,
                          ['bag_player: error:', '--rate']),
    'report_no_bag': ('bag_report', [], 2, ['bag_report: error:', 'bag']),
    'report_bad_option': ('bag_report', ['{tmp}/nobag', '--wall-time', 'long'], 2,
                          ['bag_report: error:', '--wall-time']),
    'demo_bad_option': ('demo', ['--duration', 'long'], 2, ['demo: error:', '--duration']),
    'demo_no_scenario': ('demo', ['--scenario', '/no/such.yaml'], 2,
                         ['demo:', '/no/such.yaml', 'no such scenario']),
    'demo_start_x': ('demo', ['--scenario', '{tmp}/far.yaml', '--out', '{tmp}/far'], 2,
                     ['demo:', 'far.yaml: start.x:', 'sim_node parameter x0']),
    'demo_gain': ('demo', ['--scenario', '{tmp}/gain.yaml', '--out', '{tmp}/gain'], 2,
                  ['demo:', 'gain.yaml: controller.gains.beta2:', 'controller_node parameter']),
}
SCENARIOS = {'far.yaml': 'reference: {type: eq68}\nstart: {x: 1.0e+300}\nduration: 5.0\n',
             'gain.yaml': 'reference: {type: eq68}\ncontroller: {gains: {beta2: 1.0e+300}}\n'
                          'duration: 5.0\n'}


def _sigint_ignored():
    """Start a child with SIGINT ignored, as a script's background job (``preexec_fn``)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _start(module, args, preexec_fn=sigint_default, **kwargs):
    return subprocess.Popen([sys.executable, '-m', executable_module(module), *args],
                            cwd=REPO, env=ros_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True,
                            preexec_fn=preexec_fn, **kwargs)


def _has_loaded(pid, library: str) -> bool:
    """Return True when process ``pid`` has mapped a shared object named ``library``."""
    try:
        return library in Path(f'/proc/{pid}/maps').read_text()
    except OSError:
        return False


def _wait_loaded(proc, library: str, timeout: float) -> None:
    """Wait until ``proc`` has loaded ``library`` (its imports are under way)."""
    end = time.monotonic() + timeout
    while not _has_loaded(proc.pid, library):
        assert proc.poll() is None, proc.communicate()[0]
        assert time.monotonic() < end, f'{library} not loaded within {timeout} s'
        time.sleep(0.005)


#: numpy's C extension: loaded during an executable's imports, before any ROS set-up
NUMPY_EXTENSION = '_multiarray_umath'


def _signal_state(pid, signum) -> str:
    """Return 'ignored', 'caught' or 'default': process ``pid``'s disposition of ``signum``."""
    fields = dict(line.split(':\t', 1) for line in
                  Path(f'/proc/{pid}/status').read_text().splitlines() if ':\t' in line)
    bit = 1 << (signum - 1)
    if int(fields['SigIgn'], 16) & bit:
        return 'ignored'
    return 'caught' if int(fields['SigCgt'], 16) & bit else 'default'


def _kill_group(proc):
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=10)


def test_every_executable_refuses_bad_input_in_one_line(tmp_path):
    """Bad parameters, undeclared ones, ROS arguments, options, scenarios: one line, exit 1/2."""
    for name, text in SCENARIOS.items():
        (tmp_path / name).write_text(text)
    results = {}
    names = list(CASES)
    for i in range(0, len(names), 4):        # four at a time: 2 cores, ~1.5 s of imports each
        procs = {}
        try:
            for name in names[i:i + 4]:
                module, args, _, _ = CASES[name]
                procs[name] = _start(module, [a.format(tmp=tmp_path) for a in args])
            for name, p in procs.items():
                results[name] = (p.communicate(timeout=60)[0], p.returncode)
        finally:
            for p in procs.values():
                _kill_group(p)
    for name, (out, code) in results.items():
        _, _, expected, words = CASES[name]
        lines = [ln for ln in out.splitlines() if ln.strip()]
        assert 'Traceback' not in out, (name, out)
        assert code == expected, (name, code, out)
        assert len(lines) == 1, (name, out)
        for w in words:
            assert w in lines[0], (name, w, out)
    assert not (tmp_path / 'rec').exists()      # refused before the bag was created
    assert not (tmp_path / 'rec2').exists()
    assert not (tmp_path / 'far').exists()      # refused before any process started


def _wait_file_text(path: Path, text: str, proc, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if path.is_file() and text in path.read_text(errors='replace'):
            return
        assert proc.poll() is None, proc.communicate()[0]
        time.sleep(0.05)
    raise AssertionError(f'timed out waiting for {text!r} in {path}')


@pytest.mark.parametrize('when', ['imports', 'running'])
def test_ctrl_c_during_demo_is_one_line_without_traceback(tmp_path, when):
    """SIGINT to the demo's process group (a terminal's Ctrl-C): exit 130, no traceback."""
    out = tmp_path / 'run'
    proc = _start('demo', ['--out', str(out), '--duration', '60'])
    try:
        if when == 'imports':   # in main(), importing numpy (its C part, often)
            _wait_loaded(proc, NUMPY_EXTENSION, 120)
        else:
            _wait_file_text(out / 'sim_node.log', 'publishing sample 0', proc, 120)
            time.sleep(1.0)
        os.killpg(proc.pid, signal.SIGINT)
        text = proc.communicate(timeout=120)[0]
    finally:
        _kill_group(proc)
    # 130, or death by SIGINT (a shell shows 130 for both): run with -m, CPython 3.11 exits by
    # SIGINT once a KeyboardInterrupt has left an exec() (a dataclass or namedtuple being
    # built during the imports), even if main() caught it later
    assert proc.returncode in (130, -signal.SIGINT), text
    assert 'Traceback' not in text and 'KeyboardInterrupt' not in text, text
    assert 'demo: interrupted' in text, text
    for log in out.glob('*.log'):       # the children were interrupted too
        assert 'Traceback' not in log.read_text(errors='replace'), (log, log.read_text())


def test_sigterm_to_the_demo_stops_its_children(tmp_path):
    """SIGTERM to the demo alone (``kill PID``): the children stop too, the bag closes, 143."""
    out = tmp_path / 'run'
    proc = _start('demo', ['--out', str(out), '--duration', '60'])
    try:
        _wait_file_text(out / 'sim_node.log', 'publishing sample 0', proc, 120)
        time.sleep(1.0)
        proc.send_signal(signal.SIGTERM)        # the demo only, not its process group
        text = proc.communicate(timeout=120)[0]
        time.sleep(0.5)
        with pytest.raises(ProcessLookupError):     # nothing of the group is left
            os.killpg(proc.pid, 0)
    finally:
        _kill_group(proc)
    assert proc.returncode == 143, text
    assert 'demo: terminated' in text and 'Traceback' not in text, text
    assert (out / 'bag' / 'metadata.yaml').is_file(), text


_SWALLOWED_CTRL_C = """
import ctypes, os, signal, sys, time
sys.path.insert(0, {repo!r})
sys.argv[0] = os.path.join({repo!r}, 'moto_sim_node', 'fake_exe.py')   # one of ours
if sys.argv[1] == 'hook':
    import moto_sim_node  # noqa: F401 - installs the hooks

def callback():
    os.kill(os.getpid(), signal.SIGINT)   # Ctrl-C while a C library calls back (numba)
    for _ in range(1000):
        pass

ctypes.CFUNCTYPE(None)(callback)()
try:
    time.sleep(2.0)
except KeyboardInterrupt:
    print('interrupted after the callback')
    sys.exit(130)
print('the Ctrl-C was lost')
if sys.argv[2] == 'imports':
    raise KeyboardInterrupt   # as a Ctrl-C during the module imports, before main()
"""


@pytest.mark.parametrize('hook', ['hook', 'none'])
def test_ctrl_c_inside_a_c_callback_is_raised_after_it(tmp_path, hook):
    """A Ctrl-C that a ctypes callback swallows (numba compiling) still stops, quietly."""
    script = tmp_path / 'swallow.py'
    script.write_text(_SWALLOWED_CTRL_C.format(repo=str(REPO)))
    p = subprocess.run([sys.executable, str(script), hook, '-'], capture_output=True,
                       text=True, timeout=30, preexec_fn=sigint_default)
    if hook == 'none':       # what Python does alone: a traceback, and the Ctrl-C is lost
        assert 'KeyboardInterrupt' in p.stderr and 'was lost' in p.stdout, (p.stdout, p.stderr)
        return
    assert p.returncode == 130, (p.stdout, p.stderr)
    assert 'interrupted after the callback' in p.stdout
    assert p.stderr == '', p.stderr


def test_ctrl_c_during_the_imports_is_one_line(tmp_path):
    """An executable interrupted before its main() runs: one line, no traceback."""
    script = tmp_path / 'swallow.py'
    script.write_text(_SWALLOWED_CTRL_C.replace('ctypes.CFUNCTYPE(None)(callback)()', '')
                      .replace('time.sleep(2.0)', 'pass').format(repo=str(REPO)))
    p = subprocess.run([sys.executable, str(script), 'hook', 'imports'], capture_output=True,
                       text=True, timeout=30, preexec_fn=sigint_default)
    assert p.stderr == 'fake_exe: interrupted while starting\n', p.stderr
    assert p.returncode != 0


_CTRL_C_IN_AN_EXTENSION = """
import os, signal, sys
sys.path.insert(0, {repo!r})
sys.argv[0] = os.path.join({repo!r}, 'moto_sim_node', 'fake_exe.py')   # one of ours
if sys.argv[1] == 'hook':
    import moto_sim_node  # noqa: F401 - installs the SIGINT handler
assert 'numpy' not in sys.modules and 'datetime' not in sys.modules


class CtrlCWhenNumpyImportsDatetime:
    def find_spec(self, name, path=None, target=None):
        if name == 'datetime':      # asked for by numpy's C initialisation
            sys.meta_path.remove(self)
            os.kill(os.getpid(), signal.SIGINT)
        return None


sys.meta_path.insert(0, CtrlCWhenNumpyImportsDatetime())
try:
    import numpy  # noqa: F401
except KeyboardInterrupt:
    print('interrupted after the C part:', 'numpy._core._multiarray_umath' in sys.modules)
    sys.exit(130)
print('the Ctrl-C was lost')
"""


@pytest.mark.parametrize('hook', ['hook', 'none'])
def test_ctrl_c_inside_a_c_extension_import_is_raised_after_it(tmp_path, hook):
    """A Ctrl-C while numpy's C part initialises: raised once it is done, not an ImportError."""
    script = tmp_path / 'extension.py'
    script.write_text(_CTRL_C_IN_AN_EXTENSION.format(repo=str(REPO)))
    p = subprocess.run([sys.executable, str(script), hook], capture_output=True, text=True,
                       timeout=60, preexec_fn=sigint_default)
    if hook == 'none':       # what Python and numpy do alone: a page of ImportError
        assert 'ImportError' in p.stderr and 'datetime' in p.stderr, (p.stdout, p.stderr)
        return
    assert p.returncode == 130, (p.stdout, p.stderr)
    assert p.stdout == 'interrupted after the C part: True\n', p.stdout
    assert p.stderr == '', p.stderr


def test_sigint_stops_an_executable_started_with_sigint_ignored(tmp_path):
    """``sim_node &`` from a script ignores SIGINT from birth: ``kill -INT`` still stops it."""
    proc = _start('sim_node', [], preexec_fn=_sigint_ignored)
    try:
        _wait_loaded(proc, NUMPY_EXTENSION, 120)    # its imports, long before rclpy.init
        state = _signal_state(proc.pid, signal.SIGINT)
        assert state == 'caught', state     # not 'ignored', as it was born
        os.kill(proc.pid, signal.SIGINT)
        text = proc.communicate(timeout=60)[0]
    finally:
        _kill_group(proc)
    assert proc.returncode == -signal.SIGINT, (proc.returncode, text)   # as Python exits on it
    assert 'Traceback' not in text, text
    assert 'sim_node: interrupted while starting' in text, text


def test_another_program_importing_the_package_keeps_its_sigint_disposition():
    """Only the package's executables take SIGINT over; a program that imports it does not."""
    code = ('import signal; signal.signal(signal.SIGINT, signal.SIG_IGN); '
            'import moto_sim_node.runtime.cli, moto_sim_node.demo; '
            'print(signal.getsignal(signal.SIGINT) is signal.SIG_IGN)')
    p = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                       timeout=60, cwd=REPO, env=ros_env())
    assert p.stdout == 'True\n', (p.stdout, p.stderr)
