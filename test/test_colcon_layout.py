"""
Build the package with colcon and run what it installed, as ``ros2 run`` would.

The source tree is copied into ``<tmp>/ws/src/moto_sim_node`` and built with the venv's
``colcon build`` (colcon-ros's ament_python task, which runs ``setup.py`` with the venv's
Python). Then, with no ROS sourced, only ``AMENT_PREFIX_PATH`` and ``PYTHONPATH`` pointing at
the install space:

- ``ament_index_python`` resolves the package prefix and share directory;
- every executable declared in setup.py whose module exists is installed in
  ``lib/moto_sim_node/``, is executable, and its entry point loads from the install space;
- every file under ``config/`` is installed under ``share/moto_sim_node/config/``;
- ``sim_node`` starts (``--ros-args -p mode:=lockstep``) and, once a listener stands in for a
  controller on the graph (a ``/moto/command`` publisher that sends nothing, and subscribers on
  the sensor topics), publishes its first sample; it keeps running for at least a few seconds
  and exits cleanly on SIGINT. Clean means exit status 0,
  or death by SIGINT (-2, or 130 from a shell), and no traceback: rclpy turns SIGINT into a
  KeyboardInterrupt that ``main()`` is expected to absorb. Waiting for a message first means
  SIGINT does not land while the node is still importing or JIT-compiling.

Each run uses its own ROS_DOMAIN_ID and localhost-only discovery, and logs into the tmp dir.
"""

import ast
import json
import os
from pathlib import Path
import random
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import pytest

REPO = Path(__file__).resolve().parent.parent
PKG = 'moto_sim_node'
PY_DIR = f'python{sys.version_info.major}.{sys.version_info.minor}'
_IGNORE = shutil.ignore_patterns('.git', '.venv*', 'build', 'install', 'log', 'runs',
                                 '__pycache__', '.pytest_cache', '*.egg-info', '*.nbi', '*.nbc')
# Arguments for the executables that this test starts; the others are only loaded.
START_ARGS = {'sim_node': ['--ros-args', '-p', 'mode:=lockstep']}
RUN_SECONDS = 3.0
FIRST_MESSAGE_TIMEOUT = 60.0  # covers a cold numba cache in the fresh install space
TOPIC_NAMES = ('/clock', '/imu/data', '/odom', '/joint_states', '/diagnostics')
CLEAN_EXIT = (0, -signal.SIGINT, 128 + signal.SIGINT)

pytestmark = [pytest.mark.colcon, pytest.mark.ros_domain('module')]


def _declared_executables(setup_py):
    """Return setup.py's EXECUTABLES table {name: module}, read without running setup.py."""
    tree = ast.parse(setup_py.read_text(), str(setup_py))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == 'EXECUTABLES' for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError('setup.py has no EXECUTABLES table')


def _clean_env(tmp_path):
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(('AMENT_', 'COLCON_', 'ROS_', 'RMW_', 'CMAKE_PREFIX_PATH'))}
    env.pop('PYTHONPATH', None)
    env['PATH'] = os.pathsep.join([str(Path(sys.executable).parent), env.get('PATH', '')])
    env['ROS_LOG_DIR'] = str(tmp_path / 'ros_log')
    # conftest.py gives the module its domain; keep it (or pick one if run without it).
    env['ROS_DOMAIN_ID'] = os.environ.get('ROS_DOMAIN_ID') or str(random.randint(1, 200))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    return env


class _Workspace(tuple):
    """(workspace path, environment) with a short repr, so failures do not dump the env."""

    def __repr__(self):
        return f'<workspace {self[0]}>'


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    """Copy the source tree into a workspace and colcon-build it; return (ws, env)."""
    colcon = Path(sys.executable).parent / 'colcon'
    if not colcon.exists():
        found = shutil.which('colcon')
        if found is None:
            pytest.skip('colcon is not installed (make venv installs it)')
        colcon = Path(found)
    ws = tmp_path_factory.mktemp('ws')
    shutil.copytree(REPO, ws / 'src' / PKG, ignore=_IGNORE)
    env = _clean_env(ws)
    env['COLCON_HOME'] = str(ws / 'colcon_home')
    start = time.monotonic()
    result = subprocess.run(
        [str(colcon), 'build', '--base-paths', 'src'],
        cwd=ws, env=env, capture_output=True, text=True, timeout=300)
    print(f'colcon build: {time.monotonic() - start:.1f} s')
    print(result.stdout[-6000:])
    print(result.stderr[-6000:])
    assert result.returncode == 0, 'colcon build failed'
    prefix = ws / 'install' / PKG
    env['AMENT_PREFIX_PATH'] = str(prefix)
    env['PYTHONPATH'] = str(prefix / 'lib' / PY_DIR / 'site-packages')
    return _Workspace((ws, env))


_RESOLVE = textwrap.dedent("""
    import importlib
    import importlib.metadata
    import json
    import sys

    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    pkg = sys.argv[1]
    out = {'prefix': get_package_prefix(pkg), 'share': get_package_share_directory(pkg),
           'files': {}, 'entry_points': {}}
    for name in ('moto_dynamics', 'moto_control', 'moto_sim_node'):
        out['files'][name] = importlib.import_module(name).__file__
    for ep in importlib.metadata.distribution(pkg).entry_points:
        if ep.group == 'console_scripts':
            out['entry_points'][ep.name] = [ep.value, callable(ep.load())]
    print(json.dumps(out))
""")


@pytest.fixture(scope='module')
def resolved(workspace):
    """Resolve the package through ament_index in a subprocess; return its JSON answer."""
    ws, env = workspace
    result = subprocess.run([sys.executable, '-c', _RESOLVE, PKG], cwd=ws, env=env,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


def _expected_executables():
    table = _declared_executables(REPO / 'setup.py')
    return {name: module for name, module in table.items()
            if (REPO / (module.replace('.', '/') + '.py')).is_file()}


def test_ament_index_resolves_install_space(workspace, resolved):
    ws, _env = workspace
    prefix = ws / 'install' / PKG
    assert Path(resolved['prefix']) == prefix
    assert Path(resolved['share']) == prefix / 'share' / PKG
    assert (prefix / 'share' / PKG / 'package.xml').is_file()
    # The code comes from the install space, not from the source tree.
    site = prefix / 'lib' / PY_DIR / 'site-packages'
    for name, filename in resolved['files'].items():
        assert Path(filename).is_relative_to(site), f'{name} imported from {filename}'


def test_every_declared_executable_is_installed(workspace, resolved):
    ws, _env = workspace
    expected = _expected_executables()
    planned = set(_declared_executables(REPO / 'setup.py')) - set(expected)
    if planned:
        print('declared but not written yet (not installed):', ', '.join(sorted(planned)))
    assert set(resolved['entry_points']) == set(expected)
    lib = ws / 'install' / PKG / 'lib' / PKG
    for name, module in expected.items():
        exe = lib / name
        assert exe.is_file(), f'{exe} missing'
        assert os.access(exe, os.X_OK), f'{exe} not executable'
        value, is_callable = resolved['entry_points'][name]
        assert value == f'{module}:main'
        assert is_callable, f'{value} is not callable'


def test_config_is_installed(workspace):
    ws, _env = workspace
    share_config = ws / 'install' / PKG / 'share' / PKG / 'config'
    assert sorted(share_config.glob('params/*.yaml')), 'no config/params/*.yaml installed'
    source = sorted(p.relative_to(REPO / 'config') for p in (REPO / 'config').rglob('*')
                    if p.is_file() and not p.name.startswith('.'))
    installed = sorted(p.relative_to(share_config) for p in share_config.rglob('*')
                       if p.is_file())
    assert installed == source


def test_urdf_is_installed_and_vendor_is_not_a_package(workspace):
    """urdf/*.urdf lands in share/<pkg>/urdf; vendor/tf2_msgs (COLCON_IGNORE) is not built."""
    ws, _env = workspace
    share_urdf = ws / 'install' / PKG / 'share' / PKG / 'urdf'
    source = sorted(p.name for p in (REPO / 'urdf').glob('*.urdf'))
    assert source and sorted(p.name for p in share_urdf.glob('*.urdf')) == source
    assert not (ws / 'install' / 'tf2_msgs').exists()


def test_launch_files_are_installed(workspace):
    """launch/*.launch.py lands in share/<pkg>/launch, where ``ros2 launch`` looks."""
    ws, _env = workspace
    share_launch = ws / 'install' / PKG / 'share' / PKG / 'launch'
    source = sorted(p.name for p in (REPO / 'launch').glob('*.launch.py'))
    assert source and sorted(p.name for p in share_launch.glob('*.launch.py')) == source


_LISTEN = textwrap.dedent("""
    import sys
    import time

    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry
    import rclpy
    from rclpy.qos import QoSProfile, qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState

    # Best effort and volatile: matches reliable and best-effort publishers alike.
    TOPICS = {'/clock': Clock, '/imu/data': Imu, '/odom': Odometry,
              '/joint_states': JointState, '/diagnostics': DiagnosticArray}
    timeout = float(sys.argv[1])
    rclpy.init()
    node = rclpy.create_node('layout_test_listener')
    # A controller's half of the lockstep handshake: a command publisher on the graph. It never
    # publishes, so the sim publishes sample 0 and then waits.
    node.create_publisher(JointState, '/moto/command', QoSProfile(depth=10))
    got = []
    for topic, msg_type in TOPICS.items():
        node.create_subscription(msg_type, topic, lambda _m, t=topic: got.append(t),
                                 qos_profile_sensor_data)
    deadline = time.monotonic() + timeout
    while not got and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    print('first message on', got[0] if got else None, flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    sys.exit(0 if got else 1)
""")


@pytest.mark.parametrize('exe', sorted(START_ARGS))
def test_executable_starts_and_stops_on_sigint(workspace, exe):
    ws, env = workspace
    if exe not in _expected_executables():
        pytest.fail(f'{exe} is required but moto_sim_node/{exe}.py does not exist')
    path = ws / 'install' / PKG / 'lib' / PKG / exe
    log_path = ws / f'{exe}.log'
    rc = early_rc = None
    with open(log_path, 'w') as log:
        start = time.monotonic()
        proc = subprocess.Popen([str(path), *START_ARGS[exe]], cwd=ws, env=env,
                                stdout=log, stderr=subprocess.STDOUT)
        try:
            listener = subprocess.Popen(
                [sys.executable, '-c', _LISTEN, str(FIRST_MESSAGE_TIMEOUT)], cwd=ws, env=env,
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            while listener.poll() is None and proc.poll() is None:
                time.sleep(0.1)
            if listener.poll() is None:  # the node died first: stop waiting for it
                listener.kill()
            listener_out = listener.communicate(timeout=30)[0]
            print(listener_out)
            while time.monotonic() < start + RUN_SECONDS and proc.poll() is None:
                time.sleep(0.1)
            early_rc = proc.poll()
            if early_rc is None:
                proc.send_signal(signal.SIGINT)
                rc = proc.wait(timeout=15)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    output = log_path.read_text()
    print(f'--- {exe} output ---')
    print(output[-4000:])
    assert early_rc is None, f'{exe} exited by itself with status {early_rc} before SIGINT'
    assert listener.returncode == 0, (
        f'{exe} published nothing on {", ".join(TOPIC_NAMES)} within '
        f'{FIRST_MESSAGE_TIMEOUT:.0f} s:\n{listener_out}')
    assert rc in CLEAN_EXIT, f'{exe} exited with status {rc} after SIGINT'
    assert 'Traceback' not in output, f'{exe} printed a traceback'
