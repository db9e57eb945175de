"""
Linearised Whipple bicycle of the Meijaard, Papadopoulos, Ruina and Schwab (2007) benchmark.

J. P. Meijaard, J. M. Papadopoulos, A. Ruina, A. L. Schwab, "Linearized dynamics equations for
the balance and steer of a bicycle: a benchmark and review", Proc. R. Soc. A 463 (2007)
1955-1982, doi:10.1098/rspa.2007.1857. Table 1 of the paper gives the parameters, Table 2 the
resulting matrices and the stability speeds, Appendix A the formulas.

The model is the paper's linearised equations of motion for small motions about upright
straight running at forward speed ``v`` [m/s] (Sec. 5; entries in Appendix A)::

    M q'' + v C1 q' + (g K0 + v^2 K2) q = f,      q = (phi, delta),  f = (T_phi, T_delta)

with ``phi`` the rear-frame roll (lean) angle [rad], positive to the right (the paper's axes
are x forward, y right, z down, as SAE), and ``delta`` the steer angle [rad]; ``T_phi``
[N m] an applied roll (lean) torque and ``T_delta`` [N m] the steer torque between the rear
frame and the front assembly. Units: ``M`` [kg m^2], ``C1`` [kg m] (times v: N m s),
``K0`` [kg m] (times g: N m), ``K2`` [kg] (times v^2: N m).

:func:`benchmark_matrices` follows Appendix A step by step: the total-system mass
properties (``m_T, x_T, z_T, I_Txx, I_Txz, I_Tzz``), the front assembly's (``m_A, x_A, z_A,
I_Axx, I_Axz, I_Azz``), the steer-axis projections (``u_A, I_All, I_Alx, I_Alz``), ``mu``,
the gyrostatic coefficients ``S_R, S_F, S_T`` and the static moment ``S_A``, then the matrix
entries.

The first-order form (:func:`state_derivative`) has state ``x = (phi, delta, phi_dot,
delta_dot)`` [rad, rad, rad/s, rad/s] and input ``u = (T_phi, T_delta)`` [N m]. It accepts
complex arrays, so a complex-step Jacobian of it is exact.

Published values (Table 2 of the paper, 14-digit): :data:`PUBLISHED_MATRICES`,
:data:`WEAVE_SPEED` and :data:`CAPSIZE_SPEED`.
"""

from dataclasses import dataclass, field
import math
from typing import Any, Dict, Tuple

import numpy as np

__all__ = ['BenchmarkParameters', 'BENCHMARK', 'BenchmarkMatrices', 'benchmark_matrices',
           'state_matrix', 'state_derivative', 'PUBLISHED_MATRICES', 'WEAVE_SPEED',
           'CAPSIZE_SPEED']

#: Weave (oscillatory) stability speed [m/s], Table 2 of Meijaard et al. (2007).
WEAVE_SPEED = 4.29238253634111
#: Capsize (real) stability speed [m/s], Table 2 of Meijaard et al. (2007).
CAPSIZE_SPEED = 6.02426201538837

#: The matrices of Table 2 of Meijaard et al. (2007) for the benchmark parameters.
PUBLISHED_MATRICES = {
    'M': np.array([[80.81722, 2.31941332208709],
                   [2.31941332208709, 0.29784188199686]]),
    'C1': np.array([[0.0, 33.86641391492494],
                    [-0.85035641456978, 1.68540397397560]]),
    'K0': np.array([[-80.95, -2.59951685249872],
                    [-2.59951685249872, -0.80329488458618]]),
    'K2': np.array([[0.0, 76.59734589573222],
                    [0.0, 2.65431523794604]]),
}


def _p(default: Any, unit: str, symbol: str, doc: str) -> Any:
    """Return a dataclass field carrying its unit, the paper's symbol and its meaning."""
    return field(default=default, metadata={'unit': unit, 'symbol': symbol, 'doc': doc})


def _inertia(ixx: float, iyy: float, izz: float, ixz: float) -> Tuple[Tuple[float, ...], ...]:
    """Return a symmetric 3x3 inertia (as nested tuples, so the dataclass stays hashable)."""
    return ((ixx, 0.0, ixz), (0.0, iyy, 0.0), (ixz, 0.0, izz))


@dataclass(frozen=True)
class BenchmarkParameters:
    """
    The parameters of the benchmark bicycle (Table 1 of Meijaard et al. 2007).

    Body-fixed axes at the rear contact point, x forward, y right, z down (upright reference
    configuration); centres of mass ``(x, z)``; inertias about each body's centre of mass in
    those axes. Defaults are the benchmark values.
    """

    w: float = _p(1.02, 'm', 'w', 'wheelbase')
    c: float = _p(0.08, 'm', 'c', 'trail')
    lam: float = _p(math.pi / 10.0, 'rad', 'lambda', 'steer-axis tilt (pi/2 - head angle)')
    g: float = _p(9.81, 'm/s^2', 'g', 'gravity')
    # rear wheel R
    r_R: float = _p(0.3, 'm', 'r_R', 'rear wheel radius')
    m_R: float = _p(2.0, 'kg', 'm_R', 'rear wheel mass')
    I_Rxx: float = _p(0.0603, 'kg m^2', 'I_Rxx', 'rear wheel diametral inertia (= I_Rzz)')
    I_Ryy: float = _p(0.12, 'kg m^2', 'I_Ryy', 'rear wheel polar inertia')
    # rear body and frame B
    x_B: float = _p(0.3, 'm', 'x_B', 'rear body centre of mass, forward')
    z_B: float = _p(-0.9, 'm', 'z_B', 'rear body centre of mass, down (negative: above)')
    m_B: float = _p(85.0, 'kg', 'm_B', 'rear body mass')
    I_B: Tuple[Tuple[float, ...], ...] = _p(
        _inertia(9.2, 11.0, 2.8, 2.4), 'kg m^2', 'I_B',
        'rear body inertia about its centre of mass')
    # front handlebar and fork assembly H
    x_H: float = _p(0.9, 'm', 'x_H', 'front frame centre of mass, forward')
    z_H: float = _p(-0.7, 'm', 'z_H', 'front frame centre of mass, down')
    m_H: float = _p(4.0, 'kg', 'm_H', 'front frame mass')
    I_H: Tuple[Tuple[float, ...], ...] = _p(
        _inertia(0.05892, 0.06, 0.00708, -0.00756), 'kg m^2', 'I_H',
        'front frame inertia about its centre of mass')
    # front wheel F
    r_F: float = _p(0.35, 'm', 'r_F', 'front wheel radius')
    m_F: float = _p(3.0, 'kg', 'm_F', 'front wheel mass')
    I_Fxx: float = _p(0.1405, 'kg m^2', 'I_Fxx', 'front wheel diametral inertia (= I_Fzz)')
    I_Fyy: float = _p(0.28, 'kg m^2', 'I_Fyy', 'front wheel polar inertia')

    def __post_init__(self):
        """Check masses, radii and the inertias' symmetry and shape."""
        for name in ('w', 'r_R', 'r_F', 'm_R', 'm_B', 'm_H', 'm_F', 'g'):
            if not getattr(self, name) > 0.0:
                raise ValueError(f'BenchmarkParameters.{name} must be positive')
        for name in ('I_B', 'I_H'):
            inertia = np.asarray(getattr(self, name), dtype=float)
            if inertia.shape != (3, 3) or not np.allclose(inertia, inertia.T):
                raise ValueError(f'BenchmarkParameters.{name} must be a symmetric 3x3 inertia')
            if inertia[0, 1] != 0.0 or inertia[1, 2] != 0.0:
                raise ValueError(f'BenchmarkParameters.{name}: the model needs lateral symmetry '
                                 '(I_xy = I_yz = 0)')

    @classmethod
    def describe(cls) -> Dict[str, Dict[str, Any]]:
        """Return unit, symbol and meaning of every field."""
        return {f.name: dict(f.metadata) for f in cls.__dataclass_fields__.values()}


#: The benchmark bicycle of Table 1.
BENCHMARK = BenchmarkParameters()


@dataclass(frozen=True)
class BenchmarkMatrices:
    """
    Coefficient matrices of ``M q'' + v C1 q' + (g K0 + v^2 K2) q = f``, ``q = (phi, delta)``.

    ``M`` [kg m^2], ``C1`` [kg m], ``K0`` [kg m], ``K2`` [kg] (2x2 arrays, read-only).
    """

    M: np.ndarray
    C1: np.ndarray
    K0: np.ndarray
    K2: np.ndarray


def benchmark_matrices(par: BenchmarkParameters = BENCHMARK) -> BenchmarkMatrices:
    """
    Compute ``M, C1, K0, K2`` from the parameters with the formulas of Appendix A.

    Every intermediate below is one of the paper's named quantities (Appendix A).

    :param par: the bicycle's parameters (default: the benchmark).
    :returns: the four 2x2 coefficient matrices.
    """
    w, c, lam = par.w, par.c, par.lam  # g multiplies K0 in the equations; K0 has no g
    s_lam = math.sin(lam)
    c_lam = math.cos(lam)
    I_B = np.asarray(par.I_B, dtype=float)
    I_H = np.asarray(par.I_H, dtype=float)
    I_Bxx, I_Bxz, I_Bzz = I_B[0, 0], I_B[0, 2], I_B[2, 2]
    I_Hxx, I_Hxz, I_Hzz = I_H[0, 0], I_H[0, 2], I_H[2, 2]
    I_Rzz = par.I_Rxx  # axisymmetric wheels: the diametral inertias are equal
    I_Fzz = par.I_Fxx

    # --- total system: mass, centre of mass, inertia about the rear contact ---
    m_T = par.m_R + par.m_B + par.m_H + par.m_F
    x_T = (par.x_B * par.m_B + par.x_H * par.m_H + w * par.m_F) / m_T
    z_T = (-par.r_R * par.m_R + par.z_B * par.m_B + par.z_H * par.m_H
           - par.r_F * par.m_F) / m_T
    I_Txx = (par.I_Rxx + I_Bxx + I_Hxx + par.I_Fxx + par.m_R * par.r_R ** 2
             + par.m_B * par.z_B ** 2 + par.m_H * par.z_H ** 2 + par.m_F * par.r_F ** 2)
    I_Txz = (I_Bxz + I_Hxz - par.m_B * par.x_B * par.z_B - par.m_H * par.x_H * par.z_H
             + par.m_F * w * par.r_F)
    I_Tzz = (I_Rzz + I_Bzz + I_Hzz + I_Fzz + par.m_B * par.x_B ** 2
             + par.m_H * par.x_H ** 2 + par.m_F * w ** 2)

    # --- front assembly A = H + F, about its own centre of mass ---
    m_A = par.m_H + par.m_F
    x_A = (par.x_H * par.m_H + w * par.m_F) / m_A
    z_A = (par.z_H * par.m_H - par.r_F * par.m_F) / m_A
    I_Axx = (I_Hxx + par.I_Fxx + par.m_H * (par.z_H - z_A) ** 2
             + par.m_F * (par.r_F + z_A) ** 2)
    I_Axz = (I_Hxz - par.m_H * (par.x_H - x_A) * (par.z_H - z_A)
             + par.m_F * (w - x_A) * (par.r_F + z_A))
    I_Azz = I_Hzz + I_Fzz + par.m_H * (par.x_H - x_A) ** 2 + par.m_F * (w - x_A) ** 2

    # --- steer-axis quantities ---
    # u_A: perpendicular distance of A's centre of mass ahead of the steering axis
    u_A = (x_A - w - c) * c_lam - z_A * s_lam
    I_All = (m_A * u_A ** 2 + I_Axx * s_lam ** 2 + 2.0 * I_Axz * s_lam * c_lam
             + I_Azz * c_lam ** 2)
    I_Alx = -m_A * u_A * z_A + I_Axx * s_lam + I_Axz * c_lam
    I_Alz = m_A * u_A * x_A + I_Axz * s_lam + I_Azz * c_lam

    # --- trail ratio and gyrostatic coefficients ---
    mu = c / w * c_lam                      # trail over wheelbase, projected
    S_R = par.I_Ryy / par.r_R
    S_F = par.I_Fyy / par.r_F
    S_T = S_R + S_F
    S_A = m_A * u_A + mu * m_T * x_T        # static moment of the steer assembly

    # --- matrix entries ---
    M = np.array([[I_Txx, I_Alx + mu * I_Txz],
                  [I_Alx + mu * I_Txz, I_All + 2.0 * mu * I_Alz + mu ** 2 * I_Tzz]])
    K0 = np.array([[m_T * z_T, -S_A],
                   [-S_A, -S_A * s_lam]])
    K2 = np.array([[0.0, (S_T - m_T * z_T) * c_lam / w],
                   [0.0, (S_A + S_F * s_lam) * c_lam / w]])
    C1 = np.array([[0.0, mu * S_T + S_F * c_lam + I_Txz * c_lam / w - mu * m_T * z_T],
                   [-(mu * S_T + S_F * c_lam),
                    I_Alz * c_lam / w + mu * (S_A + I_Tzz * c_lam / w)]])
    for a in (M, C1, K0, K2):
        a.setflags(write=False)
    return BenchmarkMatrices(M=M, C1=C1, K0=K0, K2=K2)


def state_matrix(v: float, par: BenchmarkParameters = BENCHMARK) -> np.ndarray:
    """
    Return the 4x4 state matrix ``A(v)`` of ``x' = A x + B u`` (reference only).

    ``A = [[0, I], [-M^-1 (g K0 + v^2 K2), -v M^-1 C1]]``. The stability analysis does not use
    this closed form: it linearises :func:`state_derivative` numerically, and the tests compare
    the two.

    :param v: forward speed [m/s].
    :param par: the bicycle's parameters.
    """
    mats = benchmark_matrices(par)
    Minv = np.linalg.inv(mats.M)
    A = np.zeros((4, 4))
    A[0:2, 2:4] = np.eye(2)
    A[2:4, 0:2] = -Minv @ (par.g * mats.K0 + v * v * mats.K2)
    A[2:4, 2:4] = -v * Minv @ mats.C1
    return A


def state_derivative(x: np.ndarray, u: np.ndarray, v: float,
                     par: BenchmarkParameters = BENCHMARK,
                     mats: BenchmarkMatrices = None) -> np.ndarray:
    """
    Return ``x'`` of the linearised equations in first-order form (complex arrays work too).

    :param x: state ``(phi, delta, phi_dot, delta_dot)`` [rad, rad, rad/s, rad/s].
    :param u: input ``(T_phi, T_delta)`` [N m].
    :param v: forward speed [m/s].
    :param par: the bicycle's parameters.
    :param mats: precomputed :func:`benchmark_matrices` of ``par`` (computed if None).
    """
    if mats is None:
        mats = benchmark_matrices(par)
    x = np.asarray(x)
    q = x[0:2]
    qd = x[2:4]
    rhs = np.asarray(u) - v * (mats.C1 @ qd) - (par.g * mats.K0 + v * v * mats.K2) @ q
    qdd = np.linalg.solve(mats.M, rhs)
    return np.concatenate([qd, qdd])
