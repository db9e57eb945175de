"""
Velocity-field path following with time suspension (Yi and Zhang, Sec. 5.3, eqs. 65-67).

The path ``P(tau) = (X_d(tau), Y_d(tau))`` is any :class:`~moto_control.references.Trajectory`
read as a function of the path parameter tau (eqs. 68-69 are Lissajous members).

- Potential (65), with a length scale ``L`` (``L = 1 m`` is the printed form):
  ``U = beta1/2 L^2 [(1 - cos((X - X_d)/L)) + (1 - cos((Y - Y_d)/L))]``.
- Field (66): ``V = lambda1 P'(tau) - lambda2 k_f L [sin((X - X_d)/L), sin((Y - Y_d)/L)]``
  with ``lambda1 = exp(-beta2 U)``, ``lambda2 = 2 - exp(-beta2 U)``: the correction is the
  gradient of U (scaled). The printed "h" in front of the sine is a field gain (docs/errata.md),
  not the CoG height: ``h = k_f L`` [m/s].
- Time suspension (67): ``tau' = lambda1`` (explicit Euler over a control period).
- Special trajectory (Sec. 5.3.2) for the EIC controller: ``X_d = X`` (current position),
  ``X_d' = V``, ``X_d^(2..4) = 0``; the EIC outer loop (51) then tracks the field. With
  ``feedforward`` the field's time derivative ``dV/dt`` (analytic, with the measured
  velocity, :func:`field_rate`) goes into ``X_d''`` instead of zero, and with
  ``jerk_feedforward`` (a gain in [0, 1]) the jerk and snap of that acceleration turning with
  ``V`` into ``X_d'''``, ``X_d''''`` (:func:`special_trajectory`, ``jerk_source='turning'``),
  or (``jerk_source='path'``, the default) the path's own jerk and snap, which carry its
  curvature rate (:func:`path_jerk_snap`; the turning approximation has no normal jerk, and
  a slalom's lateral jerk is all normal: docs/errata.md).
- Progression caps (not in the paper; off by default): the path is re-timed by a factor
  ``mu(tau) <= 1``, ``tau' = mu lambda1``, so that its lateral acceleration stays below
  ``a_lat_max`` (:func:`speed_cap`) and its speed below ``v_max`` (:func:`top_speed_cap`).
  Eq. (69) at ``tau' = 1`` asks 8-17 m/s and 18.5 m/s^2 (63 deg of roll) in its R = 3.4 m
  turns; the agile scenario drives it at ``v_max`` = 5 m/s (docs/errata.md, "Eq. (69)").

Why ``L``: with the printed ``L = 1 m`` the potential is periodic in the position error with
period 2 pi m. The correction pulls back only for errors below pi m per axis, an error of
exactly 2 pi m is invisible, and ``tau'`` never drops below ``exp(-2 beta1 beta2)`` (0.61 for
eq. 68). A bike starting at 0.1 m/s falls behind the reference point by more than pi m before
it is up to speed; the field then locks onto a copy of the path shifted by 2 pi m. ``L = 10 m``
keeps ``U ~ beta1 |e|^2 / 4`` and ``V ~ lambda1 P' - lambda2 k_f e`` for errors up to ~10 m.
"""

from dataclasses import dataclass
import math
from typing import NamedTuple

import numpy as np

from .errors import GainError

__all__ = ['JERK_SOURCES', 'VelocityFieldGains', 'FieldPoint', 'potential', 'field', 'field_rate',
           'special_trajectory', 'speed_cap', 'top_speed_cap', 'path_jerk_snap', 'vf_step']

#: Sources of the special trajectory's jerk and snap (``VelocityFieldGains.jerk_source``).
JERK_SOURCES = ('path', 'turning')


@dataclass(frozen=True)
class VelocityFieldGains:
    """
    Gains of (65)-(67).

    Defaults: the paper's eq. (68) values beta1 = 0.0025, beta2 = 100, and the two changes
    the start from 0.1 m/s needs on this plant (docs/errata.md): ``length_scale`` 10 m (the
    printed 1 m aliases the along-path error while the bike accelerates, and the bike falls
    at 5.5 s) and ``feedforward`` of dV/dt (without it the velocity loop lags the turning
    field: 2.3 m cross-track error instead of 0.22 m). ``k_f`` = 1/s: the field's position
    correction ``-k_f e`` for small errors, 1.2 s time constant with lambda2.

    Eq. (69) (the agile "8", R = 3.4 m turns) also needs ``v_max`` (5 m/s: fast enough for
    the steering lock to hold R = 3.4 m with roll to spare, :func:`~moto_control.eic.lock_roll`,
    while the time suspension slows the path in the turns) and ``jerk_feedforward`` = 1 (else
    the commanded acceleration lags the field turning at 1.3 rad/s); on eq. (68)
    ``jerk_feedforward`` costs about 0.05 m of cross-track error (the measured velocity's
    noise in dV/dt is turned into jerk), so it is off by default.
    """

    beta1: float = 0.0025    #: potential gain of (65) [1/m^2]
    beta2: float = 100.0     #: self-pacing gain of (66)-(67) [1]
    k_f: float = 1.0         #: field gain, the "h" of (66) [1/s]
    length_scale: float = 10.0  #: L of the cosines [m]; 1 m is the printed (65)-(66)
    feedforward: bool = True  #: use dV/dt as X_d'' (the printed special trajectory: 0)
    a_lat_max: float = math.inf  #: cap of the path's lateral acceleration (inf: off) [m/s^2]
    v_max: float = math.inf  #: cap of the path speed |P'| tau' (inf: off) [m/s]
    jerk_feedforward: float = 0.0  #: gain of X_d''', X_d'''' of the turning dV/dt [1]
    jerk_source: str = 'path'  #: X_d''', X_d'''' from the 'path' (path_jerk_snap) or 'turning'
    #: cap of the field speed |V|, the approach included; when finite, |V| also stays within
    #: APPROACH_FACTOR of the path speed (inf: off) [m/s]
    v_cap: float = math.inf

    def __post_init__(self):
        """Validate the gains."""
        if not (self.beta1 > 0.0 and self.beta2 >= 0.0 and self.k_f >= 0.0
                and self.length_scale > 0.0 and self.a_lat_max > 0.0 and self.v_max > 0.0
                and self.v_cap > 0.0 and 0.0 <= self.jerk_feedforward <= 1.0):
            raise GainError('need beta1 > 0, beta2 >= 0, k_f >= 0, length_scale > 0, '
                            'a_lat_max > 0, v_max > 0, v_cap > 0 and 0 <= jerk_feedforward '
                            '<= 1')
        if self.jerk_source not in JERK_SOURCES:
            raise GainError(f"jerk_source must be 'turning' or 'path', got {self.jerk_source!r}")


#: with ``v_cap``, the field speed far from the path stays within this factor of the path
#: speed (the approach to a path far away never speeds the bike up past the path's own) [1]
APPROACH_FACTOR = 1.5


class FieldPoint(NamedTuple):
    """The field at the bike's position."""

    V_x: float          #: field velocity X (66) [m/s]
    V_y: float          #: field velocity Y (66) [m/s]
    U: float            #: potential (65) [1]
    lambda1: float      #: exp(-beta2 U) = tau' (67) [1]
    lambda2: float      #: 2 - exp(-beta2 U) [1]
    e_x: float          #: X - X_d(tau) [m]
    e_y: float          #: Y - Y_d(tau) [m]


def potential(X: float, Y: float, X_d: float, Y_d: float, beta1: float,
              L: float = 1.0) -> float:
    """
    Return ``U`` of eq. (65) [1], with the length scale ``L`` [m] (1 m: as printed).

    ``U = beta1/2 L^2 [(1 - cos((X - X_d)/L)) + (1 - cos((Y - Y_d)/L))]``, which is
    ``beta1/4 |e|^2`` for small errors whatever ``L``.
    """
    return 0.5 * beta1 * L * L * ((1.0 - math.cos((X - X_d) / L))
                                  + (1.0 - math.cos((Y - Y_d) / L)))


def field(X: float, Y: float, P, gains: VelocityFieldGains) -> FieldPoint:
    """Return the velocity field of eq. 66 at the bike's position, for the path point P(tau)."""
    e_x = X - P[0][0]
    e_y = Y - P[0][1]
    L = gains.length_scale
    U = potential(X, Y, P[0][0], P[0][1], gains.beta1, L)
    lam1 = math.exp(-gains.beta2 * U)
    lam2 = 2.0 - lam1
    kL = gains.k_f * L
    V_x = lam1 * P[1][0] - lam2 * kL * math.sin(e_x / L)
    V_y = lam1 * P[1][1] - lam2 * kL * math.sin(e_y / L)
    return FieldPoint(V_x, V_y, U, lam1, lam2, e_x, e_y)


def field_rate(fp: FieldPoint, P, X_dot: float, Y_dot: float, gains: VelocityFieldGains):
    """
    Return ``dV/dt`` along the motion (bike velocity ``X_dot, Y_dot``, ``tau' = lambda1``).

    ``V = lambda1 P' - lambda2 k_f sin(e)``, ``e' = X' - P' tau'``,
    ``U' = beta1/2 (sin e_x e_x' + sin e_y e_y')``, ``lambda1' = -beta2 lambda1 U'``,
    ``lambda2' = -lambda1'``.
    """
    tau_dot = fp.lambda1
    L = gains.length_scale
    ex_d = X_dot - P[1][0] * tau_dot
    ey_d = Y_dot - P[1][1] * tau_dot
    sx, sy = math.sin(fp.e_x / L), math.sin(fp.e_y / L)
    U_d = 0.5 * gains.beta1 * L * (sx * ex_d + sy * ey_d)
    l1_d = -gains.beta2 * fp.lambda1 * U_d
    kL = gains.k_f * L
    ax = (l1_d * P[1][0] + fp.lambda1 * P[2][0] * tau_dot + l1_d * kL * sx
          - fp.lambda2 * gains.k_f * math.cos(fp.e_x / L) * ex_d)
    ay = (l1_d * P[1][1] + fp.lambda1 * P[2][1] * tau_dot + l1_d * kL * sy
          - fp.lambda2 * gains.k_f * math.cos(fp.e_y / L) * ey_d)
    return ax, ay


def special_trajectory(X: float, Y: float, V_x: float, V_y: float, A_x: float = 0.0,
                       A_y: float = 0.0, turning: float = 0.0) -> np.ndarray:
    """
    Return the Sec. 5.3.2 reference (5, 2): ``[[X, Y], [V_x, V_y], [A_x, A_y], 0, 0]``.

    With ``turning = k > 0``, the jerk and snap rows are ``k`` times those of an acceleration
    ``A`` turning with the field velocity ``V`` at ``w = (V x A) / |V|^2`` (uniform circular
    motion): ``X_d''' = k w J A``, ``X_d'''' = -k w^2 A`` (``J`` = +90 deg rotation).
    """
    J3 = J4 = (0.0, 0.0)
    if turning > 0.0:
        w = (V_x * A_y - V_y * A_x) / max(V_x * V_x + V_y * V_y, 1e-6)
        kw = turning * w
        J3 = (-kw * A_y, kw * A_x)
        J4 = (-kw * w * A_x, -kw * w * A_y)
    return np.array((X, Y, V_x, V_y, A_x, A_y, J3[0], J3[1], J4[0], J4[1])).reshape(5, 2)


def _a_n(D) -> float:
    """Return the lateral acceleration |P' x P''| / |P'| of a (5, 2) derivative array."""
    v = math.hypot(D[1][0], D[1][1])
    return abs(D[1][0] * D[2][1] - D[1][1] * D[2][0]) / max(v, 1e-9)


def speed_cap(path, tau: float, a_lat_max: float, h: float = 1e-3):
    """
    Return ``(mu, dmu/dtau)``: the progression factor that keeps ``a_n <= a_lat_max``.

    ``mu = (1 + (a_n / a_lat_max)^4)^(-1/8)``, a smooth ``min(1, sqrt(a_lat_max / a_n))``
    with ``a_n`` the path's lateral acceleration at ``tau' = 1`` (it scales with ``tau'^2``).
    Not in the paper (an option for eq. 69, whose tightest turns ask 63 deg of roll at
    ``tau' = 1``; :func:`top_speed_cap` is the one its scenario uses); the derivative is a
    central difference in tau.
    """
    def mu(t):
        return (1.0 + (_a_n(path.evaluate(t)) / a_lat_max) ** 4) ** (-0.125)

    return mu(tau), (mu(tau + h) - mu(tau - h)) / (2.0 * h)


def top_speed_cap(D, v_max: float, n: int = 8):
    """
    Return ``(mu, dmu/dtau)``: the progression factor that keeps ``|P'| mu <= v_max``.

    ``mu = (1 + (|P'| / v_max)^n)^(-1/n)``, a smooth ``min(1, v_max / |P'|)`` (the path is
    driven at about ``v_max`` wherever it asks more at ``tau' = 1``), with the analytic
    derivative through ``d|P'|/dtau = P' . P'' / |P'|``. ``D`` is the path's (5, 2)
    derivative array at tau.
    """
    sp = max(math.hypot(D[1][0], D[1][1]), 1e-9)
    q = (sp / v_max) ** n
    mu = (1.0 + q) ** (-1.0 / n)
    dsp = (D[1][0] * D[2][0] + D[1][1] * D[2][1]) / sp
    return mu, -mu * q / ((1.0 + q) * sp) * dsp


def _retimed(path, tau: float, gains: VelocityFieldGains):
    """
    Return ``(Q, mu, dmu)``: the path's derivatives at tau re-timed by the progression caps.

    ``Q' = mu P'``, ``Q'' = mu (mu' P' + mu P'')`` (rows 0-2; rows 3-4 are the path's own),
    ``tau' = mu lambda1``; without caps ``Q = P``, ``mu = 1``.
    """
    P = path.evaluate(tau)
    mu, dmu = 1.0, 0.0
    if math.isfinite(gains.a_lat_max):
        mu, dmu = speed_cap(path, tau, gains.a_lat_max)
    if math.isfinite(gains.v_max):
        mv, dmv = top_speed_cap(P, gains.v_max)
        mu, dmu = mu * mv, dmu * mv + mu * dmv
    if mu != 1.0 or dmu != 0.0:
        P = P.copy()
        P[2] = mu * (dmu * P[1] + mu * P[2])
        P[1] = mu * P[1]
    return P, mu, dmu


def path_jerk_snap(path, tau: float, gains: VelocityFieldGains, Q=None, h: float = 1e-2):
    """
    Return ``(J, S)``: jerk and snap of the reference point moving along the path.

    The third and fourth time derivatives of the path point at ``tau' = 1``: without a
    progression cap the path's own rows 3-4 of ``path.evaluate`` (the jerk of its curvature
    and curvature rate, ``v^3 kappa' n - v^3 kappa^2 t`` at constant speed, whose normal
    part the turning approximation of :func:`special_trajectory`, uniform circular motion,
    leaves out). With a cap (``a_lat_max`` or ``v_max``) the path is re-timed by
    ``mu(tau)``: ``Q''' = mu dQ''/dtau``, ``Q'''' = mu^2 d^2Q''/dtau^2 + mu mu' dQ''/dtau``
    by central differences of the re-timed ``Q''`` (step ``h`` in tau).

    :param path: the path (a ``Trajectory`` in tau)
    :param gains: field gains (the caps)
    :param tau: path parameter [s]
    :param Q: the derivatives at tau, if already evaluated (used without caps)
    :param h: difference step [s]
    """
    if not (math.isfinite(gains.a_lat_max) or math.isfinite(gains.v_max)):
        if Q is None:
            Q = path.evaluate(tau)
        return Q[3], Q[4]
    Qm = _retimed(path, tau - h, gains)[0]
    Q0, mu, dmu = _retimed(path, tau, gains)
    Qp = _retimed(path, tau + h, gains)[0]
    d1 = (Qp[2] - Qm[2]) / (2.0 * h)
    d2 = (Qp[2] - 2.0 * Q0[2] + Qm[2]) / (h * h)
    return mu * d1, mu * mu * d2 + mu * dmu * d1


def vf_step(path, gains: VelocityFieldGains, tau: float, X: float, Y: float, dt: float,
            X_dot: float = 0.0, Y_dot: float = 0.0):
    """
    Return ``(tau_next, reference, field_point)`` for one controller step.

    :param path: the path, a ``Trajectory`` in tau
    :param gains: field gains
    :param tau: path parameter now [s]
    :param X: bike X [m]
    :param Y: bike Y [m]
    :param dt: step [s]
    :param X_dot: bike X velocity (for ``feedforward`` only) [m/s]
    :param Y_dot: bike Y velocity (for ``feedforward`` only) [m/s]
    """
    P, mu, _ = _retimed(path, tau, gains)
    P = np.asarray(P).tolist()      # float arithmetic below (the same numbers as on the array)
    fp = field(X, Y, P, gains)
    A_x = A_y = 0.0
    if gains.feedforward:
        A_x, A_y = field_rate(fp, P, X_dot, Y_dot, gains)
    speed = math.hypot(fp.V_x, fp.V_y)
    cap = gains.v_cap
    if math.isfinite(cap):
        # far from the path the correction -lambda2 k_f L sin(e/L) asks up to 2 k_f L per
        # axis (20 m/s with the defaults): with a cap the approach from far away
        # (lambda1 -> 0) goes at most APPROACH_FACTOR times the path's own (re-timed)
        # speed; near the path (lambda1 -> 1) the bound, 10 lambda1^2 more, does not bind
        cap = min(cap, (APPROACH_FACTOR + 10.0 * fp.lambda1 ** 2)
                  * math.hypot(P[1][0], P[1][1]))
    if speed > cap:
        c = cap / speed
        fp = fp._replace(V_x=c * fp.V_x, V_y=c * fp.V_y)
        A_x, A_y = c * A_x, c * A_y
    k_j = gains.jerk_feedforward if gains.feedforward else 0.0
    if gains.jerk_source == 'path' and k_j > 0.0:
        ref = special_trajectory(X, Y, fp.V_x, fp.V_y, A_x, A_y)
        J, Sn = path_jerk_snap(path, tau, gains, P)
        m3, m4 = k_j * fp.lambda1 ** 3, k_j * fp.lambda1 ** 4
        ref[3] = (m3 * J[0], m3 * J[1])
        ref[4] = (m4 * Sn[0], m4 * Sn[1])
    else:
        ref = special_trajectory(X, Y, fp.V_x, fp.V_y, A_x, A_y, k_j)
    return tau + dt * fp.lambda1 * mu, ref, fp
