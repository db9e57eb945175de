"""
Linear stability of straight running: numeric Jacobians, eigenvalues vs speed, mode tracking.

A model is a callable ``f(x, u, v) -> x_dot`` (state ``x`` [n], input ``u`` [m], speed ``v``
[m/s], any units the model documents) together with an equilibrium family ``v -> (x_e, u_e)``
(:class:`StraightRunning`). The tool

1. linearises about each equilibrium, ``A(v) = df/dx (x_e(v), u_e(v), v)``, numerically:
   complex step (exact to rounding, for models that accept complex arrays) or central
   differences with per-state step control and one Richardson extrapolation
   (:func:`numeric_jacobian`);
2. optionally keeps a subset of the states, after checking that the dropped states leave the
   spectrum of the kept block unchanged (block-triangular structure, :func:`state_matrix`);
3. computes eigenvalues and eigenvectors on a speed grid and tracks each branch across speeds
   by predicted-eigenvalue distance plus eigenvector overlap, matched one-to-one
   (:func:`track_modes`, :func:`eigen_sweep`);
4. classifies branches (oscillatory or real, conjugate pairs grouped: :func:`mode_groups`)
   and finds the speeds where a tracked branch's real part changes sign by ``brentq`` on that
   branch, followed by continuation (:func:`stability_changes`);
5. plots real parts (solid) and imaginary parts (dashed) against speed (:func:`plot_sweep`,
   matplotlib's Agg backend, like Fig. 3 of Meijaard et al. 2007).

Two problems are built in: the Meijaard et al. (2007) benchmark bicycle
(:func:`benchmark_problem`, :mod:`moto_dynamics.stability.whipple_benchmark`) and the Lagrangian
plant's
lateral dynamics (:func:`lagrangian_problem`, :mod:`moto_dynamics.lagrangian.model`). Regenerate
the
figures of ``docs/stability.md`` with::

    .venv/bin/python -m moto_dynamics.stability.linear --benchmark --lagrangian --out docs/

Eigenvalues are in 1/s; a real part > 0 is an unstable mode.
"""

import argparse
from dataclasses import dataclass, replace
from pathlib import Path
import sys
from typing import Callable, Mapping, Optional, Sequence, Tuple

import numpy as np
from scipy.optimize import brentq, linear_sum_assignment

__all__ = ['StraightRunning', 'EigenSweep', 'StabilityChange', 'numeric_jacobian',
           'state_matrix', 'track_modes', 'eigen_sweep', 'is_oscillatory', 'mode_groups',
           'dominant_states', 'stability_changes', 'stable_intervals', 'plot_sweep',
           'benchmark_problem', 'lagrangian_problem', 'main']

Model = Callable[[np.ndarray, np.ndarray, float], np.ndarray]


@dataclass(frozen=True)
class StraightRunning:
    """
    A model ``f(x, u, v)`` and its straight-running equilibrium family.

    :param f: state derivative ``f(x, u, v) -> x_dot`` (pure; ``x`` and ``u`` 1-D arrays).
    :param equilibrium: ``v -> (x_e, u_e)``, the equilibrium at speed ``v`` [m/s]. Cyclic
        coordinates (position, heading) may grow along it; they must not feed back.
    :param state_names: name of each state of ``x``.
    :param states: indices of the states analysed (all if None); see :func:`state_matrix`.
    :param method: Jacobian method, ``'complex'`` (``f`` must accept complex ``x``) or
        ``'central'``.
    :param scale: typical magnitude of each state, sets the central-difference steps
        (1 for every state if None).
    :param name: a label for plots and reports.
    """

    f: Model
    equilibrium: Callable[[float], Tuple[np.ndarray, np.ndarray]]
    state_names: Tuple[str, ...]
    states: Optional[Tuple[int, ...]] = None
    method: str = 'central'
    scale: Optional[Tuple[float, ...]] = None
    name: str = ''

    def __post_init__(self):
        """Check the method and the state indices."""
        if self.method not in ('complex', 'central'):
            raise ValueError(f"method must be 'complex' or 'central', got {self.method!r}")
        n = len(self.state_names)
        if self.states is not None:
            s = tuple(int(i) for i in self.states)
            if len(set(s)) != len(s) or not all(0 <= i < n for i in s) or not s:
                raise ValueError(f'states must be distinct indices in [0, {n})')
            object.__setattr__(self, 'states', s)
        if self.scale is not None and len(self.scale) != n:
            raise ValueError('scale needs one entry per state')

    @property
    def kept_names(self) -> Tuple[str, ...]:
        """Names of the analysed states."""
        if self.states is None:
            return tuple(self.state_names)
        return tuple(self.state_names[i] for i in self.states)


@dataclass(frozen=True)
class EigenSweep:
    """
    Tracked eigenvalues over a speed grid.

    ``eigenvalues[k, j]`` [1/s] is branch ``j`` at ``speeds[k]`` [m/s]; ``eigenvectors[k, :, j]``
    its unit eigenvector over ``state_names``. A branch is continuous in speed; a conjugate
    pair is two branches.
    """

    speeds: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    state_names: Tuple[str, ...]
    name: str = ''


@dataclass(frozen=True)
class StabilityChange:
    """
    A speed where a tracked branch's real part changes sign.

    :param speed: the speed [m/s].
    :param branch: branch index in the :class:`EigenSweep`.
    :param oscillatory: True if the branch is complex there (a Hopf-type crossing).
    :param frequency: ``|Im lambda|`` at the crossing [rad/s].
    :param direction: +1 if the branch becomes unstable as speed rises, -1 if it becomes stable.
    :param residual: ``Re lambda`` at the returned speed [1/s].
    """

    speed: float
    branch: int
    oscillatory: bool
    frequency: float
    direction: int
    residual: float


# --------------------------------------------------------------------------- Jacobians

def numeric_jacobian(fun: Callable[[np.ndarray], np.ndarray], x0: np.ndarray,
                     method: str = 'central', scale: Optional[Sequence[float]] = None,
                     rel_step: Optional[float] = None,
                     return_error: bool = False):
    """
    Return the Jacobian ``d fun / dx`` at ``x0``.

    ``'complex'``: ``J[:, j] = Im fun(x0 + i h e_j) / h`` with ``h = 1e-30 s_j``, exact to
    rounding for analytic ``fun`` accepting complex input. ``'central'``: per-state step
    ``h_j = rel_step * max(|x0_j|, s_j)`` (made exactly representable), central differences at
    ``h_j`` and ``h_j / 2`` and one Richardson extrapolation, truncation error O(h^4); the
    default ``rel_step`` = eps^(1/5) balances that against rounding. The error estimate is the
    size of the Richardson correction.

    :param fun: ``x -> y`` (1-D arrays).
    :param x0: expansion point.
    :param method: ``'central'`` or ``'complex'``.
    :param scale: typical magnitude ``s_j`` of each state [state units] (default 1).
    :param rel_step: relative step of the central differences.
    :param return_error: also return an element-wise error estimate (central only; zeros for
        the complex step).
    :returns: ``J`` of shape ``(len(y), len(x0))``, or ``(J, err)``.
    """
    x0 = np.asarray(x0, dtype=float)
    n = x0.size
    s = np.ones(n) if scale is None else np.asarray(scale, dtype=float)
    if method == 'complex':
        h = 1e-30 * s
        cols = []
        for j in range(n):
            xc = x0.astype(complex)
            xc[j] += 1j * h[j]
            cols.append(np.imag(np.asarray(fun(xc))) / h[j])
        J = np.column_stack(cols)
        return (J, np.zeros_like(J)) if return_error else J
    if method != 'central':
        raise ValueError(f"method must be 'complex' or 'central', got {method!r}")
    if rel_step is None:
        rel_step = np.finfo(float).eps ** 0.2
    h = rel_step * np.maximum(np.abs(x0), s)
    h = (x0 + h) - x0  # exactly representable steps
    cols = []
    errs = []
    for j in range(n):
        d = []
        for hj in (h[j], 0.5 * h[j]):
            xp = x0.copy()
            xm = x0.copy()
            xp[j] += hj
            xm[j] -= hj
            d.append((np.asarray(fun(xp), dtype=float) - np.asarray(fun(xm), dtype=float))
                     / (2.0 * hj))
        corr = (d[1] - d[0]) / 3.0
        cols.append(d[1] + corr)
        errs.append(np.abs(corr))
    J = np.column_stack(cols)
    return (J, np.column_stack(errs)) if return_error else J


def _full_matrix(problem: StraightRunning, v: float) -> np.ndarray:
    """Return ``df/dx`` at the equilibrium of speed ``v`` over all states."""
    x_e, u_e = problem.equilibrium(v)
    x_e = np.asarray(x_e, dtype=float)
    u_e = np.asarray(u_e, dtype=float)
    return numeric_jacobian(lambda x: problem.f(x, u_e, v), x_e, problem.method,
                            problem.scale)


def state_matrix(problem: StraightRunning, v: float, tol: float = 1e-9) -> np.ndarray:
    """
    Return the state matrix of the analysed states at speed ``v`` [m/s].

    With ``problem.states`` set, the dropped states ``E`` split into ``E1`` (the kept states
    ``K`` do not depend on them: cyclic coordinates, decoupled subsystems) and ``E2`` (they do
    not depend on ``K`` or ``E1``: integrated references). Then ``A`` is block triangular in
    the order ``(E2, K, E1)`` and ``eig(A_KK)`` is a subset of ``eig(A)``. Any other structure
    raises ``ValueError``.

    :param problem: the model and its equilibria.
    :param v: speed [m/s].
    :param tol: entries below ``tol * max|A|`` count as zero.
    """
    A = _full_matrix(problem, v)
    if problem.states is None:
        return A
    K = np.array(problem.states)
    E = np.array([i for i in range(A.shape[0]) if i not in set(problem.states)], dtype=int)
    if E.size:
        zero = tol * max(np.abs(A).max(), 1.0)
        e1 = E[np.all(np.abs(A[np.ix_(K, E)]) <= zero, axis=0)]
        e2 = np.setdiff1d(E, e1)
        ok = True
        if e2.size:
            ok = (np.all(np.abs(A[np.ix_(e2, K)]) <= zero)
                  and (e1.size == 0 or np.all(np.abs(A[np.ix_(e2, e1)]) <= zero)))
        if not ok:
            bad = [problem.state_names[i] for i in e2]
            raise ValueError(f'{problem.name}: dropped states {bad} couple both ways with the '
                             f'kept states at v = {v} m/s; keep them')
    return A[np.ix_(K, K)]


# --------------------------------------------------------------------------- tracking

def _unit_columns(V: np.ndarray) -> np.ndarray:
    """Return ``V`` with unit-norm columns."""
    return V / np.maximum(np.linalg.norm(V, axis=0), 1e-300)


def _match(lam_pred: np.ndarray, vec_prev: np.ndarray, lam: np.ndarray, vec: np.ndarray,
           weight: float) -> np.ndarray:
    """
    Return ``perm`` so that ``lam[perm[j]]`` continues branch ``j``.

    Cost: eigenvalue distance to the prediction relative to the eigenvalues' size (floored at a
    fraction of the spectral radius) plus ``weight * (1 - |<v_prev, v>|)``.
    """
    radius = max(np.abs(lam_pred).max(), np.abs(lam).max(), 1e-12)
    size = np.maximum(np.maximum(np.abs(lam_pred)[:, None], np.abs(lam)[None, :]),
                      1e-3 * radius)
    cost = np.abs(lam_pred[:, None] - lam[None, :]) / size
    overlap = np.abs(vec_prev.conj().T @ vec)
    cost = cost + weight * (1.0 - np.clip(overlap, 0.0, 1.0))
    rows, cols = linear_sum_assignment(cost)
    perm = np.empty_like(cols)
    perm[rows] = cols
    return perm


def track_modes(speeds: np.ndarray, eigenvalues: Sequence[np.ndarray],
                eigenvectors: Sequence[np.ndarray],
                weight: float = 0.5) -> Tuple[np.ndarray, np.ndarray]:
    """
    Order the eigenpairs at each speed so that every column is one continuous branch.

    Branch ``j`` at speed ``k`` is matched to the eigenpair closest to its linear extrapolation
    from speeds ``k-2, k-1`` (relative distance), with eigenvector overlap as a second term
    (it separates branches whose eigenvalues pass close), one-to-one (Hungarian assignment).

    :param speeds: speed grid [m/s], monotonic.
    :param eigenvalues: per speed, the ``n`` eigenvalues in any order.
    :param eigenvectors: per speed, the matching ``n x n`` eigenvectors (columns).
    :param weight: weight of the eigenvector-overlap term.
    :returns: ``(lam, vec)`` of shapes ``(n_v, n)`` and ``(n_v, n, n)``, tracked.
    """
    speeds = np.asarray(speeds, dtype=float)
    lam_out = np.array([np.asarray(w, dtype=complex) for w in eigenvalues])
    vec_out = np.array([_unit_columns(np.asarray(V, dtype=complex)) for V in eigenvectors])
    for k in range(1, len(speeds)):
        if k >= 2 and speeds[k - 1] != speeds[k - 2]:
            ratio = (speeds[k] - speeds[k - 1]) / (speeds[k - 1] - speeds[k - 2])
            pred = lam_out[k - 1] + ratio * (lam_out[k - 1] - lam_out[k - 2])
        else:
            pred = lam_out[k - 1]
        perm = _match(pred, vec_out[k - 1], lam_out[k], vec_out[k], weight)
        lam_out[k] = lam_out[k][perm]
        vec_out[k] = vec_out[k][:, perm]
    return lam_out, vec_out


def _eig(A: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    w, V = np.linalg.eig(A)
    return w.astype(complex), _unit_columns(V.astype(complex))


def eigen_sweep(problem: StraightRunning, speeds: Sequence[float],
                weight: float = 0.5) -> EigenSweep:
    """
    Linearise at each speed, compute the eigenpairs and track the branches.

    :param problem: the model and its equilibria.
    :param speeds: speed grid [m/s], monotonic; a fine grid makes tracking reliable.
    :param weight: see :func:`track_modes`.
    """
    speeds = np.asarray(speeds, dtype=float)
    pairs = [_eig(state_matrix(problem, v)) for v in speeds]
    lam, vec = track_modes(speeds, [p[0] for p in pairs], [p[1] for p in pairs], weight)
    return EigenSweep(speeds=speeds, eigenvalues=lam, eigenvectors=vec,
                      state_names=problem.kept_names, name=problem.name)


# --------------------------------------------------------------------------- classification

def is_oscillatory(lam, rtol: float = 1e-7, atol: float = 1e-9):
    """
    Return True where ``lam`` is complex: ``|Im| > atol + rtol |lam|``.

    :param lam: eigenvalue(s) [1/s].
    :param rtol: relative tolerance.
    :param atol: absolute tolerance [1/s].
    """
    lam = np.asarray(lam, dtype=complex)
    return np.abs(lam.imag) > atol + rtol * np.abs(lam)


def mode_groups(sweep: EigenSweep, k: int, rtol: float = 1e-6) -> Tuple[Tuple[int, ...], ...]:
    """
    Group the branches at speed index ``k`` into modes: a conjugate pair is one mode.

    :param sweep: a tracked sweep.
    :param k: speed index.
    :param rtol: relative tolerance of the conjugate match.
    :returns: tuples of branch indices, real modes as 1-tuples, sorted by real part (desc).
    """
    lam = sweep.eigenvalues[k]
    left = list(range(lam.size))
    groups = []
    while left:
        j = left.pop(0)
        if is_oscillatory(lam[j]):
            dist = [abs(lam[i] - np.conj(lam[j])) for i in left]
            if dist and min(dist) <= rtol * max(abs(lam[j]), 1e-12) + 1e-9:
                groups.append((j, left.pop(int(np.argmin(dist)))))
                continue
        groups.append((j,))
    groups.sort(key=lambda g: -lam[g[0]].real)
    return tuple(groups)


def dominant_states(sweep: EigenSweep, k: int, j: int, n: int = 2,
                    rates: Optional[Mapping[str, str]] = None,
                    scale: Optional[Sequence[float]] = None) -> Tuple[str, ...]:
    """
    Return the names of the ``n`` largest eigenvector components of branch ``j`` at ``k``.

    Eigenvector components carry their states' units; ``scale`` makes them comparable (e.g.
    a lateral velocity divided by the speed is an angle), and ``rates`` folds each rate into
    its angle (``|rate| / |lambda|`` is the angle amplitude the rate implies).

    :param sweep: a tracked sweep.
    :param k: speed index.
    :param j: branch index.
    :param n: how many names.
    :param rates: ``{rate state: angle state}``, e.g. ``{'phi_dot': 'phi'}``.
    :param scale: divisor of each component (1 if None).
    """
    rates = dict(rates or {})
    mag = np.abs(sweep.eigenvectors[k, :, j])
    if scale is not None:
        mag = mag / np.asarray(scale, dtype=float)
    size = dict(zip(sweep.state_names, mag))
    lam = abs(sweep.eigenvalues[k, j])
    for rate, angle in rates.items():
        if rate in size and angle in size:
            size[angle] = max(size[angle], size.pop(rate) / max(lam, 1e-12))
    order = sorted(size, key=lambda nm: -size[nm])[:n]
    return tuple(order)


def _branch_eigenvalue(problem: StraightRunning, v: float, lam_ref: complex,
                       vec_ref: np.ndarray, weight: float) -> Tuple[complex, np.ndarray]:
    """Return the eigenpair at ``v`` that continues the branch ``(lam_ref, vec_ref)``."""
    w, V = _eig(state_matrix(problem, v))
    radius = max(np.abs(w).max(), abs(lam_ref), 1e-12)
    size = np.maximum(np.maximum(np.abs(w), abs(lam_ref)), 1e-3 * radius)
    cost = np.abs(w - lam_ref) / size + weight * (1.0 - np.abs(vec_ref.conj() @ V))
    j = int(np.argmin(cost))
    return w[j], V[:, j]


def stability_changes(problem: StraightRunning, sweep: EigenSweep, tol: float = 1e-8,
                      weight: float = 0.5, xtol: float = 1e-13) -> Tuple[StabilityChange, ...]:
    """
    Find every speed in the sweep's range where a tracked branch's real part changes sign.

    A branch's real part counts as zero while ``|Re| <= tol (1 + |lambda|)`` (structural zero
    eigenvalues do not produce spurious crossings). Each sign change between nonzero values
    brackets a root, refined by ``brentq`` on ``Re lambda_branch(v)``, where the branch is
    followed from the bracket's ends by :func:`_branch_eigenvalue` (linear interpolation as the
    reference). Of a conjugate pair only one branch is reported.

    :param problem: the model (re-linearised inside the brackets).
    :param sweep: its tracked sweep (from :func:`eigen_sweep`).
    :param tol: relative zero tolerance of the real parts.
    :param weight: eigenvector-overlap weight of the branch continuation.
    :param xtol: ``brentq`` speed tolerance [m/s].
    :returns: the changes, sorted by speed.
    """
    lam = sweep.eigenvalues
    v = sweep.speeds
    found = []
    for j in range(lam.shape[1]):
        re = lam[:, j].real
        sign = np.where(re > tol * (1 + np.abs(lam[:, j])), 1,
                        np.where(re < -tol * (1 + np.abs(lam[:, j])), -1, 0))
        nz = np.flatnonzero(sign)
        for a, b in zip(nz[:-1], nz[1:]):
            if sign[a] == sign[b]:
                continue
            va, vb = v[a], v[b]
            la, lb = lam[a, j], lam[b, j]
            vec_a, vec_b = sweep.eigenvectors[a, :, j], sweep.eigenvectors[b, :, j]

            def g(s, va=va, vb=vb, la=la, lb=lb, vec_a=vec_a, vec_b=vec_b):
                t = (s - va) / (vb - va)
                ref = la + t * (lb - la)
                vref = vec_a if t < 0.5 else vec_b
                return _branch_eigenvalue(problem, s, ref, vref, weight)[0].real

            speed = brentq(g, va, vb, xtol=xtol, rtol=4 * np.finfo(float).eps)
            t = (speed - va) / (vb - va)
            lam_c, _ = _branch_eigenvalue(problem, speed, la + t * (lb - la),
                                          vec_a if t < 0.5 else vec_b, weight)
            osc = bool(is_oscillatory(lam_c))
            found.append(StabilityChange(speed=float(speed), branch=j, oscillatory=osc,
                                         frequency=float(abs(lam_c.imag)),
                                         direction=int(sign[b]), residual=float(lam_c.real)))
    # one entry per conjugate pair: drop a change matching an earlier one (same speed, freq)
    unique = []
    for c in sorted(found, key=lambda c: (c.speed, c.branch)):
        if any(abs(c.speed - d.speed) <= 1e-9 * max(1.0, abs(c.speed))
               and c.oscillatory and d.oscillatory
               and abs(c.frequency - d.frequency) <= 1e-6 * max(1.0, c.frequency)
               for d in unique):
            continue
        unique.append(c)
    return tuple(unique)


def stable_intervals(sweep: EigenSweep, changes: Sequence[StabilityChange],
                     tol: float = 1e-8) -> Tuple[Tuple[float, float], ...]:
    """
    Return the speed intervals [m/s] where every real part is negative (asymptotic stability).

    The interval ends are the stability-change speeds; a sweep end closes an open interval.
    Structural zero eigenvalues (``|Re| <= tol (1 + |lambda|)``) make the system only
    marginally stable and exclude the whole range.

    :param sweep: the tracked sweep.
    :param changes: its stability changes.
    :param tol: relative zero tolerance of the real parts.
    """
    lam = sweep.eigenvalues
    v = sweep.speeds
    stable = np.all(lam.real < -tol * (1 + np.abs(lam)), axis=1)
    edges = sorted({v[0], v[-1], *[c.speed for c in changes if v[0] <= c.speed <= v[-1]]})
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = (v > lo) & (v < hi)
        if inside.any() and stable[inside].all():
            if out and out[-1][1] == lo:
                out[-1] = (out[-1][0], hi)
            else:
                out.append((float(lo), float(hi)))
    return tuple(out)


# --------------------------------------------------------------------------- plotting

def plot_sweep(sweep: EigenSweep, path, title: str = '', imag='same',
               changes: Sequence[StabilityChange] = (), ylim: Optional[Tuple[float, float]] = None,
               labels: Optional[dict] = None, dpi: int = 90) -> Path:
    """
    Plot real parts (solid) and ``Im > 0`` (dashed) of the tracked branches against speed.

    :param sweep: the tracked sweep.
    :param path: output file (PNG); its directory must exist.
    :param title: figure title.
    :param imag: ``'same'``: imaginary parts dashed on the same axes (as Fig. 3 of Meijaard
        et al. 2007); ``'separate'``: on a second panel [rad/s]; ``None``: not plotted.
    :param changes: stability changes to mark (dotted vertical lines, labelled).
    :param ylim: real-part axis limits [1/s] (auto if None).
    :param labels: optional ``{branch index: legend label}``.
    :param dpi: resolution of the saved figure.
    :returns: the written path.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    if imag not in ('same', 'separate', None):
        raise ValueError("imag must be 'same', 'separate' or None")
    labels = labels or {}
    v = sweep.speeds
    lam = sweep.eigenvalues
    if imag == 'separate':
        fig, (ax, ax_im) = plt.subplots(2, 1, figsize=(7.5, 6.4), sharex=True,
                                        gridspec_kw={'height_ratios': [3, 2]})
    else:
        fig, ax = plt.subplots(figsize=(7.5, 4.6))
        ax_im = ax if imag == 'same' else None
    colours = plt.rcParams['axes.prop_cycle'].by_key()['color']
    # a branch shares its colour with the branch it is conjugate to over most speeds (>= 5%)
    count = {}
    for k in range(len(v)):
        for grp in mode_groups(sweep, k):
            if len(grp) == 2:
                key = tuple(sorted(grp))
                count[key] = count.get(key, 0) + 1
    partner = {}
    for (i, j), c in sorted(count.items(), key=lambda kv: -kv[1]):
        if c >= 0.05 * len(v) and i not in partner and j not in partner:
            partner[i], partner[j] = j, i
    firsts = sorted({min(j, partner.get(j, j)) for j in range(lam.shape[1])},
                    key=lambda j: -lam[-1, j].real)
    colour_of = {j: colours[firsts.index(min(j, partner.get(j, j))) % len(colours)]
                 for j in range(lam.shape[1])}
    for j in range(lam.shape[1]):
        col = colour_of[j]
        ax.plot(v, lam[:, j].real, '-', color=col, lw=1.4, label=labels.get(j))
        if ax_im is not None and np.any(lam[:, j].imag > 1e-9):
            y = np.where(lam[:, j].imag > 1e-9, lam[:, j].imag, np.nan)
            ax_im.plot(v, y, '--', color=col, lw=1.0)
    ax.axhline(0.0, color='k', lw=0.6)
    for c in changes:
        for a in (ax, ax_im) if imag == 'separate' else (ax,):
            a.axvline(c.speed, color='0.4', lw=0.8, ls=':')
        kind = 'osc.' if c.oscillatory else 'real'
        ax.annotate(f'{c.speed:.4f} ({kind})', (c.speed, 1.0), xycoords=('data', 'axes fraction'),
                    rotation=90, va='top', ha='right', fontsize=7, color='0.3')
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.set_xlim(v[0], v[-1])
    if imag == 'separate':
        ax.set_ylabel('Re(eigenvalue) [1/s]')
        ax_im.set_ylabel('Im(eigenvalue) > 0 [rad/s]')
        ax_im.set_ylim(bottom=0.0)
        ax_im.grid(alpha=0.3)
        ax_im.set_xlabel('forward speed v [m/s]')
    else:
        ax.set_ylabel('eigenvalue [1/s]: Re solid, Im dashed' if imag else
                      'Re(eigenvalue) [1/s]')
        ax.set_xlabel('forward speed v [m/s]')
    ax.set_title(title or sweep.name, fontsize=10)
    if labels:
        ax.legend(fontsize=7, loc='lower left')
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------- built-in models

def benchmark_problem(par=None) -> StraightRunning:
    """
    Return the Meijaard et al. (2007) benchmark bicycle as a :class:`StraightRunning`.

    State ``(phi, delta, phi_dot, delta_dot)``, input ``(T_phi, T_delta)``; the equilibrium is
    zero at every speed. Linearised by complex step through
    :func:`moto_dynamics.stability.whipple_benchmark.state_derivative`.

    :param par: :class:`~moto_dynamics.stability.whipple_benchmark.BenchmarkParameters` (benchmark
        if
        None).
    """
    from . import whipple_benchmark as wb
    par = wb.BENCHMARK if par is None else par
    mats = wb.benchmark_matrices(par)

    def f(x, u, v):
        return wb.state_derivative(x, u, v, par, mats)

    def equilibrium(v):
        return np.zeros(4), np.zeros(2)

    return StraightRunning(f=f, equilibrium=equilibrium,
                           state_names=('phi', 'delta', 'phi_dot', 'delta_dot'),
                           method='complex', name='Meijaard et al. (2007) benchmark bicycle')


#: The Lagrangian plant's lateral states (:mod:`moto_dynamics.lagrangian.model`), the servo's
#: integrated reference excluded.
LAGRANGIAN_LATERAL = ('phi', 'phi_dot', 'v_ry', 'steer', 'steer_rate', 'lam_g_f', 'lam_g_r')


def _lagrangian_trim(params, p, v: float):
    """Return ``(x_e, u_e)``: upright, straight, rear wheel speed trimmed against drag."""
    from ..lagrangian.model import evaluate, initial_state, OUTPUT_NAMES, S, STATE_NAMES
    dx = np.empty(len(STATE_NAMES))
    out = np.empty(len(OUTPUT_NAMES))
    x = initial_state(params, v)
    # the front wheel is released (command above free rolling): it rolls freely
    u = np.array([0.0, params.omega_max, v / params.r])

    def accel(om_r):
        x[S.omega_r] = om_r
        u[2] = om_r
        evaluate(x, u, p, dx, out)
        return dx[S.v_rx]

    if v > 0.0 and params.C_d > 0.0:
        om0 = v / params.r
        hi = om0 * (1.0 + 0.5 * params.lam_sm)
        if accel(om0) < 0.0 < accel(hi):
            accel(brentq(accel, om0, hi, xtol=1e-13, rtol=1e-15))
    return x.copy(), u.copy()


def lagrangian_problem(params=None, lateral: bool = True, name: str = '') -> StraightRunning:
    """
    Return the Lagrangian plant about upright straight running as a :class:`StraightRunning`.

    Equilibrium at ``v``: :func:`moto_dynamics.lagrangian.model.initial_state` (upright, zero
    steer,
    ``v_rx = v``, wheel speeds ``v / r``), the rear wheel speed and its command trimmed so
    that the drive force balances drag (``v_rx_dot = 0``), steer-rate command zero, the front
    wheel released. The model is not complex-safe (numba), so the Jacobian is central
    differences. With ``lateral`` only :data:`LAGRANGIAN_LATERAL` is analysed: position,
    heading and the longitudinal states do not feed back into it at a symmetric equilibrium,
    and the steering servo's reference ``steer_ref`` is an input integrator that depends on no
    state (one zero eigenvalue; :func:`state_matrix` checks both).

    :param params: :class:`~moto_dynamics.params.LagrangianParams` (``table1_racing`` if
        None).
    :param lateral: analyse the lateral states only.
    :param name: label.
    """
    from ..lagrangian.model import evaluate, OUTPUT_NAMES, STATE_NAMES
    from ..params import load_params
    params = load_params('table1_racing') if params is None else params
    p = params.to_array()
    n_out = len(OUTPUT_NAMES)

    def f(x, u, v):
        dx = np.empty(len(STATE_NAMES))
        evaluate(np.ascontiguousarray(x, dtype=float), np.asarray(u, dtype=float), p, dx,
                 np.empty(n_out))
        return dx

    def equilibrium(v):
        return _lagrangian_trim(params, p, v)

    scale = tuple(1.0 if nm not in ('lam_g_f', 'lam_g_r') else 0.1 for nm in STATE_NAMES)
    states = tuple(STATE_NAMES.index(nm) for nm in LAGRANGIAN_LATERAL) if lateral else None
    return StraightRunning(f=f, equilibrium=equilibrium, state_names=tuple(STATE_NAMES),
                           states=states, method='central', scale=scale,
                           name=name or 'Lagrangian plant (lateral)')


# --------------------------------------------------------------------------- reports

def _describe(sweep: EigenSweep, changes: Sequence[StabilityChange]) -> str:
    lines = [f'# {sweep.name}, {sweep.speeds[0]:g}-{sweep.speeds[-1]:g} m/s']
    for c in changes:
        kind = 'oscillatory' if c.oscillatory else 'real'
        what = 'becomes unstable' if c.direction > 0 else 'becomes stable'
        lines.append(f'  branch {c.branch}: {kind} mode {what} at v = {c.speed:.14f} m/s '
                     f'(|Im| = {c.frequency:.6f} rad/s, Re = {c.residual:.1e} 1/s)')
    if not changes:
        lines.append('  no stability change in the range')
    for k in (0, len(sweep.speeds) // 2, len(sweep.speeds) - 1):
        lam = sweep.eigenvalues[k]
        txt = ', '.join(f'{z.real:.4g}{z.imag:+.4g}j' for z in sorted(lam, key=lambda z: -z.real))
        lines.append(f'  v = {sweep.speeds[k]:g} m/s: {txt}')
    return '\n'.join(lines)


def _benchmark_report(out: Path) -> str:
    from .whipple_benchmark import CAPSIZE_SPEED, WEAVE_SPEED
    prob = benchmark_problem()
    sweep = eigen_sweep(prob, np.linspace(0.0, 10.0, 1001))
    changes = stability_changes(prob, sweep)
    weave = [c for c in changes if c.oscillatory]
    capsize = [c for c in changes if not c.oscillatory]
    labels = {}
    k5 = int(np.argmin(np.abs(sweep.speeds - 5.0)))
    for grp in mode_groups(sweep, k5):
        lam = sweep.eigenvalues[k5, grp[0]]
        if len(grp) == 2:
            labels[grp[0]] = 'weave'
        elif abs(lam.real) < 1.0:
            labels[grp[0]] = 'capsize'
        else:
            labels[grp[0]] = 'castering'
    plot_sweep(sweep, out / 'stability_benchmark.png', changes=changes, ylim=(-10, 10),
               labels=labels,
               title='Benchmark bicycle (Meijaard et al. 2007): eigenvalues vs speed')
    text = _describe(sweep, changes)
    if weave:
        text += (f'\n  weave speed   {weave[0].speed:.14f}  error '
                 f'{weave[0].speed - WEAVE_SPEED:+.2e}')
    if capsize:
        text += (f'\n  capsize speed {capsize[0].speed:.14f}  error '
                 f'{capsize[0].speed - CAPSIZE_SPEED:+.2e}')
    text += f'\n  self-stable on {stable_intervals(sweep, changes)} m/s'
    return text


def _lagrangian_variants():
    from ..params import load_params
    base = load_params('table1_racing')
    return (
        ('kinematic', 'Lagrangian plant, steer-rate servo (steer_dynamic 0)', base),
        ('servo', 'Lagrangian plant, steering torque servo (steer_dynamic 1, PD servo)',
         replace(base, steer_dynamic=1.0)),
        ('handsoff', 'Lagrangian plant, free steer: steer_dynamic 1, K_servo_p 0, '
         'damper 6.944 N m s/rad', replace(base, steer_dynamic=1.0, K_servo_p=0.0,
                                           K_servo=6.944)),
    )


def _lagrangian_report(out: Path, v_max: float = 40.0) -> str:
    texts = []
    speeds = np.concatenate([np.linspace(0.0, 1.0, 51),
                             np.linspace(1.02, v_max, int(round((v_max - 1.0) / 0.02)))])
    for tag, title, params in _lagrangian_variants():
        prob = lagrangian_problem(params, name=title)
        sweep = eigen_sweep(prob, speeds)
        changes = stability_changes(prob, sweep, xtol=1e-10)
        k_ref = int(np.argmin(np.abs(speeds - 10.0)))
        labels = {}
        # compare angles: v_ry / v is the rear frame's sideslip angle
        scale = [speeds[k_ref] if nm == 'v_ry' else 1.0 for nm in sweep.state_names]
        for grp in mode_groups(sweep, k_ref):
            lam = sweep.eigenvalues[k_ref, grp[0]]
            names = '+'.join(dominant_states(
                sweep, k_ref, grp[0], 2, rates={'phi_dot': 'phi', 'steer_rate': 'steer'},
                scale=scale))
            kind = f'osc. {abs(lam.imag) / (2 * np.pi):.1f} Hz' if len(grp) == 2 else 'real'
            labels[grp[0]] = f'{names} ({kind} at 10 m/s)'
        plot_sweep(sweep, out / f'stability_lagrangian_{tag}.png', changes=changes,
                   ylim=(-60.0, 25.0), imag='separate', labels=labels, title=title)
        text = _describe(sweep, changes)
        for j, lab in labels.items():
            text += f'\n  branch {j}: {lab}'
        texts.append(text)
    return '\n'.join(texts)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """
    Run the built-in analyses, print a report, write the figures.

    :param argv: command-line arguments (``sys.argv[1:]`` if None).
    :returns: the exit status.
    """
    ap = argparse.ArgumentParser(prog='python -m moto_dynamics.stability.linear',
                                 description=__doc__.strip().splitlines()[0])
    ap.add_argument('--benchmark', action='store_true',
                    help='the Meijaard et al. (2007) benchmark bicycle, 0-10 m/s')
    ap.add_argument('--lagrangian', action='store_true',
                    help='the Lagrangian plant (table1_racing), three steering variants, '
                    '0-40 m/s')
    ap.add_argument('--out', default='docs', help='directory for the PNG figures')
    args = ap.parse_args(argv)
    if not (args.benchmark or args.lagrangian):
        ap.error('choose --benchmark and/or --lagrangian')
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.benchmark:
        print(_benchmark_report(out))
    if args.lagrangian:
        print(_lagrangian_report(out))
    return 0


if __name__ == '__main__':
    sys.exit(main())
