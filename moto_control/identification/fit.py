"""
Output-error estimation of a Lagrangian parameter set from a ride, with confidence.

The unknowns (:data:`CANDIDATES`) are what a bike builder cannot measure with two scales and
a tape: the roll's pendulum length ``L = (I_x + m h^2) / (m h)`` (which with ``h`` gives the
roll inertia ``I_x = m h (L - h)``), the height ``h`` of G, the mechanical trail ``l_t``, the
tyre stiffnesses ``k_gamma`` (cornering), ``k_phi`` (camber) and ``k_lambda`` (longitudinal
slip), and the time constants of the steering servo ``tau_steer`` and the wheel-speed loop
``tau_wheel``. What the user measured (:data:`MEASURED`: ``m``, ``l``, ``b``, ``r``) and every
other value stay as in the initial set.

Method: the plant is simulated over the ride's segments from their measured starts with the
recorded commands (:mod:`moto_control.identification.simulate`), and the weighted output
error over every channel is minimised in the logarithms of the unknowns (scipy's
``least_squares``, trust-region reflective) with a weak prior at the initial set (one decade
per standard deviation, so that a direction the data do not see stays where it was). The
covariance is the sandwich estimate with the segments as clusters (residuals within a
segment are correlated; the model is not exact), so the standard deviations are honest for
the ride at hand. A parameter is *determined* when its standard deviation is at most a third
of its tolerance (:data:`TOLERANCE`: what the controller and the envelope need); the others
are put back to the initial value (or the ``--fix`` value) and the rest is fitted again.

Where the data cannot separate two parameters, it says so: the roll equation divided by
``m h`` holds ``h`` only through ``L`` and small terms, and the trail only as ``l_t / h``; a
ride that does not separate ``h`` from ``I_x`` leaves ``h`` undetermined (measure it with the
tilt test and fix it), and the trail with it.
"""

from dataclasses import dataclass, field
import math
import time
from typing import Callable, Dict, Mapping, Optional, Sequence, Tuple

from moto_dynamics.params import LagrangianParams, P
import numpy as np

from .ride import CH, CHANNELS, IdentificationError, Ride, Segments, segments
from .simulate import predict

__all__ = ['CANDIDATES', 'MEASURED', 'TOLERANCE', 'WHY', 'Estimate', 'FitResult', 'fit',
           'parameter_vector', 'fit_percent', 'pendulum_length']

#: The parameters a ride can identify, in the order of the fit.
CANDIDATES = ('L', 'h', 'l_t', 'k_gamma', 'k_phi', 'k_lambda', 'tau_steer', 'tau_wheel')
#: What the user measures and the fit never changes.
MEASURED = ('m', 'l', 'b', 'r')
#: Relative accuracy each value needs (a parameter is determined when its standard deviation
#: is at most a third of this).
TOLERANCE = {'L': 0.05, 'h': 0.10, 'I_x': 0.10, 'l_t': 0.15, 'k_gamma': 0.25, 'k_phi': 0.25,
             'k_lambda': 0.25, 'tau_steer': 0.20, 'tau_wheel': 0.20}
#: What would determine each parameter, said when the ride did not.
WHY = {
    'L': 'the roll was not excited: ride the identification scenario (steering excitation '
         'while balancing)',
    'h': 'h and I_x act together in the pendulum length (I_x + m h^2)/(m h): ride at two '
         'speeds or more with the steering excitation, or measure h with the tilt test and '
         'give --fix h=VALUE',
    'I_x': 'I_x follows from the pendulum length only with h: measure h (tilt test) and give '
           '--fix h=VALUE; the value written makes the pendulum length the identified one',
    'l_t': 'the ride sees the trail only as l_t/h: measure h (tilt test) and give --fix '
           'h=VALUE, or measure the trail from the fork geometry and give --fix l_t=VALUE',
    'k_gamma': 'too little cornering: ride tighter or faster turns (lateral acceleration of '
               '1.5 m/s^2 or more) in both directions',
    'k_phi': 'camber and cornering stiffness act together in a steady turn: ride steady '
             'turns at two lean angles or more',
    'k_lambda': 'too little traction: ride speed steps (accelerate and brake at 1 m/s^2 or '
                'more)',
    'tau_steer': 'too little fast steering: the steering excitation needs content above 2 Hz',
    'tau_wheel': 'too few speed steps: ride speed steps',
}
_PRIOR_SIGMA = math.log(10.0)
#: Relative standard deviation of the pendulum length beyond which the ride is refused: the
#: roll was not excited at all.
_L_REFUSED = 0.2
_FALLEN_RESIDUAL = 30.0


def pendulum_length(params: LagrangianParams) -> float:
    """Return the roll's pendulum length ``(I_x + m h^2) / (m h)`` [m]."""
    return (params.I_x + params.m * params.h ** 2) / (params.m * params.h)


def _value(params: LagrangianParams, name: str) -> float:
    return pendulum_length(params) if name == 'L' else float(getattr(params, name))


def parameter_vector(base: LagrangianParams, values: Mapping[str, float]) -> Optional[np.ndarray]:
    """
    Return the plant vector of ``base`` with ``values`` (names of :data:`CANDIDATES`) set.

    ``L`` sets ``I_x = m h (L - h)`` with the (new) ``h``. None when the values are not a
    physical bike (``I_x <= 0``, a non-positive value).
    """
    p = base.to_array()
    for name, v in values.items():
        if not (v > 0.0 and math.isfinite(v)):
            return None
        if name != 'L':
            p[P[name]] = v
    if 'L' in values or 'h' in values:
        L = values.get('L', pendulum_length(base))
        I_x = p[P.m] * p[P.h] * (L - p[P.h])
        if not I_x > 0.0:
            return None
        p[P.I_x] = I_x
    return p


@dataclass(frozen=True)
class Estimate:
    """One parameter's result: its value, standard deviation and whether the ride set it."""

    value: float
    std: float
    determined: bool
    why: str = ''
    initial: float = math.nan

    @property
    def rel_std(self) -> float:
        """Standard deviation relative to the value."""
        return self.std / abs(self.value) if self.value else math.inf


@dataclass
class FitResult:
    """What :func:`fit` found."""

    params: LagrangianParams
    estimates: Dict[str, Estimate]
    cost: float
    cost_initial: float
    segments_fit: int
    segments_validation: int
    fit_validation: Dict[str, float] = field(default_factory=dict)
    fit_validation_initial: Dict[str, float] = field(default_factory=dict)
    evaluations: int = 0
    wall: float = 0.0
    notes: Tuple[str, ...] = ()
    #: the held-out segments and their predictions (identified, initial), for plots
    validation: Optional[Tuple[Segments, np.ndarray, np.ndarray]] = None


def fit_percent(y: np.ndarray, y_hat: np.ndarray) -> float:
    """Return the normalised fit ``100 (1 - |y - y_hat| / |y - mean y|)`` [%] (NaN-aware)."""
    ok = np.isfinite(y) & np.isfinite(y_hat)
    if ok.sum() < 3:
        return math.nan
    a, b = y[ok], y_hat[ok]
    den = np.linalg.norm(a - a.mean())
    if den == 0.0:
        return math.nan
    return float(100.0 * (1.0 - np.linalg.norm(a - b) / den))


def _measured(ride: Ride, seg: Segments) -> np.ndarray:
    idx = seg.start[:, None] + np.arange(seg.length)[None, :]
    return ride.y[idx]


class _Problem:
    """Residuals of the weighted output error in the log-ratios of the free parameters."""

    def __init__(self, base, free, ride, seg, values0):
        self.base = base
        self.free = tuple(free)
        self.ride = ride
        self.seg = seg
        self.values0 = dict(values0)
        self.y = _measured(ride, seg)
        self.mask = np.isfinite(self.y)
        self.w = 1.0 / ride.sigma
        self.evaluations = 0

    def values(self, theta) -> Dict[str, float]:
        v = dict(self.values0)
        for name, t in zip(self.free, theta):
            v[name] = self.values0[name] * math.exp(t)
        return v

    def data_residuals(self, theta) -> np.ndarray:
        """Return ``(S, n * channels)`` weighted residuals (fallen predictions penalised)."""
        self.evaluations += 1
        p = parameter_vector(self.base, self.values(theta))
        S = len(self.seg)
        if p is None:
            return np.full((S, self.y.shape[1] * self.y.shape[2]), _FALLEN_RESIDUAL)
        y_hat = predict(p, self.ride, self.seg)
        r = (y_hat - self.y) * self.w
        r = np.where(self.mask, r, 0.0)
        r = np.where(self.mask & ~np.isfinite(y_hat), _FALLEN_RESIDUAL, r)
        return r.reshape(S, -1)

    def residuals(self, theta) -> np.ndarray:
        return np.concatenate([self.data_residuals(theta).ravel(),
                               np.asarray(theta) / _PRIOR_SIGMA])

    def jacobian(self, theta, r0=None, step=1e-4):
        """Return the forward-difference Jacobian of :meth:`data_residuals`, ``(S, m, p)``."""
        if r0 is None:
            r0 = self.data_residuals(theta)
        J = np.empty(r0.shape + (len(theta),))
        for i in range(len(theta)):
            t = np.array(theta, dtype=float)
            t[i] += step
            J[..., i] = (self.data_residuals(t) - r0) / step
        return J


def _covariance(J: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Return the sandwich covariance, segments as clusters (``J`` (S, m, p), ``r`` (S, m))."""
    p = J.shape[-1]
    Jf = J.reshape(-1, p)
    H = Jf.T @ Jf
    scores = np.einsum('smp,sm->sp', J, r)
    S = len(scores)
    B = scores.T @ scores * (S / max(S - p, 1))
    w, V = np.linalg.eigh(H)
    tiny = max(w.max(), 1e-300) * 1e-12
    Hinv = (V / np.where(w > tiny, w, np.inf)) @ V.T
    cov = Hinv @ B @ Hinv
    # directions the data do not see at all: infinite variance
    unseen = V[:, w <= tiny]
    if unseen.size:
        cov = cov + (unseen ** 2).sum(axis=1)[:, None] * np.eye(p) * 1e12
    return cov


def _solve(problem: _Problem, progress: Optional[Callable[[str], None]]):
    from scipy.optimize import least_squares
    theta0 = np.zeros(len(problem.free))
    if not problem.free:
        return theta0, problem.residuals(theta0)

    def jac(theta):
        r0 = problem.data_residuals(theta)
        J = problem.jacobian(theta, r0).reshape(-1, len(theta))
        return np.vstack([J, np.eye(len(theta)) / _PRIOR_SIGMA])

    def fun(theta):
        r = problem.residuals(theta)
        if progress is not None:
            progress(f'  evaluation {problem.evaluations}: cost {0.5 * float(r @ r):.6g}')
        return r

    sol = least_squares(fun, theta0, jac=jac, method='trf', x_scale=1.0, max_nfev=40,
                        xtol=1e-4, ftol=1e-5, gtol=1e-6,
                        bounds=(np.full(len(theta0), -math.log(5.0)),
                                np.full(len(theta0), math.log(5.0))))
    return sol.x, sol.fun


def _split(seg: Segments, block: int = 10, every: int = 4):
    """Return (fit, validation) segments: every ``every``-th block of ``block`` is held out."""
    k = np.arange(len(seg))
    held = (k // block) % every == every - 1
    if held.all() or not held.any():
        return seg, seg.take(np.zeros(len(seg), dtype=bool))
    return seg.take(~held), seg.take(held)


def _estimates(problem, theta, fixed, initial, notes) -> Dict[str, Estimate]:
    r = problem.data_residuals(theta)
    J = problem.jacobian(theta, r) if problem.free else np.zeros(r.shape + (0,))
    cov = _covariance(J, r) if problem.free else np.zeros((0, 0))
    values = problem.values(theta)
    est = {}
    for i, name in enumerate(problem.free):
        rel = math.sqrt(max(cov[i, i], 0.0))     # log-ratio std = relative std
        v = values[name]
        est[name] = Estimate(v, v * rel, rel <= TOLERANCE[name] / 3.0, '', initial[name])
    for name in CANDIDATES:
        if name in fixed:
            est[name] = Estimate(fixed[name], 0.0, False, 'fixed by --fix', initial[name])
    # I_x from L and h (delta method in the log-ratios)
    m = problem.base.m
    L, h = values['L'], values['h']
    I_x = m * h * (L - h)
    dlnL = dlnh = 0.0
    var = 0.0
    if 'L' in problem.free or 'h' in problem.free:
        g = np.zeros(len(problem.free))
        if 'L' in problem.free:
            dlnL = m * h * L / I_x                       # d I_x / d ln L, relative
            g[problem.free.index('L')] = dlnL
        if 'h' in problem.free:
            dlnh = m * h * (L - 2.0 * h) / I_x
            g[problem.free.index('h')] = dlnh
        var = float(g @ cov @ g)
    rel_I = math.sqrt(max(var, 0.0))
    h_known = ('h' in fixed) or (est.get('h') is not None and est['h'].determined)
    L_ok = est['L'].determined if 'L' in est else False
    est['I_x'] = Estimate(I_x, I_x * rel_I, bool(L_ok and h_known and
                                                 rel_I <= TOLERANCE['I_x'] / 3.0),
                          '', initial.get('I_x', math.nan))
    return est


def fit(initial: LagrangianParams, ride: Ride, fixed: Optional[Mapping[str, float]] = None,
        candidates: Sequence[str] = CANDIDATES, length_s: float = 0.5,
        progress: Optional[Callable[[str], None]] = None) -> FitResult:
    """
    Estimate the unknowns of ``initial`` from ``ride``.

    :param initial: the set to start from (its measured values stay)
    :param ride: the ride
    :param fixed: values the user gives (``--fix``), held and reported as fixed
    :param candidates: the unknowns to try (default :data:`CANDIDATES`)
    :param length_s: segment length [s]
    :param progress: called with one line per step (None: quiet)
    :raises IdentificationError: too little riding or no roll excitation
    """
    t_start = time.monotonic()
    say = progress or (lambda s: None)
    fixed = dict(fixed or {})
    for name in fixed:
        if name not in CANDIDATES:
            raise IdentificationError(f'--fix {name}: not an unknown of the fit (one of '
                                      f'{", ".join(CANDIDATES)})')
    seg_all = segments(ride, length_s=length_s, r=initial.r)
    riding = len(seg_all) * length_s
    if riding < 20.0:
        raise IdentificationError(f'too little riding: {riding:.0f} s above 1 m/s in the ride, '
                                  'at least 20 s needed (ride the identification scenario)')
    speeds = seg_all.x0[:, 5]
    seg_fit, seg_val = _split(seg_all)
    notes = []
    if np.percentile(speeds, 90) - np.percentile(speeds, 10) < 0.5:
        notes.append(f'one speed only ({np.median(speeds):.1f} m/s): h not separable from '
                     'I_x; ride at two speeds or more')
    initial_values = {name: _value(initial, name) for name in CANDIDATES}
    initial_values['I_x'] = initial.I_x
    values0 = {name: fixed.get(name, initial_values[name]) for name in CANDIDATES}
    if 'L' not in fixed:        # the initial I_x with the starting h (a fixed h moves L)
        h0 = values0['h']
        values0['L'] = (initial.I_x + initial.m * h0 * h0) / (initial.m * h0)
    base = initial
    free = [c for c in candidates if c not in fixed]
    say(f'identify: {len(seg_fit)} segments of {length_s} s to fit, {len(seg_val)} held out; '
        f'free: {", ".join(free)}')
    problem = _Problem(base, free, ride, seg_fit, values0)
    cost0 = 0.5 * float(np.sum(problem.data_residuals(np.zeros(len(free))) ** 2))
    theta, _ = _solve(problem, progress)
    est = _estimates(problem, theta, fixed, initial_values, notes)
    if 'L' in est and 'L' not in fixed and not est['L'].rel_std <= _L_REFUSED:
        raise IdentificationError(f'L not determined (std {100 * est["L"].rel_std:.1f} %): '
                                  + WHY['L'])
    undetermined = [n for n in free if not est[n].determined and n != 'L']
    if 'L' in est and not est['L'].determined and 'L' not in fixed:
        notes.append(f'the pendulum length has a standard deviation of '
                     f'{100 * est["L"].rel_std:.1f} %: ' + WHY['L'])
    evaluations = problem.evaluations
    if undetermined:
        say(f'identify: not determined: {", ".join(undetermined)}; fitting again without them')
        free2 = [n for n in free if n not in undetermined]
        values1 = problem.values(theta)
        for n in undetermined:
            values1[n] = values0[n]
        values1.update({n: values1[n] for n in free2})
        problem2 = _Problem(base, free2, ride, seg_fit, values1)
        theta2, _ = _solve(problem2, progress)
        est2 = _estimates(problem2, theta2, fixed, initial_values, notes)
        for n in undetermined:
            est2[n] = Estimate(values0[n], est[n].std, False, WHY[n], initial_values[n])
        est, problem, theta = est2, problem2, theta2
        evaluations += problem2.evaluations
    for n, e in list(est.items()):
        if not e.determined and not e.why:
            est[n] = Estimate(e.value, e.std, False, WHY.get(n, ''), e.initial)
    values = problem.values(theta)
    p_vec = parameter_vector(base, values)
    names = list(LagrangianParams.__dataclass_fields__)
    params = LagrangianParams(**{n: (bool(p_vec[i] > 0.5) if n == 'front_passive'
                                     else float(p_vec[i])) for i, n in enumerate(names)})
    cost = 0.5 * float(np.sum(problem.data_residuals(theta) ** 2))
    result = FitResult(params, est, cost, cost0, len(seg_fit), len(seg_val),
                       evaluations=evaluations + problem.evaluations, notes=tuple(notes))
    if len(seg_val):
        y_val = _measured(ride, seg_val)
        y_new = predict(params.to_array(), ride, seg_val)
        y_old = predict(initial.to_array(), ride, seg_val)
        result.validation = (seg_val, y_new, y_old)
        for c in CHANNELS:
            i = CH[c]
            if np.isfinite(y_val[..., i]).sum() > 10:
                result.fit_validation[c] = fit_percent(y_val[..., i], y_new[..., i])
                result.fit_validation_initial[c] = fit_percent(y_val[..., i], y_old[..., i])
    result.wall = time.monotonic() - t_start
    return result
