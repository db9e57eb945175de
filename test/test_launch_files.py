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
- every module the launch files import is an ``exec_depend``;
- hardware.launch.py's model rule (``bike``, else the user's file's ``params_file``, else
  pocket_bike; the emulator the same; ``auto_arm`` false) on real parameter files: the
  resolved parameters are handed to rcl as launch_ros hands them (``--params-file`` in
  order) and read back from a real rclpy node; the launch file's reading of a file's keys
  is checked against rcl's.

What this cannot test (README, "Launch files"): that the real ``launch``/``launch_ros`` accept
the arguments as written (API drift), process start-up order, and ``robot_state_publisher``.
"""

import ast
import importlib.util
from pathlib import Path
import shutil
import sys
import types
import xml.etree.ElementTree as ET

from helpers.ros import executable_module
from moto_sim_node.runtime.parameters import CONTROLLER_PARAMETERS, SIM_PARAMETERS
import pytest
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
        'launch': ['LaunchDescription', 'Substitution'],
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


def _module(path, monkeypatch):
    for name, mod in _stub_modules().items():
        monkeypatch.setitem(sys.modules, name, mod)
    spec = importlib.util.spec_from_file_location(path.name.replace('.', '_'), path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _load(path, monkeypatch):
    return _module(path, monkeypatch).generate_launch_description()


class _Resolver:
    """
    Resolve the stubs' substitutions with the declared arguments' values.

    It is also the launch context of a launch file's own ``Substitution`` subclasses: their
    ``perform(context)`` calls ``context.perform_substitution(...)``, as on a real
    ``LaunchContext``.
    """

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
        if callable(getattr(x, 'perform', None)):    # the launch file's own Substitution
            assert callable(getattr(x, 'describe', None)), kind
            return x.perform(self)
        raise AssertionError(f'unknown launch object {kind}')

    def perform_substitution(self, substitution):
        """Return the text of one substitution (``LaunchContext.perform_substitution``)."""
        return str(self(substitution))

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
        from moto_sim_node.runtime.parameters import DRIVER_EMULATOR_PARAMETERS
        names = {row[0] for row in DRIVER_EMULATOR_PARAMETERS}
    elif exe == 'bag_recorder':
        names = set(yaml.safe_load((REPO / 'config' / 'bag_recorder.yaml').read_text())
                    ['/**']['ros__parameters'])
    else:
        raise AssertionError(f'no parameter table for {exe}')
    return names | {'use_sim_time'}


def _topics_used(exe):
    """Return the relative topic names a node of this package uses (its TOPIC_* names)."""
    module = importlib.import_module(executable_module(exe))
    return {v for k, v in vars(module).items() if k.startswith('TOPIC_') and isinstance(v, str)}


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
        params = {k: v for p in ctrl['parameters'] if isinstance(p, dict) for k, v in p.items()}
        assert params == {'use_sim_time': 'true', 'auto_arm': True}   # a simulated bike arms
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
    assert params['auto_arm'] is False          # armed by an operator (bike_operator arm)
    assert params['params_file'] == 'pocket_bike'
    assert (REPO / 'config' / 'params' / f"{params['params_file']}.yaml").is_file()
    assert ctrl['parameters'][0] == str(REPO / 'config' / 'controller_node.yaml')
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


# -- hardware bring-up: which model the controller runs ---------------------------------------

def _evaluate(node_kw, entity_kw, res, tmp_path):
    """
    Return the parameters a launched node would start with, as rcl evaluates them.

    The ``launch`` package is not on PyPI, so its ``LaunchContext`` cannot run here; this
    mirrors what launch_ros's ``Node`` does with ``parameters`` (launch_ros
    ``actions/node.py``, ``utilities/evaluate_parameters.py``): a path is passed as
    ``--params-file``; a dict is written to a YAML file keyed by the node's full name and
    passed as ``--params-file`` too, in order; a substitution value is parsed as YAML unless
    it is a ``ParameterValue`` with ``value_type=str``. rcl itself then resolves the files
    for a real rclpy node of that name and namespace (later files override earlier ones).

    :param node_kw: the node's resolved ``Node`` kwargs (:meth:`_Resolver.nodes`)
    :param entity_kw: the same node's unresolved kwargs (the launch file's objects)
    :param res: the resolver
    :param tmp_path: where the dicts' files are written
    """
    import rclpy
    from rclpy.context import Context
    from helpers.ros import domain_id

    ns = '/'.join(p for p in node_kw['namespace'].split('/') if p)
    fqn = f"/{ns}/{node_kw['name']}" if ns else f"/{node_kw['name']}"
    cli = ['--ros-args', '-r', f"__node:={node_kw['name']}", '-r', f'__ns:=/{ns}']
    for i, entry in enumerate(entity_kw['parameters']):
        if not isinstance(entry, dict):
            path = res(entry)
            assert Path(path).is_file(), path
            cli += ['--params-file', str(path)]
            continue
        values = {}
        for name, value in entry.items():
            if type(value).__name__ == 'ParameterValue':
                values[name] = value.kwargs['value_type'](res(value.args[0]))
            elif isinstance(value, (str, bool, int, float, list)):
                values[name] = value
            else:
                values[name] = yaml.safe_load(res(value))
        dumped = tmp_path / f"launch_params_{node_kw['name']}_{i}.yaml"
        dumped.write_text(yaml.safe_dump({fqn: {'ros__parameters': values}}))
        cli += ['--params-file', str(dumped)]
    context = Context()
    rclpy.init(context=context, domain_id=domain_id())
    try:
        node = rclpy.create_node(node_kw['name'], context=context, cli_args=cli,
                                 automatically_declare_parameters_from_overrides=True,
                                 start_parameter_services=False)
        try:
            return {n: p.value for n, p in node._parameters.items()}
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def _launched(monkeypatch, tmp_path, given, exe):
    """Return the parameters node ``exe`` of hardware.launch.py would start with."""
    res = _Resolver(_load(LAUNCH / 'hardware.launch.py', monkeypatch), given)
    entities = {e.kwargs['executable']: e for e in res.entities
                if type(e).__name__ == 'Node'}
    nodes = {n['executable']: n for n in res.nodes()}
    assert exe in nodes, sorted(nodes)
    return _evaluate(nodes[exe], entities[exe].kwargs, res, tmp_path)


def _params_yaml(path, key='/**', **params):
    path.write_text(yaml.safe_dump({key: {'ros__parameters': params}}))
    return str(path)


def test_hardware_bringup_model_precedence(monkeypatch, tmp_path):
    """
    ``bike`` when given, else the user's file's ``params_file``, else pocket_bike.

    A real controller parameter file (keyed ``/**``) names a copy of pocket_bike.yaml in
    ``tmp_path`` (and asks for ``auto_arm: true``, which the bring-up never grants). What rcl
    gives a node launched that way is read back from a real rclpy node. The emulator
    (``emulator:=true``) simulates the same bike as the controller's model in every case.
    """
    bike = tmp_path / 'my_bike.yaml'
    shutil.copy(REPO / 'config' / 'params' / 'pocket_bike.yaml', bike)
    users = _params_yaml(tmp_path / 'first_run.yaml', params_file=str(bike), sync='exact',
                         auto_arm=True, rate_hz=50.0)

    def model(given):
        ctrl = _launched(monkeypatch, tmp_path, dict(given, emulator='true'), 'controller_node')
        emu = _launched(monkeypatch, tmp_path, dict(given, emulator='true'), 'driver_emulator')
        assert ctrl['sync'] == 'latest' and ctrl['use_sim_time'] is False, ctrl
        assert ctrl['auto_arm'] is False, ctrl
        assert emu['params_file'] == ctrl['params_file'], (emu, ctrl)
        return ctrl

    # the user's file only: its model, and the rest of the file too
    ctrl = model({'controller_params_file': users})
    assert ctrl['params_file'] == str(bike) and ctrl['rate_hz'] == 50.0
    # the file and bike:=: the argument wins
    assert model({'controller_params_file': users, 'bike': 'table1_racing'})[
        'params_file'] == 'table1_racing'
    other = tmp_path / 'other_bike.yaml'
    shutil.copy(bike, other)
    assert model({'controller_params_file': users, 'bike': str(other)})[
        'params_file'] == str(other)
    # neither: the shipped file (whose params_file does not count), pocket_bike
    ctrl = model({})
    assert ctrl['params_file'] == 'pocket_bike' and ctrl['mode'] == 'path_following'
    # a file without params_file, or one whose key does not apply to the controller
    for path in (_params_yaml(tmp_path / 'no_model.yaml', rate_hz=50.0),
                 _params_yaml(tmp_path / 'other_node.yaml', key='/bag_recorder',
                              params_file=str(bike))):
        assert model({'controller_params_file': path})['params_file'] == 'pocket_bike'
    # a key naming the controller in its namespace applies there (and rcl agrees)
    ns_file = _params_yaml(tmp_path / 'bike1.yaml', key='/bike1/controller_node',
                           params_file=str(bike))
    assert model({'controller_params_file': ns_file, 'namespace': 'bike1'})[
        'params_file'] == str(bike)
    assert model({'controller_params_file': ns_file})['params_file'] == 'pocket_bike'


def _rcl_params_file(path, name, namespace):
    """Return the ``params_file`` rcl gives node ``name`` in ``namespace`` from one file."""
    kw = {'name': name, 'namespace': namespace, 'parameters': [str(path)]}
    return _evaluate(kw, kw, lambda x: x, path.parent).get('params_file')


@pytest.mark.parametrize('namespace', ['', 'bike1'])
def test_hardware_bringup_reads_a_file_as_rcl_does(monkeypatch, tmp_path, namespace):
    """The launch file's reading of a parameter file's keys agrees with rcl's."""
    hw = _module(LAUNCH / 'hardware.launch.py', monkeypatch)
    fqn = f'/{namespace}/controller_node' if namespace else '/controller_node'
    keys = ['/**', '/**/controller_node', '/controller_node', 'controller_node',
            '/bike1/controller_node', '/*/controller_node', '/bag_recorder', '/**/other']
    for i, key in enumerate(keys):
        path = Path(_params_yaml(tmp_path / f'key{i}.yaml', key=key, params_file=f'bike{i}'))
        assert hw.file_params_file(str(path), fqn) == _rcl_params_file(
            path, 'controller_node', namespace), key
    # two keys that both apply: the later one wins in rcl and here
    both = tmp_path / 'both.yaml'
    both.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'params_file': 'first'}},
                                    fqn: {'ros__parameters': {'params_file': 'second'}}},
                                   sort_keys=False))
    assert hw.file_params_file(str(both), fqn) == _rcl_params_file(
        both, 'controller_node', namespace) == 'second'


def test_hardware_bringup_refuses_a_missing_params_file(monkeypatch, tmp_path):
    """A controller_params_file that is not there stops the launch, naming it."""
    missing = str(tmp_path / 'nope.yaml')
    with pytest.raises(RuntimeError, match='nope.yaml'):
        _launched(monkeypatch, tmp_path, {'controller_params_file': missing},
                  'controller_node')
    broken = tmp_path / 'broken.yaml'
    broken.write_text('- just\n- a list\n')
    with pytest.raises(RuntimeError, match='not a mapping'):
        _launched(monkeypatch, tmp_path, {'controller_params_file': str(broken)},
                  'controller_node')
