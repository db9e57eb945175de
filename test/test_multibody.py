"""
Physics checks of the multibody plant (Nehaoua et al. 2013): mass matrix, energy, fall, loads.

Independent references: body velocities from finite differences of world positions and
orientations (not the Jacobians), the centre-of-mass theorem in free flight, energy
conservation of the conservative model, and the static moment balance of eq. (60).
"""

from dataclasses import replace

from moto_dynamics.multibody import model as mb
from moto_dynamics.multibody.params import load_multibody_params
import numpy as np
import pytest

S = mb.S


@pytest.fixture(scope='module')
def model():
    params, front, rear = load_multibody_params('nehaoua_2013')
    return params, front, rear


def _packed(model, **changes):
    params, front, rear = model
    return mb.pack(replace(params, **changes), front, rear)


def _world(x, p):
    """Return world CoM positions (6, 3) and orientations (6, 3, 3) of the bodies."""
    jv = np.zeros((6, 3, 11))
    jw = np.zeros((6, 3, 11))
    rot = np.zeros((6, 3, 3))
    pos = np.zeros((6, 3))
    ctc = np.zeros((2, 5, 3))
    sus = np.zeros(3)
    mb.kinematics(x[3], x[4], x[5], x[6], x[7], x[8], p, jv, jw, rot, pos, ctc, sus)
    c, s = np.cos(x[S.psi]), np.sin(x[S.psi])
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    world = pos @ rz.T + np.array([x[S.x], x[S.y], 0.0])
    return world, np.einsum('ij,bjk->bik', rz, rot)


def _random_state(rng, airborne=False):
    x = mb.initial_state(rng.uniform(0.0, 20.0))
    x[S.psi] = rng.uniform(-np.pi, np.pi)
    x[S.z] = 1.0 if airborne else rng.uniform(-0.02, 0.02)
    x[S.phi:S.mu + 1] = rng.uniform(-1.0, 1.0, 5) * np.array([0.5, 0.1, 0.4, 0.03, 0.1])
    x[S.v_x:S.zeta_r_dot + 1] = rng.normal(size=11) * np.array(
        [5.0, 1.0, 0.5, 0.3, 1.0, 0.5, 1.0, 0.2, 0.5, 30.0, 30.0])
    return x


def test_mass_matrix_symmetric_positive_definite(model):
    p, _, _ = _packed(model)
    rng = np.random.default_rng(1)
    for _ in range(50):
        m = mb.mass_matrix(_random_state(rng), p)
        np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12)
        assert np.linalg.eigvalsh(m).min() > 1e-3
        np.testing.assert_allclose(m[0, 0], 216.97, rtol=1e-12)  # total mass (Table 2)


def test_kinetic_energy_body_by_body(model):
    params = model[0]
    p, cf, cr = _packed(model)
    masses = mb.body_masses(params)
    inert = [np.array([[params.I_Gr_xx, 0, params.I_Gr_xz], [0, params.I_Gr_yy, 0],
                       [params.I_Gr_xz, 0, params.I_Gr_zz]]),
             np.diag([params.I_Gf_xx, params.I_Gf_yy, params.I_Gf_zz]), np.zeros((3, 3)),
             np.diag([params.I_Gs_xx, params.I_Gs_yy, params.I_Gs_zz]),
             np.diag([params.I_Rr_xx, params.I_Rr_yy, params.I_Rr_xx]),
             np.diag([params.I_Rf_xx, params.I_Rf_yy, params.I_Rf_xx])]
    rng = np.random.default_rng(2)
    h = 1e-6
    for _ in range(20):
        x = _random_state(rng)
        xd = mb.rhs(0.0, x, np.zeros(4), p, cf, cr)
        qd = np.zeros(mb.NX)
        qd[:11] = xd[:11]
        # the wheel spins enter the orientations only through rotations about the axles
        pp, rp = _world(x + h * qd, p)
        pm, rm = _world(x - h * qd, p)
        _, r0 = _world(x, p)
        t = 0.0
        for i in range(6):
            v = (pp[i] - pm[i]) / (2 * h)
            om = (rp[i] - rm[i]) / (2 * h) @ r0[i].T
            w = np.array([om[2, 1], om[0, 2], om[1, 0]])
            # spin about the wheel axle (not visible in the axisymmetric orientation)
            axle = r0[i][:, 1]
            if i == mb.BODY.Rr:
                w = w + x[S.zeta_r_dot] * axle
            if i == mb.BODY.Rf:
                w = w + x[S.zeta_f_dot] * axle
            iw = r0[i] @ inert[i] @ r0[i].T
            t += 0.5 * masses[i] * v @ v + 0.5 * w @ iw @ w
        np.testing.assert_allclose(mb.energy(x, p)[0], t, rtol=1e-7)


def test_free_drop_accelerates_at_g(model):
    # airborne, tumbling, suspensions oscillating: internal forces do not move the CoM
    p, cf, cr = _packed(model)
    params = model[0]
    masses = mb.body_masses(params)
    rng = np.random.default_rng(3)
    h = 1e-3
    for _ in range(5):
        x = _random_state(rng, airborne=True)
        xp, _, _ = mb.rk4_integrate(x, np.zeros(4), p, cf, cr, h, 1)
        xm, _, _ = mb.rk4_integrate(x, np.zeros(4), p, cf, cr, -h, 1)
        com = [masses @ _world(y, p)[0] / masses.sum() for y in (xm, x, xp)]
        acc = (com[2] - 2 * com[1] + com[0]) / h ** 2
        np.testing.assert_allclose(acc, [0.0, 0.0, -params.g], atol=2e-4)


@pytest.mark.parametrize('airborne', [True, False])
def test_energy_conserved_springs_only(model, airborne):
    # dampers, steer damper, tyre damping and tyre friction off: T + V is an invariant
    # (free flight without gravity: the paper's roll axis lies on the ground, so a long fall
    # makes roll and lateral motion nearly collinear; docs/multibody.md)
    p, cf, cr = _packed(model, c_f=0.0, c_r=0.0, C_delta=0.0, c_zf=0.0, c_zr=0.0,
                        friction=0.0, g=0.0 if airborne else model[0].g)
    if airborne:  # tumbling, all bodies moving relative to each other
        x = mb.initial_state(5.0, z=1.0, phi=0.1, phi_dot=0.02, theta_dot=0.1, delta_dot=0.2,
                             lam_f_dot=0.1, mu_dot=0.3, v_y=0.5, psi_dot=0.1)
    else:  # bouncing upright on a frictionless road at 5 m/s, tyres always in contact
        x = mb.initial_state(5.0, z=-0.005, z_dot=0.05, theta_dot=0.05)
    e0 = sum(mb.energy(x, p))
    x1, n, status = mb.rk4_integrate(x, np.zeros(4), p, cf, cr, 1e-3, 10000)
    assert status == 0 and n == 10000
    e1 = sum(mb.energy(x1, p))
    t0 = mb.energy(x, p)[0]
    assert abs(e1 - e0) < 1e-6 * max(t0, 1.0), (e0, e1)


def test_static_load_split_matches_eq60(model):
    params = model[0]
    p, cf, cr = _packed(model)
    plant = mb.MultibodyPlant(*model)
    plant.step(np.zeros(4), 4.0)
    out = plant.outputs()
    masses = mb.body_masses(params)
    weight = masses.sum() * params.g
    # in R_v, where the contact positions are given (v has crept while settling)
    pos = _world(plant.x, p)[0] - np.array([plant.x[S.x], plant.x[S.y], 0.0])
    x_g = masses @ pos[:, 0] / masses.sum()
    x_cf, x_cr = out['x_cf'], out['x_cr']
    wheelbase = x_cf - x_cr
    # eq. (60) with F_B = 0, corrected (docs/errata.md): the total CoG, F_zr = W - F_zf
    fzf = weight * (x_g - x_cr) / wheelbase
    np.testing.assert_allclose(out['Fz_f'], fzf, rtol=1e-6)
    np.testing.assert_allclose(out['Fz_r'], weight - fzf, rtol=1e-6)
    np.testing.assert_allclose(out['Fz_f'], 1085.53, atol=0.01)
    assert np.all(np.abs(out['dx'][11:22]) < 1e-3)
    # the printed (60) uses the rear body's x_Gr and gives F_zr > W (docs/errata.md)
    printed_fzr = weight * (wheelbase - params.x_Gr - params.x_Rr) / wheelbase
    assert printed_fzr > weight


def test_no_nan_at_standstill_and_after_a_fall(model):
    plant = mb.MultibodyPlant(*model, x0=mb.initial_state(0.0, phi=0.05))
    status = plant.step(np.zeros(4), 5.0)
    assert status in (0, 1)
    assert np.all(np.isfinite(plant.x))
