"""
The launch files in ``launch/``, without the ``launch`` package (it is not on PyPI).

``launch`` and ``launch_ros`` are replaced by stub modules whose classes only record their
arguments; each launch file is imported against them and its ``generate_launch_description()``
is called. The captured actions are then resolved as ``ros2 launch`` would resolve them with
the arguments' defaults (or given values), with ``FindPackageShare('moto_sim_node')`` read as
the source tree (its ``config/``, ``urdf/`` and ``launch/`` are installed as they stand):

- every ``LaunchConfiguration`` names a declared argument;
- every node of this package is an executable of setup.py's EXECUTABLES with a module, and
  every other package it starts is an ``exec_depend`` of package.xml;
- every parameter file exists, is keyed ``/**`` and sets only parameters the node declares;
  every parameter given in a dict is declared by the node too (a node refuses an undeclared
  one at start-up);
- every remapping's source is a topic name the node uses; the URDF exists and has the
  contract's joints;
- every module the launch files import is an ``exec_depend``.

What this cannot test (README, "Launch files"): that the real ``launch``/``launch_ros`` accept
the arguments as written (API drift), process start-up order, and ``robot_state_publisher``.
"""

import ast
import importlib.util
from pathlib import Path
import sys
import types
import xml.etree.ElementTree as ET

from moto_sim_node.parameters import CONTROLLER_PARAMETERS, SIM_PARAMETERS
import pytest
from test_bag_helpers import executable_module
import yaml

REPO = Path(__file__).resolve().parent.parent
LAUNCH = REPO / 'launch'
PKG = 'moto_sim_node'
FILES = sorted(LAUNCH.glob('*.launch.py'))


class _Stub:
    """A launch class stand-in: it records its positional and keyword arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _stub_modules():
    names = {
        'launch': ['LaunchDescription'],
        'launch.actions': ['DeclareLaunchArgument', 'OpaqueFunction', 'GroupAction',
                           'IncludeLaunchDescription', 'SetEnvironmentVariable'],
        'launch.conditions': ['IfCondition', 'UnlessCondition'],
        'launch.substitutions': ['LaunchConfiguration', 'PathJoinSubstitution', 'Command',
                                 'TextSubstitution'],
        'launch_ros': [],
        'launch_ros.actions': ['Node', 'PushRosNamespace'],
        'launch_ros.parameter_descriptions': ['ParameterValue'],
        'launch_ros.substitutions': ['FindPackageShare'],
    }
    mods = {}
    for mod, classes in names.items():
        m = types.ModuleType(mod)
        for c in classes:
            setattr(m, c, type(c, (_Stub,), {}))
        mods[mod] = m
    return mods


def _load(path, monkeypatch):
    for name, mod in _stub_modules().items():
        monkeypatch.setitem(sys.modules, name, mod)
    spec = importlib.util.spec_from_file_location(path.name.replace('.', '_'), path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.generate_launch_description()


class _Resolver:
    """Resolve the stubs' substitutions with the declared arguments' values."""

    def __init__(self, description, given=None):
        self.entities = description.args[0]
        self.declared = {}
        for e in self.entities:
            if type(e).__name__ == 'DeclareLaunchArgument':
                name = e.args[0]
                assert 'description' in e.kwargs and e.kwargs['description'], name
                self.declared[name] = e.kwargs.get('default_value')
        for name in (given or {}):
            assert name in self.declared, f'{name} is not an argument'
        self.given = dict(given or {})
        self.used = set()

    def __call__(self, x):
        kind = type(x).__name__
        if isinstance(x, (str, bool, int, float)) or x is None:
            return x
        if isinstance(x, (list, tuple)):
            return [self(v) for v in x]
        if isinstance(x, dict):
            return {self(k): self(v) for k, v in x.items()}
        if kind == 'LaunchConfiguration':
            name = x.args[0]
            assert name in self.declared, f'LaunchConfiguration({name!r}) is not declared'
            self.used.add(name)
            return self(self.given.get(name, self.declared[name]))
        if kind == 'PathJoinSubstitution':
            return str(Path(*[str(self(p)) for p in x.args[0]]))
        if kind == 'FindPackageShare':
            pkg = x.args[0]
            return str(REPO) if pkg == PKG else f'/share/of/{pkg}'
        if kind == 'Command':
            return ''.join(str(self(p)) for p in x.args[0])
        if kind == 'ParameterValue':
            return self(x.args[0])
        if kind in ('IfCondition', 'UnlessCondition'):
            value = str(self(x.args[0])).lower()
            assert value in ('true', 'false'), value
            return (value == 'true') == (kind == 'IfCondition')
        raise AssertionError(f'unknown launch object {kind}')

    def nodes(self):
        """Return the resolved ``Node`` kwargs of the nodes whose condition holds."""
        out = []
        for e in self.entities:
            if type(e).__name__ != 'Node':
                continue
            kw = {k: self(v) for k, v in e.kwargs.items()}
            if kw.get('condition', True):
                out.append(kw)
        return out


def _declared_parameters(exe):
    """Return the parameter names node ``exe`` declares (``use_sim_time`` is rclpy's)."""
    tables = {'sim_node': SIM_PARAMETERS, 'controller_node': CONTROLLER_PARAMETERS}
    if exe in tables:
        names = {row[0] for row in tables[exe]}
    elif exe == 'driver_emulator':
        from moto_sim_node.parameters import DRIVER_EMULATOR_PARAMETERS
        names = {row[0] for row in DRIVER_EMULATOR_PARAMETERS}
    elif exe == 'bag_recorder':
        names = set(yaml.safe_load((REPO / 'config' / 'bag_recorder.yaml').read_text())
                    ['/**']['ros__parameters'])
    else:
        raise AssertionError(f'no parameter table for {exe}')
    return names | {'use_sim_time'}


def _topics_used(exe):
    """Return the relative topic names a node of this package uses (its TOPIC_* constants)."""
    tree = ast.parse(Path(REPO, *executable_module(exe).split('.')).with_suffix('.py')
                     .read_text())
    names = set()
    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant):
            if any(isinstance(t, ast.Name) and t.id.startswith('TOPIC_') for t in node.targets):
                names.add(node.value.value)
    return names


def _exec_depends():
    root = ET.fromstring((REPO / 'package.xml').read_text())
    return {e.text for e in root.iter('exec_depend')}


def _check_node(kw):
    pkg, exe = kw['package'], kw['executable']
    if pkg != PKG:
        assert pkg in _exec_depends(), f'{pkg} is not an exec_depend of package.xml'
        return
    module = executable_module(exe)      # KeyError: not in setup.py's EXECUTABLES
    assert Path(REPO, *module.split('.')).with_suffix('.py').is_file(), module
    declared = _declared_parameters(exe)
    for entry in kw.get('parameters', []):
        if isinstance(entry, str):
            path = Path(entry)
            assert path.is_file(), f'{exe}: no parameter file {path}'
            data = yaml.safe_load(path.read_text())
            assert list(data) == ['/**'], f'{path} is not keyed /**'
            unknown = set(data['/**']['ros__parameters']) - declared
        else:
            unknown = set(entry) - declared
        assert not unknown, f'{exe} does not declare {sorted(unknown)}'
    if exe != 'bag_recorder':       # the recorder subscribes whatever it is told
        used = _topics_used(exe) | {'/clock'}
        for src, _dst in kw.get('remappings', []):
            assert src in used, f'{exe} uses no topic {src!r} (it uses {sorted(used)})'


def test_there_are_the_two_launch_files():
    """The simulated loop and the hardware bring-up, installed by setup.py's data_files."""
    assert {p.name for p in FILES} == {'sim_loop.launch.py', 'hardware.launch.py'}
    assert "'/launch'" in (REPO / 'setup.py').read_text()


@pytest.mark.parametrize('path', FILES, ids=lambda p: p.name)
def test_launch_file_compiles_and_its_imports_are_declared(path):
    """Each file is valid Python; every module it imports is an exec_depend."""
    tree = ast.parse(path.read_text(), str(path))
    compile(tree, str(path), 'exec')
    mods = {n.module.split('.')[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert mods <= _exec_depends(), sorted(mods - _exec_depends())


def test_sim_loop_names_what_exists(monkeypatch):
    """Simulated loop: sim, controller, recorder; namespace, params files, use_sim_time."""
    for given in ({}, {'namespace': 'bike1', 'clock_topic': '/bike1/clock', 'mode': 'realtime',
                       'record': 'false'}):
        res = _Resolver(_load(LAUNCH / 'sim_loop.launch.py', monkeypatch), given)
        for name in ('namespace', 'sim_params_file', 'controller_params_file', 'use_sim_time'):
            assert name in res.declared
        nodes = res.nodes()
        exes = [n['executable'] for n in nodes]
        want = ['sim_node', 'controller_node'] + ([] if given else ['bag_recorder'])
        assert sorted(exes) == sorted(want)
        for kw in nodes:
            _check_node(kw)
            assert kw['namespace'] == given.get('namespace', '')
            assert ('/clock', given.get('clock_topic', '/clock')) in [
                tuple(r) for r in kw['remappings']]
        ctrl = nodes[exes.index('controller_node')]
        assert {'use_sim_time': 'true'} in ctrl['parameters']
        sim = nodes[exes.index('sim_node')]
        assert {'mode': given.get('mode', 'lockstep')} in sim['parameters']
        assert res.used == set(res.declared), set(res.declared) - res.used


def test_hardware_bringup_names_what_exists(monkeypatch):
    """Hardware: controller (sync latest), recorder, robot_state_publisher; remapped."""
    given = {'imu_topic': '/xsens/imu/data', 'odom_topic': '/ins/odometry',
             'joint_states_topic': '/encoders/joint_states', 'command_topic': '/motors/command'}
    res = _Resolver(_load(LAUNCH / 'hardware.launch.py', monkeypatch), given)
    nodes = res.nodes()
    by_exe = {n['executable']: n for n in nodes}
    assert sorted(by_exe) == ['bag_recorder', 'controller_node', 'robot_state_publisher']
    for kw in nodes:
        _check_node(kw)
    ctrl = by_exe['controller_node']
    params = {k: v for p in ctrl['parameters'] if isinstance(p, dict) for k, v in p.items()}
    assert params['sync'] == 'latest' and params['use_sim_time'] is False
    assert (REPO / 'config' / 'params' / f"{params['params_file']}.yaml").is_file()
    remaps = dict(tuple(r) for r in ctrl['remappings'])
    assert remaps == {'imu/data': '/xsens/imu/data', 'odom': '/ins/odometry',
                      'joint_states': '/encoders/joint_states',
                      'moto/command': '/motors/command'}
    rsp = by_exe['robot_state_publisher']
    description = rsp['parameters'][0]['robot_description']
    assert description.startswith('cat ')
    urdf = Path(description[len('cat '):])
    assert urdf.is_file(), urdf
    joints = {j.get('name') for j in ET.fromstring(urdf.read_text()).iter('joint')}
    assert {'steering', 'front_wheel', 'rear_wheel'} <= joints
    assert dict(tuple(r) for r in rsp['remappings']) == {
        'joint_states': '/encoders/joint_states'}
    # the bench check: the driver emulator stands in for the drivers
    res = _Resolver(_load(LAUNCH / 'hardware.launch.py', monkeypatch), {'emulator': 'true'})
    emulator = [n for n in res.nodes() if n['executable'] == 'driver_emulator']
    assert len(emulator) == 1
    _check_node(emulator[0])
    assert res.used == set(res.declared), set(res.declared) - res.used
