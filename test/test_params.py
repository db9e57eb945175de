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
    # normalised stiffnesses: cornering ~15/rad, camber ~0.77/rad of load (seed-notes)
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
        if 'front_tyre' in data:        # a multibody (seed 000) set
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
