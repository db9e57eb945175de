"""
Magic Formula (MF-MC) checks: stiffnesses at Fz0, symmetry, saturation, combined slip, lift.

Golden values: normalised cornering stiffness about 16.7 /rad (front) and 13.4 /rad (rear),
camber stiffness about 0.70 and 0.46 /rad at Fz0 (config/params/nehaoua_2013.yaml: the 2004 fit).
"""

from moto_dynamics.errors import ParameterError
from moto_dynamics.multibody.magic_formula import (camber_stiffness, cornering_stiffness, MF,
                                                   mf_forces, slip_rates)
from moto_dynamics.multibody.params import load_multibody_params, multibody_params_from_mapping
import numpy as np
import pytest


@pytest.fixture(scope='module')
def tyres():
    _, front, rear = load_multibody_params('nehaoua_2013')
    return front.to_array(), rear.to_array()


@pytest.mark.parametrize('which, k_alpha, k_gamma', [(0, 16.7, 0.70), (1, 13.4, 0.46)])
def test_stiffnesses_at_nominal_load(tyres, which, k_alpha, k_gamma):
    c = tyres[which]
    fz0 = c[MF.Fz0]
    np.testing.assert_allclose(cornering_stiffness(c, fz0) / fz0, k_alpha, atol=0.05)
    # ISO: leaning right (gamma > 0) pushes the tyre right (F_y < 0)
    np.testing.assert_allclose(camber_stiffness(c, fz0) / fz0, -k_gamma, atol=0.01)


def test_lateral_force_opposes_lateral_sliding(tyres):
    # eq. (53): alpha > 0 when the contact point moves right; the force must push left
    for c in tyres:
        assert mf_forces(0.0, 0.05, 0.0, c[MF.Fz0], c)[1] > 0.0
        # aligning moment turns the wheel toward its velocity (negative about z up)
        assert mf_forces(0.0, 0.05, 0.0, c[MF.Fz0], c)[2] < 0.0


def test_odd_and_even_symmetry(tyres):
    # F_y and M_z are odd under (alpha, gamma) -> (-alpha, -gamma) in pure side slip (the
    # combined-slip shift rBy3 is a fitted asymmetry), and even in kappa; F_x has the sign of
    # kappa (pEx4 makes it asymmetric in size).
    for c in tyres:
        fz = 1.2 * c[MF.Fz0]
        for a, g in [(0.03, 0.2), (0.2, -0.5), (0.0, 0.7)]:
            fp = mf_forces(0.0, a, g, fz, c)
            fm = mf_forces(0.0, -a, -g, fz, c)
            np.testing.assert_allclose(fm[1], -fp[1], rtol=1e-12, atol=1e-9)
            np.testing.assert_allclose(fm[2], -fp[2], rtol=1e-12, atol=1e-9)
            np.testing.assert_allclose(mf_forces(-0.05, a, g, fz, c)[1],
                                       mf_forces(0.05, a, g, fz, c)[1], rtol=1e-12)
        assert mf_forces(0.1, 0.0, 0.0, fz, c)[0] > 0.0 > mf_forces(-0.1, 0.0, 0.0, fz, c)[0]


def test_saturation_near_mu_fz(tyres):
    for c in tyres:
        fz = c[MF.Fz0]
        alphas = np.linspace(0.0, 0.6, 601)
        fy = np.array([mf_forces(0.0, a, 0.0, fz, c)[1] for a in alphas])
        # C_y < 1: the peak is D sin(C pi/2), approached from below at large alpha (E < 0)
        peak = c[MF.pDy1] * np.sin(c[MF.Cy] * np.pi / 2.0)
        np.testing.assert_allclose(fy.max() / fz, peak, rtol=0.02)
        assert 1.1 < fy.max() / fz < 1.3
        kappas = np.linspace(0.0, 0.6, 601)
        fx = np.array([mf_forces(k, 0.0, 0.0, fz, c)[0] for k in kappas])
        np.testing.assert_allclose(fx.max() / fz, c[MF.pDx1], rtol=1e-3)


def test_combined_slip_reduces_both_forces(tyres):
    for c in tyres:
        fz = c[MF.Fz0]
        fy = [abs(mf_forces(k, 0.05, 0.0, fz, c)[1]) for k in (0.0, 0.05, 0.1, 0.2)]
        fx = [abs(mf_forces(0.08, a, 0.0, fz, c)[0]) for a in (0.0, 0.05, 0.1, 0.2)]
        assert all(np.diff(fy) < 0.0) and all(np.diff(fx) < 0.0)


def test_continuous_in_slip_and_to_zero_at_lift(tyres):
    for c in tyres:
        fz = c[MF.Fz0]
        a = np.linspace(-0.3, 0.3, 2001)
        fy = np.array([mf_forces(0.02, ai, 0.3, fz, c)[1] for ai in a])
        # slope bounded by about twice the cornering stiffness: no jumps at alpha = 0
        assert np.max(np.abs(np.diff(fy))) < 2.0 * 16.7 * fz * (a[1] - a[0])
        small = mf_forces(0.1, 0.1, 0.3, 1e-2, c)
        assert max(abs(v) for v in small) < 1e-1
        assert mf_forces(0.1, 0.1, 0.3, 0.0, c) == (0.0, 0.0, 0.0)
        assert mf_forces(0.1, 0.1, 0.3, -5.0, c) == (0.0, 0.0, 0.0)


def test_relaxation_steady_state_is_eq53():
    # braking: V_c = 10 m/s, r zeta_dot = 9 m/s -> kappa = -(10 - 9)/10
    dk, da = slip_rates(-0.1, -0.02, 10.0, 1.0, 0.2, 9.0, 0.1, 0.2, 0.5)
    np.testing.assert_allclose([dk, da], [0.0, 0.0], atol=1e-12)
    # driving: denominator r zeta_dot (eq. 53's max)
    dk, _ = slip_rates(1.0 / 11.0, 0.0, 10.0, -1.0, 0.0, 11.0, 0.1, 0.2, 0.5)
    np.testing.assert_allclose(dk, 0.0, atol=1e-12)
    # standstill: finite rates (a carcass spring), no division by zero
    dk, da = slip_rates(0.0, 0.0, 0.0, 0.01, 0.01, 0.0, 0.1, 0.2, 0.5)
    assert np.isfinite(dk) and np.isfinite(da)


def test_bad_tyre_block_names_key_and_file():
    import yaml
    from moto_dynamics.params import config_dir
    data = yaml.safe_load((config_dir() / 'params' / 'nehaoua_2013.yaml').read_text())
    del data['front_tyre']['pKy3']
    with pytest.raises(ParameterError, match=r'front_tyre\.pKy3'):
        multibody_params_from_mapping(data, 'x.yaml')
    data = yaml.safe_load((config_dir() / 'params' / 'nehaoua_2013.yaml').read_text())
    data['m_Gr'] = -1.0
    with pytest.raises(ParameterError, match=r"x.yaml: parameter 'm_Gr'"):
        multibody_params_from_mapping(data, 'x.yaml')
