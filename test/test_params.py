"""Parameter sets: shipped YAMLs load, bad files fail with the key and the file named."""

import math

from moto_dynamics.errors import ParameterError
from moto_dynamics.params import config_dir, LagrangianParams, load_params
import pytest


def test_table1_matches_paper_with_swapped_columns():
    """Table 1 values, with k_gamma and k_phi read as cornering and camber stiffness."""
    p = load_params('table1_racing')
    assert p == LagrangianParams()
    assert (p.m, p.b, p.l, p.l_t, p.h, p.r) == (274.2, 0.81, 1.37, 0.15, 0.62, 0.3)
    assert math.isclose(p.xi, math.radians(26.1), rel_tol=1e-12)
    assert p.k_gamma == 23968.0 and p.k_phi == 1227.0
    # normalised stiffnesses: cornering ~15/rad, camber ~0.77/rad of load (its sources)
    assert 14.0 < p.k_gamma / p.F_z0 < 16.0
    assert 0.7 < p.k_phi / p.F_z0 < 0.8
    assert math.isclose(p.lam_gm, math.tan(math.radians(6.0)), rel_tol=1e-7)


def test_every_shipped_set_loads():
    """Each YAML in config/params is a valid parameter set with documented sources."""
    from moto_dynamics.multibody.params import load_multibody_params
    files = sorted((config_dir() / 'params').glob('*.yaml'))
    assert len(files) >= 2
    import yaml
    for f in files:
        data = yaml.safe_load(f.read_text())
        if 'front_tyre' in data:        # a multibody (Nehaoua et al.) set
            load_multibody_params(f)
        else:
            load_params(f)
        assert 'sources' in data, f


def test_pocket_bike_is_a_pocket_bike():
    """The pocket-bike set is in the 40-60 kg, 0.9-1.0 m wheelbase class."""
    p = load_params('pocket_bike')
    assert 40.0 <= p.m <= 60.0
    assert 0.9 <= p.l <= 1.0


@pytest.mark.parametrize('text,key,words', [
    ('m: 274.2\nfoo: 1.0\n', 'foo', 'unknown key'),
    ('m: heavy\n', 'm', 'expected a number'),
    ('m: -3.0\n', 'm', 'outside'),
    ('h: 0.0\n', 'h', 'outside'),
    ('alpha_s: 1.5\n', 'alpha_s', 'outside'),
    ('xi: {rad: 0.4}\n', 'xi', 'unknown unit'),
    ('b: 2.0\n', 'b', 'wheelbase'),
    ('m: .nan\n', 'm', 'finite'),
    ('m: true\n', 'm', 'expected a number'),
])
def test_bad_file_names_key_and_file(tmp_path, text, key, words):
    """A bad value fails with an error naming the key and the file."""
    f = tmp_path / 'bad.yaml'
    f.write_text(text)
    with pytest.raises(ParameterError) as info:
        load_params(f)
    msg = str(info.value)
    assert info.value.key == key
    assert str(f) in msg and repr(key) in msg and words in msg


def test_missing_and_malformed_files(tmp_path):
    """A missing file and a non-mapping file get clear errors."""
    with pytest.raises(ParameterError, match='not found'):
        load_params(tmp_path / 'nope.yaml')
    f = tmp_path / 'list.yaml'
    f.write_text('- 1\n- 2\n')
    with pytest.raises(ParameterError, match='mapping'):
        load_params(f)
    g = tmp_path / 'broken.yaml'
    g.write_text('m: [1, 2\n')
    with pytest.raises(ParameterError, match='YAML'):
        load_params(g)


def test_degrees_are_converted():
    """``{deg: x}`` converts with the named unit function."""
    from moto_dynamics.params import params_from_mapping
    p = params_from_mapping({'xi': {'deg': 30.0}})
    assert math.isclose(p.xi, math.pi / 6.0, rel_tol=1e-15)


def test_frozen():
    """Parameters cannot be mutated after validation."""
    p = LagrangianParams()
    with pytest.raises(Exception):
        p.m = 1.0  # type: ignore[misc]


# --- files by name or path, partial sets, per-unit-load stiffnesses, the shipped comments ---

MEASURED = 'm: 60.0\nl: 1.0\nb: 0.48\nh: 0.4\nr: 0.15\n'


def _pocket_text():
    return (config_dir() / 'params' / 'pocket_bike.yaml').read_text()


def test_a_set_by_path_expands_the_home_directory(tmp_path, monkeypatch):
    """``~/bikes/my.yaml`` is the file under $HOME, for both loaders."""
    from moto_dynamics.multibody.params import load_multibody_params
    monkeypatch.setenv('HOME', str(tmp_path))
    (tmp_path / 'bikes').mkdir()
    (tmp_path / 'bikes' / 'my.yaml').write_text(_pocket_text().replace('m: 50.0', 'm: 51.5'))
    assert load_params('~/bikes/my.yaml').m == 51.5
    mb = (config_dir() / 'params' / 'nehaoua_2013.yaml').read_text()
    (tmp_path / 'bikes' / 'mb.yaml').write_text(mb.replace('m_Gr: 165.13', 'm_Gr: 160.0'))
    assert load_multibody_params('~/bikes/mb.yaml')[0].m_Gr == 160.0


def test_names_are_shipped_sets_and_everything_else_is_a_path(tmp_path, monkeypatch):
    """No suffix and no slash: config/params; a relative path: the working directory or base."""
    from moto_dynamics.params import resolve_config_file
    monkeypatch.chdir(tmp_path)
    (tmp_path / 'pocket_bike').mkdir()     # a directory of that name does not shadow the set
    assert resolve_config_file('pocket_bike') == config_dir() / 'params' / 'pocket_bike.yaml'
    (tmp_path / 'my_bike.yaml').write_text(_pocket_text().replace('h: 0.35', 'h: 0.37'))
    assert load_params('my_bike.yaml').h == 0.37
    sub = tmp_path / 'sub'
    sub.mkdir()
    (sub / 'b.yaml').write_text(_pocket_text().replace('h: 0.35', 'h: 0.39'))
    assert load_params('b.yaml', base=sub).h == 0.39
    assert load_params(str(sub / 'b.yaml'), base=tmp_path / 'elsewhere').h == 0.39
    assert resolve_config_file('x/y', 'scenarios') == tmp_path / 'x' / 'y'


def test_a_missing_file_is_one_line_naming_the_path_tried(tmp_path, monkeypatch):
    """The path tried (``~`` expanded), on one line; a missing name lists the shipped sets."""
    monkeypatch.setenv('HOME', str(tmp_path))
    with pytest.raises(ParameterError) as info:
        load_params('~/bikes/none.yaml')
    msg = str(info.value)
    assert msg == f'{tmp_path}/bikes/none.yaml: parameter file not found'
    with pytest.raises(ParameterError) as info:
        load_params('pocket_bke')
    msg = str(info.value)
    assert '\n' not in msg and str(config_dir() / 'params' / 'pocket_bke.yaml') in msg
    assert 'pocket_bike' in msg and 'table1_racing' in msg


def _records(caplog):
    return [r for r in caplog.records if r.name == 'moto_dynamics.params']


def test_a_partial_set_is_completed_from_the_pocket_bike_with_one_warning(tmp_path, caplog):
    """m, l, b, h, r only: the rest is the pocket bike's, every key named in one warning."""
    from dataclasses import fields
    from moto_dynamics.params import PER_LOAD_KEYS, static_wheel_loads
    f = tmp_path / 'mine.yaml'
    f.write_text(MEASURED)
    caplog.set_level('WARNING', logger='moto_dynamics.params')
    p = load_params(f)
    pocket = load_params('pocket_bike')
    racing = LagrangianParams()
    assert (p.m, p.l, p.b, p.h, p.r) == (60.0, 1.0, 0.48, 0.4, 0.15)
    for fld in fields(LagrangianParams):
        if fld.name in ('m', 'l', 'b', 'h', 'r', 'F_z0', 'g') or fld.name in PER_LOAD_KEYS:
            continue
        assert getattr(p, fld.name) == getattr(pocket, fld.name), fld.name
    assert p.front_passive and p.l_t == pocket.l_t != racing.l_t
    # the stiffnesses are the pocket bike's per unit load, at this bike's static rear load
    assert p.F_z0 == pytest.approx(static_wheel_loads(60.0, 0.48, 1.0, p.g)[1], rel=1e-15)
    for k in PER_LOAD_KEYS:
        ratio = getattr(pocket, k) / pocket.F_z0
        assert getattr(p, k) / p.F_z0 == pytest.approx(ratio, rel=1e-14)
    recs = _records(caplog)
    assert len(recs) == 1
    msg = recs[0].getMessage()
    assert str(f) in msg and 'pocket' in msg and '\n' not in msg
    expected = [fld.name for fld in fields(LagrangianParams)
                if fld.name not in ('m', 'l', 'b', 'h', 'r', 'F_z0', 'g')]
    listed = msg.split(': ', 2)[2]
    for name in expected:
        assert name in listed.replace(',', ' ').split(), name
    assert recs[0].levelname == 'WARNING'
    load_params(f)                                  # the same file again: no second warning
    assert len(_records(caplog)) == 1


def test_complete_shipped_sets_load_without_a_warning(caplog):
    """Every shipped Lagrangian set gives every key: nothing is taken from elsewhere."""
    caplog.set_level('WARNING', logger='moto_dynamics.params')
    for name in ('pocket_bike', 'table1_racing', 'nehaoua_2013_eic'):
        load_params(name)
    assert _records(caplog) == []
    assert load_params('table1_racing') == LagrangianParams()


@pytest.mark.parametrize('drop', [('m',), ('h', 'r'), ('m', 'l', 'b', 'h', 'r')])
def test_a_set_without_the_measured_keys_is_refused_naming_them(tmp_path, drop):
    """Mass and geometry are not guessed: one line naming every missing key."""
    lines = [ln for ln in MEASURED.splitlines() if ln.split(':')[0] not in drop]
    f = tmp_path / 'part.yaml'
    f.write_text('\n'.join(lines + ['l_t: 0.05']) + '\n')
    with pytest.raises(ParameterError) as info:
        load_params(f)
    msg = str(info.value)
    assert '\n' not in msg and str(f) in msg
    assert f'missing {", ".join(drop)}:' in msg


def _per_load_text(with_fz0=True):
    text = _pocket_text()
    for key, per in (('k_lambda: 3675.0', 'k_lambda_per_N: 15.0'),
                     ('k_gamma: 2940.0', 'k_gamma_per_N: 12.0'),
                     ('k_phi: 196.0', 'k_phi_per_N: 0.8')):
        assert key in text
        text = text.replace(key, per)
    if not with_fz0:
        text = text.replace('F_z0: 245.0', '')
    return text


def test_per_unit_load_stiffness_loads_to_the_absolute_numbers(tmp_path, caplog):
    """The pocket bike's stiffnesses per unit load (15, 12, 0.8 at 245 N) are the same set."""
    from moto_control.envelope import load_envelope
    caplog.set_level('WARNING', logger='moto_dynamics.params')
    f = tmp_path / 'per_load.yaml'
    f.write_text(_per_load_text())
    assert load_params(f) == load_params('pocket_bike')
    assert load_envelope(str(f)).phi_cap == load_envelope('pocket_bike').phi_cap
    assert _records(caplog) == []


def test_per_unit_load_without_f_z0_is_at_the_static_rear_load(tmp_path):
    """No F_z0: the stiffnesses at the static rear load; per unit load they are unchanged."""
    from moto_dynamics.params import static_wheel_loads, stiffness_at_load
    f = tmp_path / 'per_load.yaml'
    f.write_text(_per_load_text(with_fz0=False))
    p, pocket = load_params(f), load_params('pocket_bike')
    front, rear = static_wheel_loads(p.m, p.b, p.l, p.g)
    assert front + rear == pytest.approx(p.m * p.g, rel=1e-15)
    assert front == pytest.approx(p.m * p.g * 0.45 / 0.95, rel=1e-15)
    assert p.F_z0 == rear and p.k_gamma == stiffness_at_load(12.0, rear)
    for k in ('k_lambda', 'k_gamma', 'k_phi'):
        ratio = getattr(pocket, k) / pocket.F_z0
        assert getattr(p, k) / p.F_z0 == pytest.approx(ratio, rel=1e-14)


@pytest.mark.parametrize('text,words', [
    ('k_gamma: 2940.0\nk_phi_per_N: 0.8\nF_z0: 245.0\n', 'not both'),
    ('k_gamma: 2940.0\nk_gamma_per_N: 12.0\nF_z0: 245.0\n', 'not both'),
    ('k_gamma: 2940.0\n', "parameter 'F_z0'"),
    ('k_gamma_per_N: -1.0\n', "parameter 'k_gamma_per_N'"),
    ('k_lambda_per_N: fast\n', "parameter 'k_lambda_per_N'"),
])
def test_bad_stiffness_forms_are_refused_in_one_line(tmp_path, text, words):
    """Both forms, an absolute stiffness without its load, a bad per-load value."""
    f = tmp_path / 'tyres.yaml'
    f.write_text(MEASURED + text)
    with pytest.raises(ParameterError) as info:
        load_params(f)
    msg = str(info.value)
    assert '\n' not in msg and str(f) in msg and words in msg


def _key_lines(path):
    """Yield ``(block, key, comment)`` of every ``key: value`` line of a YAML file."""
    import re
    block = None
    for line in path.read_text().splitlines():
        m = re.match(r'^( *)([A-Za-z_]\w*):\s*([^#]*?)\s*(?:#\s*(.*))?$', line)
        if not m:
            continue
        indent, key, value, comment = m.groups()
        if not indent:
            block = key
        if value and not value.startswith(('>', '"')):
            yield (block if indent else None), key, comment or ''


def test_every_key_of_every_shipped_set_says_its_meaning_and_unit():
    """Each parameter line carries a comment with its field's unit in brackets."""
    import re
    import yaml
    from dataclasses import fields
    from moto_dynamics.multibody.actuators import ActuatorParams
    from moto_dynamics.multibody.magic_formula import MF_DOC, MF_NAMES
    from moto_dynamics.multibody.params import MultibodyParams
    assert tuple(MF_DOC) == MF_NAMES

    def units(cls):
        return {f.name: 'true/false' if f.metadata.get('flag') else f.metadata['unit']
                for f in fields(cls)}

    lag, mb, act = units(LagrangianParams), units(MultibodyParams), units(ActuatorParams)
    mf = {k: u for k, (u, _) in MF_DOC.items()}
    checked = 0
    for path in sorted((config_dir() / 'params').glob('*.yaml')):
        data = yaml.safe_load(path.read_text())
        multibody = 'front_tyre' in data
        top = mb if multibody else lag
        params = [k for k in data if not k.startswith('_') and k not in ('name', 'sources')]
        seen = set()
        for block, key, comment in _key_lines(path):
            if block is None and key in top:
                unit = top[key]
            elif block in ('front_tyre', 'rear_tyre'):
                unit = mf[key]
            elif block == '_sim' and key in act:
                unit = act[key]
            else:
                continue
            words = re.sub(r'\[[^\]]*\]', '', comment).strip(' ;')
            assert f'[{unit}]' in comment and len(words) >= 8, (path.name, block, key, comment)
            seen.add((block, key))
            checked += 1
        # every parameter key of the file was found on a commented line
        assert {(None, k) for k in params if k not in ('front_tyre', 'rear_tyre')} <= seen, \
            path.name
        if multibody:
            for tyre in ('front_tyre', 'rear_tyre'):
                assert {(tyre, k) for k in data[tyre]} <= seen, (path.name, tyre)
    assert checked > 3 * 40 + 2 * (60 + 2 * len(MF_NAMES))
