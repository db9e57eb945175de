"""
The robot model: shipped URDFs are the generated ones, parse, and carry the contract's joints.

ROS-free: :mod:`~moto_sim_node.msgs.robot_model`
and ``tools/make_urdf.py``. The URDF is parsed twice,
with xml.etree (names, types, axes, limits against the parameter set) and with yourdfpy, an
independent URDF library, whose forward kinematics must equal :func:`joint_transforms` (what
sim_node broadcasts on tf in place of a robot_state_publisher).
"""

import math
from pathlib import Path
import subprocess
import sys
import xml.etree.ElementTree as ET

from moto_dynamics.params import load_params
from moto_sim_node.msgs.robot_model import (axis_angle_quat, joint_transforms, JOINTS,
                                            quat_multiply, RobotGeometry, urdf)
import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / 'tools'))
import make_urdf  # noqa: E402,I100

SETS = ('table1_racing', 'pocket_bike')


def _geometry(name):
    return RobotGeometry.from_params(load_params(name), name)


def test_shipped_urdfs_equal_the_generated_ones():
    """urdf/*.urdf is exactly what tools/make_urdf.py writes now, for every Lagrangian set."""
    gen = make_urdf.generated()
    assert set(SETS) <= {Path(n).stem for n in gen}
    shipped = {p.name: p.read_text() for p in (REPO / 'urdf').glob('*.urdf')}
    assert shipped == gen
    res = subprocess.run([sys.executable, str(REPO / 'tools' / 'make_urdf.py'), '--check'],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr


@pytest.mark.parametrize('name', SETS)
def test_urdf_joints_axes_and_limits_are_the_contracts(name):
    """Joints steering (revolute, steer_max), front_wheel and rear_wheel (continuous, +y)."""
    p = load_params(name)
    g = _geometry(name)
    root = ET.fromstring(urdf(g))
    links = {e.get('name') for e in root.findall('link')}
    assert {'base_link', 'imu_link', 'steering_link', 'front_wheel_link',
            'rear_wheel_link'} == links
    joints = {e.get('name'): e for e in root.findall('joint')}
    assert set(JOINTS) <= set(joints)
    kinds = {n: joints[n].get('type') for n in JOINTS}
    assert kinds == {'steering': 'revolute', 'front_wheel': 'continuous',
                     'rear_wheel': 'continuous'}
    axis = {n: [float(c) for c in joints[n].find('axis').get('xyz').split()] for n in JOINTS}
    assert axis == {'steering': [0, 0, 1], 'front_wheel': [0, 1, 0], 'rear_wheel': [0, 1, 0]}
    lim = joints['steering'].find('limit')
    assert float(lim.get('upper')) == pytest.approx(p.steer_max, rel=1e-8)
    assert float(lim.get('lower')) == pytest.approx(-p.steer_max, rel=1e-8)
    assert float(lim.get('velocity')) == pytest.approx(p.steer_rate_max)
    imu = joints['imu_joint']
    assert imu.get('type') == 'fixed' and imu.find('child').get('link') == 'imu_link'
    assert [float(c) for c in imu.find('origin').get('xyz').split()] == pytest.approx(
        [p.imu_x, 0.0, p.imu_z])
    mass = float(root.find("link[@name='base_link']/inertial/mass").get('value'))
    assert mass == pytest.approx(p.m)


@pytest.mark.parametrize('name', SETS)
def test_geometry_wheelbase_trail_and_caster(name):
    """
    Zero steer: axles at (0, 0, r) and (l, 0, r).

    The steering axis meets the ground l_t ahead of C1 = (l, 0, 0), leaning back by xi.
    """
    p = load_params(name)
    g = _geometry(name)
    tf = {c: (np.array(xyz), q) for _, c, xyz, q in
          joint_transforms(g, dict.fromkeys(JOINTS, 0.0))}
    np.testing.assert_allclose(tf['rear_wheel_link'][0], [0.0, 0.0, p.r], atol=1e-12)
    o, q = tf['steering_link']
    axis = _rotate(q, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(axis, [-math.sin(p.xi), 0.0, math.cos(p.xi)], atol=1e-12)
    s = -o[2] / axis[2]                 # where the axis meets the ground
    np.testing.assert_allclose(o + s * axis, [p.l + p.l_t, 0.0, 0.0], atol=1e-12)
    front = o + _rotate(q, _front_offset(g))
    np.testing.assert_allclose(front, [p.l, 0.0, p.r], atol=1e-12)


def _front_offset(g):
    return np.array(g.front_wheel_origin())


def _rotate(q, v):
    qv = np.array([v[0], v[1], v[2], 0.0])
    qc = np.array([-q[0], -q[1], -q[2], q[3]])
    return quat_multiply(quat_multiply(q, qv), qc)[:3]


def test_joint_transforms_equal_yourdfpy_forward_kinematics(tmp_path):
    """The URDF loads and validates in yourdfpy, whose FK equals joint_transforms."""
    yourdfpy = pytest.importorskip('yourdfpy')
    g = _geometry('pocket_bike')
    path = tmp_path / 'bike.urdf'
    path.write_text(urdf(g))
    model = yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=True)
    assert model.validate()
    assert model.actuated_joint_names == list(JOINTS)
    cfg = {'steering': 0.3, 'front_wheel': 1.7, 'rear_wheel': -2.2}
    model.update_cfg(cfg)
    for parent, child, xyz, q in joint_transforms(g, cfg):
        expect = model.get_transform(child, parent)
        np.testing.assert_allclose(expect[:3, 3], xyz, atol=1e-9)
        np.testing.assert_allclose(expect[:3, :3], _matrix(q), atol=1e-9)


def _matrix(q):
    return np.column_stack([_rotate(q, e) for e in np.eye(3)])


def test_positive_steer_turns_the_front_wheel_left():
    """Steer > 0 (left turn): the front wheel's forward axis gets a +y (left) component."""
    g = _geometry('pocket_bike')
    tf = {c: q for _, c, _, q in joint_transforms(g, {'steering': 0.2, 'front_wheel': 0.0,
                                                      'rear_wheel': 0.0})}
    heading = _rotate(quat_multiply(tf['steering_link'], tf['front_wheel_link']), [1, 0, 0])
    assert heading[1] > 0.05
    # rear wheel: positive spin is rolling forward (about +y)
    q = axis_angle_quat([0, 1, 0], 0.5)
    assert _rotate(q, [0, 0, -1])[0] < 0.0       # the contact point moves backwards


def _make_urdf(*args, cwd=None, env=None):
    return subprocess.run([sys.executable, str(REPO / 'tools' / 'make_urdf.py'), *args],
                          capture_output=True, text=True, timeout=120, cwd=cwd, env=env)


def test_make_urdf_of_ones_own_set_by_path(tmp_path):
    """``make_urdf.py PATH [--out FILE]``: the URDF of that file, named after its stem."""
    import os
    text = (REPO / 'config' / 'params' / 'pocket_bike.yaml').read_text()
    (tmp_path / 'bikes').mkdir()
    bike = tmp_path / 'bikes' / 'my_bike.yaml'
    bike.write_text(text.replace('l: 0.95', 'l: 0.98').replace('r: 0.141', 'r: 0.15'))
    want = urdf(RobotGeometry.from_params(load_params(bike), 'my_bike'))
    assert 'moto_my_bike' in want and want != make_urdf.generated()['pocket_bike.urdf']
    env = {**os.environ, 'HOME': str(tmp_path)}
    res = _make_urdf('~/bikes/my_bike.yaml', '--out', '~/out.urdf', env=env)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / 'out.urdf').read_text() == want
    res = _make_urdf(str(bike), cwd=tmp_path)           # default: <stem>.urdf here
    assert res.returncode == 0 and (tmp_path / 'my_bike.urdf').read_text() == want
    res = _make_urdf(str(bike), '--out', '-')
    assert res.returncode == 0 and res.stdout == want
    ET.fromstring(want)


@pytest.mark.parametrize('args,words', [
    (['{tmp}/none.yaml'], '{tmp}/none.yaml: parameter file not found'),
    (['nehaoua_2013'], 'a multibody set'),
    (['{tmp}/part.yaml'], 'missing h, r'),
])
def test_make_urdf_refuses_a_bad_set_in_one_line(tmp_path, args, words):
    """A missing file, a multibody set, a set without its geometry: one line, exit 2."""
    (tmp_path / 'part.yaml').write_text('m: 50.0\nl: 1.0\nb: 0.5\n')
    res = _make_urdf(*[a.format(tmp=tmp_path) for a in args], cwd=tmp_path)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('make_urdf: error: '), res.stderr
    assert words.format(tmp=tmp_path) in lines[0] and 'Traceback' not in res.stderr
    assert not list(tmp_path.glob('*.urdf'))
