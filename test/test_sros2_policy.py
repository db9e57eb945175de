"""
The SROS2 access policy (config/sros2/moto_bike.policy.xml) against the nodes' real endpoints.

DDS security cannot run here (the pip wheels' Fast DDS is built without it; docs/security.md),
so the policy is checked against the ROS graph instead. The policy is read with ``xml.etree``
(not sros2's own loader) and its names are resolved as sros2's ``permissions.xsl`` resolves
them: an absolute name as it stands, ``~/x`` as ``<ns>/<node>/x``, any other as ``<ns>/x``. A
grant matches a name as DDS matches the topics of a permissions file (fnmatch patterns).

Two runs at the same time, each on a ROS domain of its own (the recorders record every topic
they discover), each node started in its enclave (``--ros-args --enclave``), while a probe
node samples the graph (publishers, subscriptions, services and clients of each node) until
it settles:

- ``sim``: the root namespace and the shipped policy. sim_node (lockstep, held before sample
  0: ``lockstep_min_subscribers`` is never reached), controller_node, bag_recorder (recording
  everything, by discovery, as the demo does);
- ``bench``: ``-r __ns:=/bike1`` and the policy rewritten for bike1 as docs/security.md says
  (:func:`bike_policy`). driver_emulator, controller_node, bag_recorder.

In each, bike_operator then runs its commands (:data:`OPERATOR_COMMANDS`) one after the other,
each a node ``bike_operator_<pid>`` of its own, which the profile ``bike_operator_*`` covers.

Asserted: the graph reports each node in its enclave; every endpoint of a node is granted by
its enclave (by any of the enclave's profiles: DDS checks the enclave's certificate, not the
node); every grant of a profile is used by its node in one of the runs (no stale grants),
except :data:`DELIBERATE` ones; and the safety rules (:data:`SAFETY`): only the controller
enclave may publish ``moto/command`` and serve ``moto/arm``; only the operator enclave may
publish ``moto/estop`` and call ``moto/arm``. Where sros2 itself is installed (a full Jazzy
install), its loader validates the policy and its stylesheet turns each enclave into DDS
permissions that must validate too; the pip install skips that.
"""

from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
import fnmatch
import os
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

from helpers.ros import REPO, ros_env, start_tool, stop_group
import pytest
import rclpy
from rclpy.context import Context

#: the module's fixtures start the ROS processes its tests talk to
pytestmark = [pytest.mark.ros_domain('module'), pytest.mark.realtime]

POLICY = REPO / 'config' / 'sros2' / 'moto_bike.policy.xml'
#: the qualifiers of each kind of grant list (sros2 policy.xsd); actions are not resolved here
QUALIFIERS = {'topics': ('publish', 'subscribe'), 'services': ('reply', 'request')}
ITEM = {'topics': 'topic', 'services': 'service'}
KINDS = ('publish', 'subscribe', 'reply', 'request')
#: the namespace of the ``bench`` run
BIKE_NS = '/bike1'

#: Grants that no run of this test uses, on purpose: (enclave, profile node, kind, name).
DELIBERATE = {
    ('/moto/controller', 'controller_node', 'subscribe', '/clock'):
        'use_sim_time:=true only (the demo, sim_loop.launch.py); the test runs the defaults',
}
#: Whole profiles that this test does not start: (enclave, profile node).
DELIBERATE_PROFILES = {
    ('/moto/drivers', 'robot_state_publisher'):
        'robot_state_publisher (hardware.launch.py) is not part of the pip install',
}
#: Safety rules: (kind, topic or service in the root namespace) -> the only enclave allowed.
SAFETY = {
    ('publish', '/moto/command'): '/moto/controller',
    ('reply', '/moto/arm'): '/moto/controller',
    ('publish', '/moto/estop'): '/moto/operator',
    ('request', '/moto/arm'): '/moto/operator',
}

#: bike_operator commands run one after the other while the nodes run (each samples the graph
#: until it exits, or until its endpoints settle, for ``status --follow``)
OPERATOR_COMMANDS = (('status', '--follow'), ('estop',), ('release',), ('arm',), ('disarm',))
#: then, with the controller stopped, an arm whose client waits for the service [s]: an arm
#: that a controller answers may exit before the graph shows its client
OPERATOR_WAITING = ('arm', '--timeout', '3')
#: the graph is settled when no endpoint has changed for this long [s wall]
SETTLE = 3.0
#: longest wait for the nodes to come up (a cold numba cache compiles the plant) [s wall]
STARTUP_TIMEOUT = 180.0
#: longest run of one bike_operator command [s wall]
OPERATOR_TIMEOUT = 30.0
SAMPLE_PERIOD = 0.05
#: the operator's profile: bike_operator names its node ``bike_operator_<pid>`` (one per
#: command), so its profile node is a pattern, which its ``~/`` names inherit
OPERATOR = 'bike_operator_*'


@dataclass(frozen=True)
class Grant:
    """One name of a policy's ``<topics>`` or ``<services>`` list, with its qualifier."""

    enclave: str    #: the enclave's path
    node: str       #: the profile's node
    ns: str         #: the profile's namespace
    kind: str       #: publish, subscribe, reply or request
    rule: str       #: ALLOW or DENY
    name: str       #: as written in the policy

    @property
    def resolved(self) -> str:
        """Return the name resolved as sros2's permissions.xsl does."""
        return resolve(self.name, self.ns, self.node)

    @property
    def key(self) -> tuple:
        """Return ``(enclave, node, kind, name)``, the key of :data:`DELIBERATE`."""
        return (self.enclave, self.node, self.kind, self.name)


def resolve(name: str, ns: str, node: str) -> str:
    """
    Resolve a policy name (sros2 ``permissions.xsl``, template ``topic | service | action``).

    :param name: the name as written: absolute, ``~``-private or relative
    :param ns: the profile's ``ns`` attribute
    :param node: the profile's ``node`` attribute
    """
    prefix = ns if ns.endswith('/') else ns + '/'
    if name.startswith('/'):
        return name
    if name.startswith('~'):
        return prefix + node + name[1:]
    return prefix + name


def bike_policy(text: str, ns: str) -> str:
    """
    Return the policy rewritten for a bike in namespace ``ns``, as docs/security.md does.

    Every profile's ``ns="/"`` becomes ``ns="<ns>"`` and every enclave ``/moto/...`` becomes
    ``<ns>/moto/...``: the sed line of docs/security.md, "A bike in a namespace".
    """
    return text.replace('ns="/"', f'ns="{ns}"').replace('path="/moto/', f'path="{ns}/moto/')


def parse_policy(text: str) -> list:
    """Return the :class:`Grant` list of a policy document."""
    root = ET.fromstring(text)
    grants = []
    for enclave in root.iter('enclave'):
        for profile in enclave.iter('profile'):
            for group in profile:
                for kind in QUALIFIERS.get(group.tag, ()):
                    rule = group.get(kind)
                    if rule is None:
                        continue
                    grants += [Grant(enclave.get('path'), profile.get('node'), profile.get('ns'),
                                     kind, rule, item.text.strip())
                               for item in group.findall(ITEM[group.tag])]
    return grants


def structure_problems(text: str) -> list:
    """Return what in a policy document breaks sros2's policy.xsd (0.2.0) or this test's reader."""
    problems = []
    root = ET.fromstring(text)
    if root.tag != 'policy' or root.get('version') != '0.2.0':
        problems.append(f'root <{root.tag} version={root.get("version")!r}>: not a 0.2.0 policy')
    if [c.tag for c in root] != ['enclaves']:
        problems.append(f'<policy> holds {[c.tag for c in root]}, not one <enclaves>')
    # sros2's generate_artifacts takes the path of every child of <enclaves>: a comment there
    # would be an enclave without a path (lxml keeps comments; this parser must be told to)
    with_comments = ET.fromstring(text, ET.XMLParser(target=ET.TreeBuilder(insert_comments=True)))
    for enclaves in with_comments.iter('enclaves'):
        if any(c.tag != 'enclave' for c in enclaves):
            problems.append('<enclaves> holds something other than <enclave> (a comment?)')
    paths, profiles = set(), set()
    for enclave in root.iter('enclave'):
        path = enclave.get('path') or ''
        if not path.startswith('/') or path in paths:
            problems.append(f'enclave path {path!r}: not absolute, or repeated')
        paths.add(path)
        if len(enclave) == 0 or any(c.tag != 'profiles' for c in enclave):
            problems.append(f'{path}: an enclave holds <profiles> only')
        for profs in enclave:
            if not any(c.tag == 'profile' for c in profs) or any(
                    c.tag not in ('profile', 'metadata') for c in profs):
                problems.append(f'{path}: <profiles> holds one or more <profile>, then metadata')
            for prof in profs.findall('profile'):
                node, ns = prof.get('node'), prof.get('ns')
                if not node or not ns or (path, node) in profiles:
                    problems.append(f'{path}: profile node={node!r} ns={ns!r}: missing or '
                                    'repeated')
                profiles.add((path, node))
                for group in prof:
                    problems += _group_problems(f'{path} {node}', group)
    return problems


def _group_problems(where: str, group) -> list:
    """Return the problems of one ``<topics>`` or ``<services>`` element of a profile."""
    if group.tag not in QUALIFIERS:
        return [f'{where}: <{group.tag}> (this test resolves topics and services only)']
    problems = []
    rules = {a: v for a, v in group.attrib.items() if a in QUALIFIERS[group.tag]}
    if not rules or any(v not in ('ALLOW', 'DENY') for v in rules.values()):
        problems.append(f'{where}: <{group.tag} {group.attrib}> needs an ALLOW or DENY of '
                        f'{QUALIFIERS[group.tag]}')
    for item in group:
        name = (item.text or '').strip()
        if item.tag != ITEM[group.tag] or not name:
            problems.append(f'{where}: <{item.tag}>{name}</{item.tag}> in <{group.tag}>')
        elif name.startswith('~') and not name.startswith('~/'):
            problems.append(f'{where}: {name!r}: permissions.xsl joins ~name to the node name '
                            'without a slash; write ~/name')
    return problems


def granted(grants, enclave: str, kind: str, name: str) -> bool:
    """Return whether ``enclave`` may ``kind`` the resolved ``name`` (DENY wins, as in sros2)."""
    def match(rule):
        return any(g.enclave == enclave and g.kind == kind and g.rule == rule
                   and fnmatch.fnmatchcase(name, g.resolved) for g in grants)
    return match('ALLOW') and not match('DENY')


def profile_enclave(grants, node: str) -> str:
    """Return the enclave of the profile of ``node``."""
    enclaves = {g.enclave for g in grants if g.node == node}
    assert len(enclaves) == 1, f'{node}: a profile in {sorted(enclaves) or "no enclave"}'
    return enclaves.pop()


# ---------------------------------------------------------------------------------- the graph
@dataclass
class Run:
    """One set of nodes started in their enclaves, and what the graph showed of them."""

    name: str
    namespace: str
    grants: list
    nodes: tuple                                        #: node names started
    domain: str                                         #: its ROS_DOMAIN_ID
    endpoints: dict = field(default_factory=dict)       #: node -> {kind: set of names}
    #: node -> {the graph's node name (bike_operator_<pid>: one per command) -> enclaves}
    enclaves: dict = field(default_factory=dict)
    logs: dict = field(default_factory=dict)            #: node -> log file


def _snapshot(probe, namespace, profiles):
    """
    Return the endpoints and enclaves of the graph's nodes, by the profile they match now.

    :param profiles: profile node names (fnmatch patterns: ``bike_operator_*``)
    :returns: ``{profile: {kind: names}}`` and ``{profile: {node name: set of enclaves}}``
    """
    endpoints, enclaves = {}, {}
    for name, ns, enclave in probe.get_node_names_and_namespaces_with_enclaves():
        profile = next((p for p in profiles if fnmatch.fnmatchcase(name, p)), None)
        if ns != namespace or profile is None:
            continue
        try:
            found = {'publish': probe.get_publisher_names_and_types_by_node(name, ns),
                     'subscribe': probe.get_subscriber_names_and_types_by_node(name, ns),
                     'reply': probe.get_service_names_and_types_by_node(name, ns),
                     'request': probe.get_client_names_and_types_by_node(name, ns)}
        except RuntimeError:        # rclpy's NodeNameNonExistentError: it left meanwhile
            continue
        mine = endpoints.setdefault(profile, {k: set() for k in KINDS})
        for kind, names_types in found.items():
            mine[kind] |= {t for t, _types in names_types}
        enclaves.setdefault(profile, {}).setdefault(name, set()).add(enclave)
    return endpoints, enclaves


def _sample(run, probe, names, done, timeout):
    """
    Sample the graph into ``run`` until ``done(seen)`` and nothing changed for :data:`SETTLE`.

    :param done: predicate of the endpoints seen so far (``{node: {kind: names}}``)
    """
    seen = {}
    last_change = time.monotonic()
    deadline = last_change + timeout
    while time.monotonic() < deadline:
        endpoints, enclaves = _snapshot(probe, run.namespace, names)
        for name, kinds in endpoints.items():
            mine = seen.setdefault(name, {k: set() for k in KINDS})
            for kind, topics in kinds.items():
                if not topics <= mine[kind]:
                    mine[kind] |= topics
                    last_change = time.monotonic()
            for node_name, seen_in in enclaves[name].items():
                run.enclaves.setdefault(name, {}).setdefault(node_name, set()).update(seen_in)
        if done(seen) and time.monotonic() - last_change >= SETTLE:
            break
        time.sleep(SAMPLE_PERIOD)
    for name, kinds in seen.items():
        mine = run.endpoints.setdefault(name, {k: set() for k in KINDS})
        for kind in KINDS:
            mine[kind] |= kinds[kind]


def _ros_args(run, node):
    """Return the ROS arguments of ``node`` in ``run``: its enclave and the namespace."""
    args = ['--ros-args', '--enclave', profile_enclave(run.grants, node)]
    if run.namespace != '/':
        args += ['-r', f'__ns:={run.namespace}']
    return args


def _controller_params():
    """Return ``-p auto_arm:=true`` when controller_node has that parameter, else nothing."""
    from moto_sim_node.runtime.parameters import CONTROLLER_PARAMETERS
    return ['-p', 'auto_arm:=true'] if any(p[0] == 'auto_arm' for p in CONTROLLER_PARAMETERS) \
        else []


def _operator_exists():
    return (REPO / 'moto_sim_node' / 'bike_operator.py').is_file()


def _start_operator(args, log, domain):
    """Start bike_operator in a process group of its own (as ``python -m`` its module)."""
    with open(log, 'w') as out:
        return subprocess.Popen([sys.executable, '-m', 'moto_sim_node.bike_operator', *args],
                                env=dict(ros_env(), ROS_DOMAIN_ID=domain), stdout=out,
                                stderr=subprocess.STDOUT, cwd=REPO, start_new_session=True)


@contextmanager
def _probe(domain):
    """Yield a node on ``domain`` that only reads the graph (no executor needed for that)."""
    context = Context()
    rclpy.init(context=context, domain_id=int(domain))
    node = None
    try:
        node = rclpy.create_node('sros2_policy_probe', context=context, enable_rosout=False,
                                 start_parameter_services=False)
        yield node
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def _run_graph(run, tmp):
    """Start the nodes of ``run``, sample the graph, then the operator's commands; stop all."""
    own = {'sim_node': [], 'controller_node': [], 'driver_emulator': [],
           'bag_recorder': ['-o', str(tmp / 'bag')]}
    params = {'sim_node': ['-p', 'mode:=lockstep', '-p', 'lockstep_min_subscribers:=100'],
              'controller_node': _controller_params(), 'driver_emulator': [],
              'bag_recorder': []}
    procs = {}
    with _probe(run.domain) as probe:
        try:
            _run_nodes(run, tmp, probe, procs, own, params)
        finally:
            for proc in procs.values():
                stop_group(proc)
    return run


def _run_nodes(run, tmp, probe, procs, own, params):
    """Start the nodes of ``run`` into ``procs``; sample; run the operator's commands."""
    for node in run.nodes:
        run.logs[node] = tmp / f'{node}.log'
        procs[node] = start_tool(node, *own[node], *_ros_args(run, node), *params[node],
                                 log=run.logs[node], new_session=True,
                                 env={'ROS_DOMAIN_ID': run.domain})

    def up(seen):
        # every node listed, with its own subscriptions and publications (the
        # controller creates its subscriptions last, after compiling its step)
        return all(seen.get(n, {}).get('subscribe') and seen[n].get('publish')
                   for n in run.nodes)

    _sample(run, probe, run.nodes, up, STARTUP_TIMEOUT)
    if _operator_exists():
        run.logs[OPERATOR] = tmp / 'bike_operator.log'
        for command in OPERATOR_COMMANDS:
            _run_operator(run, probe, command, False)
        # the recorder subscribes a topic at its next discovery poll
        _sample(run, probe, run.nodes, lambda seen: True, 1.0)
        stop_group(procs['controller_node'])
        _run_operator(run, probe, OPERATOR_WAITING, True)


def _run_operator(run, probe, command, until_exit):
    """
    Run one bike_operator command in ``run``, sampling the graph; append its output to its log.

    :param until_exit: sample until it exits; otherwise until its node has settled
    """
    log = run.logs[OPERATOR].with_name(f'bike_operator_{"_".join(command)}.log')
    op = _start_operator([*command, *_ros_args(run, OPERATOR)], log, run.domain)
    try:
        _sample(run, probe, (OPERATOR, *run.nodes),
                lambda seen: op.poll() is not None or (not until_exit and OPERATOR in seen),
                OPERATOR_TIMEOUT)
    finally:
        stop_group(op)
    with open(run.logs[OPERATOR], 'a') as f:
        f.write(f'$ bike_operator {" ".join(command)} (exit {op.returncode})\n'
                f'{log.read_text()}')


RUN_NODES = {'sim': ('/', ('sim_node', 'controller_node', 'bag_recorder')),
             'bench': (BIKE_NS, ('driver_emulator', 'controller_node', 'bag_recorder'))}


@pytest.fixture(scope='module')
def runs(tmp_path_factory, spare_ros_domain):
    """Make the two runs of :data:`RUN_NODES` at the same time, on two domains; by name."""
    text = POLICY.read_text()
    domains = dict(zip(RUN_NODES, (os.environ['ROS_DOMAIN_ID'], spare_ros_domain)))
    assert len(set(domains.values())) == 2, domains
    with ThreadPoolExecutor(len(RUN_NODES)) as pool:
        futures = {}
        for name, (namespace, nodes) in RUN_NODES.items():
            policy = text if namespace == '/' else bike_policy(text, namespace)
            futures[name] = pool.submit(
                _run_graph, Run(name, namespace, parse_policy(policy), nodes, domains[name]),
                tmp_path_factory.mktemp(f'sros2_{name}'))
        # every process of both runs is stopped when each future is done
        return {name: future.result() for name, future in futures.items()}


def _tail(path, lines=15):
    try:
        return '\n'.join(path.read_text().splitlines()[-lines:])
    except OSError:
        return '(no log)'


# ---------------------------------------------------------------------------------- the tests
def test_policy_structure():
    """The policy has sros2's 0.2.0 structure, and names this test can resolve."""
    text = POLICY.read_text()
    assert structure_problems(text) == []
    assert structure_problems(bike_policy(text, BIKE_NS)) == []
    grants = parse_policy(text)
    assert {g.rule for g in grants} == {'ALLOW'}
    # one enclave per role; every profile node belongs to exactly one enclave
    assert {g.enclave for g in grants} == {'/moto/controller', '/moto/sim', '/moto/drivers',
                                           '/moto/operator', '/moto/recorder'}
    for node in {g.node for g in grants}:
        profile_enclave(grants, node)


@pytest.mark.parametrize('namespace', ['/', BIKE_NS])
def test_sros2_accepts_policy(tmp_path, namespace):
    """On a full Jazzy install: sros2 loads the policy and makes valid DDS permissions of it."""
    policy = pytest.importorskip('sros2.policy')
    etree = pytest.importorskip('lxml.etree')
    path = tmp_path / 'policy.xml'
    text = POLICY.read_text()
    path.write_text(text if namespace == '/' else bike_policy(text, namespace))
    tree = policy.load_policy(path)           # validates against sros2's policy.xsd
    xsl = etree.XSLT(etree.parse(str(policy.get_transport_template('dds', 'permissions.xsl'))))
    xsd = etree.XMLSchema(etree.parse(str(policy.get_transport_schema('dds', 'permissions.xsd'))))
    for enclave in tree.find('enclaves'):     # as generate_artifacts walks it
        element = etree.Element('policy')
        etree.SubElement(element, 'enclaves').append(
            etree.fromstring(etree.tostring(enclave)))
        xsd.assertValid(xsl(element))


@pytest.mark.parametrize('namespace', ['/', BIKE_NS])
def test_safety_rules(namespace):
    """Only the controller drives and serves arming; only the operator arms and e-stops."""
    text = POLICY.read_text()
    grants = parse_policy(text if namespace == '/' else bike_policy(text, namespace))
    prefix = '' if namespace == '/' else namespace
    enclaves = sorted({g.enclave for g in grants})
    for (kind, name), only in SAFETY.items():
        allowed = [e for e in enclaves if granted(grants, e, kind, prefix + name)]
        assert allowed == [prefix + only], f'{kind} {prefix + name}: allowed to {allowed}'


def test_listed_exceptions_are_grants():
    """Every DELIBERATE and DELIBERATE_PROFILES entry names a grant of the policy."""
    grants = parse_policy(POLICY.read_text())
    assert set(DELIBERATE) <= {g.key for g in grants}
    assert set(DELIBERATE_PROFILES) <= {(g.enclave, g.node) for g in grants}


def test_bike_policy_resolves_in_the_namespace():
    """Under the rewritten policy, relative and private names move; absolute ones stay."""
    grants = {g.key: g for g in parse_policy(bike_policy(POLICY.read_text(), BIKE_NS))}
    sim = '/bike1/moto/sim'
    assert grants[(sim, 'sim_node', 'publish', 'imu/data')].resolved == '/bike1/imu/data'
    assert grants[(sim, 'sim_node', 'reply', '~/reset')].resolved == '/bike1/sim_node/reset'
    assert grants[(sim, 'sim_node', 'publish', '/clock')].resolved == '/clock'


CASES = [(run, node) for run, (_ns, nodes) in RUN_NODES.items()
         for node in (*nodes, OPERATOR)]


@pytest.mark.parametrize('run_name,node', CASES, ids=[f'{r}-{n}' for r, n in CASES])
def test_endpoints_granted(runs, run_name, node):
    """The node runs in its enclave, and its enclave grants every endpoint it creates."""
    if node == OPERATOR and not _operator_exists():
        pytest.skip('moto_sim_node/bike_operator.py does not exist yet')
    run = runs[run_name]
    enclave = profile_enclave(run.grants, node)
    log = run.logs.get(node)
    assert node in run.endpoints, (
        f'{node} never appeared in {run.namespace}; its log:\n{_tail(log) if log else ""}')
    # each process (a bike_operator command is one) was listed in its enclave, and in no
    # other; '' is the graph not knowing it yet: a node's entry can arrive before its
    # participant's enclave (two discovery paths), or outlive it at exit. A process started
    # without its enclave is listed as '' only, and fails here
    ran = run.enclaves[node]
    assert ran and all(seen - {''} == {enclave} for seen in ran.values()), \
        f'{node} ran in {ran}'
    refused = [f'{kind} {name}' for kind in KINDS for name in sorted(run.endpoints[node][kind])
               if not granted(run.grants, enclave, kind, name)]
    assert refused == [], f'{node} in {enclave} creates endpoints the policy does not grant'


PROFILES = sorted({(g.enclave, g.node) for g in parse_policy(POLICY.read_text())})


@pytest.mark.parametrize('enclave,node', PROFILES, ids=[f'{e}:{n}' for e, n in PROFILES])
def test_grants_used(runs, enclave, node):
    """Every grant of the profile is used by its node in one of the runs (no stale grants)."""
    if (enclave, node) in DELIBERATE_PROFILES:
        pytest.skip(DELIBERATE_PROFILES[(enclave, node)])
    if node == OPERATOR and not _operator_exists():
        pytest.skip('moto_sim_node/bike_operator.py does not exist yet')
    started = [run for run in runs.values() if node in run.endpoints]
    assert started, f'{node} ran in no run'
    stale = []
    for grant in parse_policy(POLICY.read_text()):
        if (grant.enclave, grant.node) != (enclave, node) or grant.key in DELIBERATE:
            continue
        used = False
        for run in started:         # the same grant in the run's policy (its namespace)
            mine = next(g for g in run.grants
                        if g.node == node and (g.kind, g.name) == (grant.kind, grant.name))
            used |= any(fnmatch.fnmatchcase(name, mine.resolved)
                        for name in run.endpoints[node][grant.kind])
        if not used:
            stale.append(f'{grant.kind} {grant.name}')
    assert stale == [], f'{node}: granted in {enclave} but created in no run'
