"""
Check the piecewise-linear tyre force (29)-(31) and the coupled model (62)-(63).

The numbers of the coupled tests are those of Yi and Zhang, Sec. 5.1 (Fig. 12): k_x0 = 30000 N,
k_y0 = 24000 N, a_1 = -5/3, a_2 = -2, a_3 = 10; longitudinal lambda_sm0 = 0.15,
lambda_max = 0.5, alpha_x = 0.8; lateral lambda_gamma_m0 = 0.11, x_max = 1, alpha_y = 0.9.
"""

from moto_dynamics.lagrangian.model import evaluate, initial_state, OUT, S
from moto_dynamics.lagrangian.tyre import (coupled_lateral, coupled_longitudinal,
                                           piecewise_coeffs, piecewise_force)
from moto_dynamics.params import LagrangianParams
import numpy as np
import pytest

# Sec. 5.1 / Fig. 12
K_X0, K_Y0 = 30000.0, 24000.0
A_1, A_2, A_3 = -5.0 / 3.0, -2.0, 10.0
LAM_SM0, LAM_SMAX, ALPHA_X = 0.15, 0.5, 0.8
LAM_GM0, LAM_GMAX, ALPHA_Y = 0.11, 1.0, 0.9

SHAPES = [  # (k, x_m, x_max, alpha)
    (K_X0, LAM_SM0, LAM_SMAX, ALPHA_X),
    (K_Y0, LAM_GM0, LAM_GMAX, ALPHA_Y),
    (41504.0, 0.1, 0.3, 0.8),
    (1.0, 0.2, 0.25, 0.0),
    (500.0, 0.05, 2.0, 1.0),
]


def force(x, shape):
    """Evaluate the plant's piecewise force at ``x`` for a (k, x_m, x_max, alpha) shape."""
    return piecewise_force(x, *shape)


def printed_29(x, k, x_m, x_max, alpha):
    """Return F(x) = k (a_1 + a_2 x) with a_1, a_2 exactly as printed in (29), x >= 0."""
    if x <= x_m:
        a_1, a_2 = 0.0, 1.0
    else:
        a_1 = (x_max - x_m) * x_m / (x_max - x_m)   # printed: reduces to x_m
        a_2 = -(1.0 - alpha) * x_m / (x_max - x_m)
    return k * (a_1 + a_2 * x)


def printed_30(x, k, x_m, x_max, alpha):
    """Return (30)-(31) as printed: k [a_1 + a_2 sign(x) x] with the corrected a_1, a_2."""
    a_1, a_2 = piecewise_coeffs(abs(x), x_m, x_max, alpha)
    sign = 1.0 if x >= 0.0 else -1.0
    return k * (a_1 + a_2 * sign * x)


@pytest.mark.parametrize('shape', SHAPES)
def test_force_is_odd(shape):
    """Check F(-x) = -F(x) exactly at many x across all three branches."""
    xs = np.concatenate([np.linspace(0.0, 3.0 * shape[2], 601),
                         [shape[1], shape[2], 1e-12, 1e3]])
    for x in xs:
        assert force(-x, shape) == -force(x, shape)
    assert force(0.0, shape) == 0.0


@pytest.mark.parametrize('shape', SHAPES)
def test_force_is_continuous_at_the_breakpoints(shape):
    """Check left and right limits agree to 1e-9 k at x_m and x_max (both signs)."""
    k, x_m, x_max, _ = shape
    for x_b in (x_m, x_max):
        for sign in (1.0, -1.0):
            eps = 1e-12 * max(1.0, x_b)
            left = force(sign * (x_b - eps), shape)
            right = force(sign * (x_b + eps), shape)
            at = force(sign * x_b, shape)
            assert abs(right - left) <= 1e-9 * k
            assert abs(at - left) <= 1e-9 * k


@pytest.mark.parametrize('shape', SHAPES)
def test_peak_tail_and_slope(shape):
    """Check F(x_m) = k x_m, F = alpha k x_m at and beyond x_max, slope k below x_m."""
    k, x_m, x_max, alpha = shape
    f_m = k * x_m
    assert force(x_m, shape) == pytest.approx(f_m, rel=1e-12)
    assert force(-x_m, shape) == pytest.approx(-f_m, rel=1e-12)
    for x in np.linspace(x_max, 10.0 * x_max + 1.0, 50):
        assert force(x, shape) == pytest.approx(alpha * f_m, rel=1e-12, abs=1e-12 * k)
        assert force(-x, shape) == pytest.approx(-alpha * f_m, rel=1e-12, abs=1e-12 * k)
    for x in np.linspace(0.0, x_m, 40):
        assert force(x, shape) == pytest.approx(k * x, rel=1e-12, abs=1e-15 * k)
    # the falling branch is the straight line from (x_m, F_m) to (x_max, alpha F_m)
    slope = -(1.0 - alpha) * f_m / (x_max - x_m)
    for x in np.linspace(x_m, x_max, 30):
        assert force(x, shape) == pytest.approx(f_m + slope * (x - x_m), rel=1e-11,
                                                abs=1e-12 * k)


@pytest.mark.parametrize('shape', SHAPES)
def test_peak_is_the_maximum(shape):
    """Check |F| never exceeds k x_m and the maximum sits at x_m."""
    k, x_m, x_max, _ = shape
    xs = np.linspace(-3.0 * x_max, 3.0 * x_max, 6001)
    fs = np.array([force(x, shape) for x in xs])
    step = xs[1] - xs[0]
    assert np.max(np.abs(fs)) <= k * x_m * (1 + 1e-12)
    assert np.max(fs) == pytest.approx(k * x_m, rel=step / x_m)
    x_peak = xs[np.argmax(fs)]
    if shape[3] < 1.0:
        assert x_peak == pytest.approx(x_m, abs=step)
    else:  # alpha = 1: a plateau from x_m on
        assert x_m - step <= x_peak


def test_jit_and_python_agree():
    """Check the numba and plain-Python tyre functions give identical values."""
    for shape in SHAPES:
        for x in np.linspace(-2.0, 2.0, 41):
            assert force(x, shape) == piecewise_force.py_func(x, *shape)
    assert coupled_lateral(K_Y0, LAM_GM0, 0.07, A_2, A_3) == \
        coupled_lateral.py_func(K_Y0, LAM_GM0, 0.07, A_2, A_3)


def test_printed_29_is_discontinuous():
    """Show the printed a_1 of (29) reduces to x_m and makes F jump at x_m (erratum)."""
    k, x_m, x_max, alpha = K_X0, LAM_SM0, LAM_SMAX, ALPHA_X
    eps = 1e-12
    jump = printed_29(x_m + eps, k, x_m, x_max, alpha) - printed_29(x_m, k, x_m, x_max, alpha)
    expected = -k * (1.0 - alpha) * x_m**2 / (x_max - x_m)   # -385.7 N for Sec. 5.1
    assert jump == pytest.approx(expected, rel=1e-6)
    assert abs(jump) > 100.0
    # and it misses the stated tail value alpha F_m at x_max
    assert printed_29(x_max, k, x_m, x_max, alpha) != pytest.approx(alpha * k * x_m, rel=1e-3)
    # the corrected a_1 = x_m (x_max - alpha x_m) / (x_max - x_m) closes both gaps
    a_1, a_2 = piecewise_coeffs(x_m + eps, x_m, x_max, alpha)
    assert a_1 == pytest.approx(x_m * (x_max - alpha * x_m) / (x_max - x_m), rel=1e-14)
    assert k * (a_1 + a_2 * x_m) == pytest.approx(k * x_m, rel=1e-12)
    assert k * (a_1 + a_2 * x_max) == pytest.approx(alpha * k * x_m, rel=1e-12)


def test_printed_30_is_even_not_odd():
    """Show k [a_1 + a_2 sign(x) x] as printed in (30)-(31) is even in x (erratum)."""
    shape = (K_X0, LAM_SM0, LAM_SMAX, ALPHA_X)
    for x in (0.05, 0.2, 0.7):
        assert printed_30(-x, *shape) == pytest.approx(printed_30(x, *shape))
        assert printed_30(-x, *shape) != pytest.approx(-printed_30(x, *shape))
        assert force(-x, shape) == -force(x, shape)


# --------------------------------------------------------------------------------------------
# coupled model (62)-(63), Fig. 12
# --------------------------------------------------------------------------------------------
def longitudinal_curve(lam_g, lam_s):
    """Return F_x over lam_s for side-slip ratio lam_g (Fig. 12a)."""
    k_x, lam_sm = coupled_longitudinal(K_X0, LAM_SM0, lam_g, A_1)
    return np.array([piecewise_force(s, k_x, lam_sm, LAM_SMAX, ALPHA_X) for s in lam_s])


def lateral_curve(lam_s, lam_g):
    """Return F_y over lam_g for slip ratio lam_s (Fig. 12b); x_max = 1 as in Sec. 5.1."""
    k_y, lam_gm = coupled_lateral(K_Y0, LAM_GM0, lam_s, A_2, A_3)
    return np.array([piecewise_force(x, k_y, lam_gm, LAM_GMAX, ALPHA_Y) for x in lam_g])


def test_fig12a_peak_longitudinal_force_falls_with_side_slip():
    """Check the peak F_x decreases as |lambda_gamma| grows, at a fixed peak slip (62)."""
    lam_s = np.linspace(0.0, 1.0, 2001)
    peaks, where = [], []
    for lam_g in (0.0, 0.1, 0.2, 0.3, 0.45):
        for sign in (1.0, -1.0):
            f = longitudinal_curve(sign * lam_g, lam_s)
            if sign > 0:
                peaks.append(f.max())
                where.append(lam_s[f.argmax()])
            else:
                assert f.max() == pytest.approx(peaks[-1], rel=1e-12)   # even in lambda_gamma
        assert peaks[-1] == pytest.approx(K_X0 * LAM_SM0 * (1.0 + A_1 * lam_g), rel=1e-9)
    assert np.all(np.diff(peaks) < 0.0)
    assert np.allclose(where, LAM_SM0, atol=lam_s[1])
    assert peaks[0] == pytest.approx(4500.0)


def test_fig12b_lateral_peak_falls_and_moves_out_with_slip():
    """Check the peak F_y decreases with |lambda_s| while its slip moves out (63)."""
    lam_g = np.linspace(0.0, 1.2, 4801)
    peaks, where = [], []
    for lam_s in (0.0, 0.05, 0.1, 0.2, 0.3):
        for sign in (1.0, -1.0):
            f = lateral_curve(sign * lam_s, lam_g)
            if sign > 0:
                peaks.append(f.max())
                where.append(lam_g[f.argmax()])
            else:
                assert f.max() == pytest.approx(peaks[-1], rel=1e-12)   # traction = braking
        # F_ym = k_y lam_gm = k_y0 lam_gm0 (1 + a_2 lam_s): the (a_3 lam_s + 1) cancels
        assert peaks[-1] == pytest.approx(K_Y0 * LAM_GM0 * (1.0 + A_2 * lam_s), rel=1e-9)
        assert where[-1] == pytest.approx((A_3 * lam_s + 1.0) * LAM_GM0, abs=lam_g[1])
    assert np.all(np.diff(peaks) < 0.0)
    assert np.all(np.diff(where) > 0.0)
    assert peaks[0] == pytest.approx(2640.0)


def test_coupled_forces_are_continuous():
    """Check each Fig. 12 curve is continuous and the coupling is continuous through zero."""
    lam = np.linspace(-1.2, 1.2, 24001)
    step = lam[1] - lam[0]
    for c in (0.0, 0.1, 0.3):
        f_x = longitudinal_curve(c, lam)
        f_y = lateral_curve(c, lam)
        assert np.max(np.abs(np.diff(f_x))) <= K_X0 * step * 1.0001
        assert np.max(np.abs(np.diff(f_y))) <= K_Y0 * step * 1.0001
    for eps in (1e-9, 1e-12):
        k_p, _ = coupled_longitudinal(K_X0, LAM_SM0, eps, A_1)
        k_n, _ = coupled_longitudinal(K_X0, LAM_SM0, -eps, A_1)
        assert abs(k_p - K_X0) <= 2.0 * K_X0 * eps and k_p == k_n
        ky_p, gm_p = coupled_lateral(K_Y0, LAM_GM0, eps, A_2, A_3)
        ky_n, gm_n = coupled_lateral(K_Y0, LAM_GM0, -eps, A_2, A_3)
        assert abs(ky_p - K_Y0) <= 20.0 * K_Y0 * eps and ky_p == ky_n and gm_p == gm_n


def test_coupled_stiffness_floors_at_zero():
    """Check k_x and k_y stop at zero instead of changing sign at large coupling slip."""
    assert coupled_longitudinal(K_X0, LAM_SM0, 0.6, A_1)[0] == pytest.approx(0.0, abs=1e-9)
    assert coupled_longitudinal(K_X0, LAM_SM0, 0.9, A_1)[0] == 0.0
    assert coupled_lateral(K_Y0, LAM_GM0, 0.5, A_2, A_3)[0] == pytest.approx(0.0, abs=1e-9)
    assert coupled_lateral(K_Y0, LAM_GM0, -0.8, A_2, A_3)[0] == 0.0


def test_printed_62_63_need_absolute_slips():
    """Show (62)-(63) with signed slips: (63) has a pole at lambda_s = -1/a_3 (erratum)."""
    lam_s = -1.0 / A_3                      # -0.1: 10 % traction slip
    assert A_3 * lam_s + 1.0 == 0.0         # the printed k_y = k_y0 (a_2 l + 1)/(a_3 l + 1)
    k_y, lam_gm = coupled_lateral(K_Y0, LAM_GM0, lam_s, A_2, A_3)
    assert np.isfinite(k_y)
    assert (k_y, lam_gm) == coupled_lateral(K_Y0, LAM_GM0, -lam_s, A_2, A_3)
    # printed (62) with a negative side slip would raise the stiffness above k_x0
    assert K_X0 * (A_1 * -0.2 + 1.0) > K_X0
    assert coupled_longitudinal(K_X0, LAM_SM0, -0.2, A_1)[0] < K_X0


# --------------------------------------------------------------------------------------------
# the tyre inside the plant: signs and load dependence
# --------------------------------------------------------------------------------------------
def _plant_forces(params, lam_s_f=0.0, lam_s_r=0.0, **states):
    """
    Return evaluate()'s outputs for a straight upright state at 10 m/s.

    Longitudinal slips are set through the wheel speeds, lam_s = (v - r omega) / v (23);
    other keywords set states by name.
    """
    x = initial_state(params, v0=10.0)
    x[S.omega_f] = 10.0 * (1.0 - lam_s_f) / params.r
    x[S.omega_r] = 10.0 * (1.0 - lam_s_r) / params.r
    for name, value in states.items():
        x[S[name]] = value
    dx = np.empty(len(S))
    out = np.empty(len(OUT))
    evaluate(x, np.array([0.0, x[S.omega_f], x[S.omega_r]]), params.to_array(), dx, out)
    return out


def test_plant_tyre_signs_and_load_scaling():
    """Check braking slip pulls back, side slip and camber push along +y, F scales with F_z."""
    params = LagrangianParams(coupled=0.0)
    out = _plant_forces(params, lam_s_r=0.05, lam_s_f=0.02)
    k_r = params.k_lambda * out[OUT.F_rz] / params.F_z0
    k_f = params.k_lambda * out[OUT.F_fz] / params.F_z0
    assert out[OUT.F_rx] == pytest.approx(-k_r * 0.05, rel=1e-12)
    assert out[OUT.F_fx] == pytest.approx(-k_f * 0.02, rel=1e-12)
    out = _plant_forces(params, lam_s_r=-0.05)
    assert out[OUT.F_rx] > 0.0                        # traction slip drives forward
    out = _plant_forces(params, lam_g_r=0.03)
    k_g = params.k_gamma * out[OUT.F_rz] / params.F_z0
    assert out[OUT.F_ry] == pytest.approx(k_g * 0.03, rel=1e-12)
    out = _plant_forces(params, phi=0.2)
    k_phi = params.k_phi * out[OUT.F_rz] / params.F_z0
    assert out[OUT.F_ry] == pytest.approx(k_phi * np.tan(0.2), rel=1e-12)   # camber thrust
    out = _plant_forces(params, lam_g_r=0.03, a_Gx=3.0)   # more rear load, more force
    assert out[OUT.F_ry] > k_g * 0.03
