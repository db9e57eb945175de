"""
The operating envelope of a bike, computed from its Lagrangian parameter set.

What a reference may ask of the bike, each limit from a quantity of the set (SI units):

- **Speed** ``[v_min, v_max]``: ``v_min = v_min_factor v*`` with ``v* = sqrt(k_t l)``, the
  speed below which the EIC's zero dynamics (the steering) are unstable
  (:func:`moto_control.eic.v_star`), ``k_t = g b l_t c_xi / (h l)``. The factor 1.5 is the
  controller's, not the plant's: with the first tuning the roll loop drove the steer into a
  lock-to-lock limit cycle below about 1.7 v*; with the internal (roll) poles 2.5 times
  faster below 1.7 v* (``EICConfig.int_boost`` of the ``bike`` preset) the random suite
  stays up from 1.5 v* on both shipped sets (docs/errata.md, "Low speed").
  ``v_max = min(drive_fraction omega_max r, v_max)``: the wheel-speed loop's top speed, or
  the set's own top speed (its ``_envelope`` block).
- **Steady turn** of path curvature ``kappa`` at speed ``v``: the roll of eq. (55) at
  ``u_psi = a_ry = 0`` with ``sigma = l kappa`` and ``psi' = v kappa``,
  ``g tan(phi) + h v^2 kappa^2 s_phi = (v^2 - k_t l) kappa`` (:func:`steady_roll`), and the
  steer angle of eq. (3), ``tan(steer) = sigma c_phi / c_xi``.
- **Turn limit** at each speed (:meth:`Envelope.kappa_max`): the largest curvature whose
  steady turn keeps the steer within ``lock_fraction`` of the stop (the rest is the
  balancing authority: a bike leaned further than the steady roll at the lock cannot be
  righted, :func:`moto_control.eic.lock_roll`), and the roll within :attr:`Envelope.phi_cap`.
  ``R_min(v) = 1 / kappa_max(v)``, ``phi_limit(v)`` and ``a_lat_limit(v) = v^2 kappa_max``
  follow.
- **Lean cap** ``phi_cap``: the smallest of the tyres (the steady side slip of the linear
  tyre law, ``tan(phi) = (k_gamma lam_g + k_phi phi) / F_z0`` with both tyres at the load
  ratio, kept to ``slip_margin`` of its peak ``lam_gm``), the ground clearance
  (``roll_limit - clearance_margin``) and the controller's equilibrium-roll clamp
  ``phi_e_max - phi_e_margin``.
- **Rates** (:meth:`Envelope.roll_rate_limit`): a lean change is made by steering, and at
  constant speed ``phi' ~ v^2 sigma' / (g l)``; a reference may use ``steer_rate_fraction``
  of the steer-rate limit for it (the rest balances), and never more than
  ``capsize_fraction`` rad times the capsize rate ``sqrt(m g h / (m h^2 + I_x))`` (the roll
  loop must be faster than the roll the reference asks for). The curvature rate follows,
  ``kappa' = g phi' / (v^2 sec^2 phi)``.
- **Longitudinal acceleration** ``a_long_max``: the rear tyre's traction at the static rear
  load, ``slip_margin k_lambda lam_sm (l - b) / (F_z0 l) g``, capped at ``a_long_cap``.

:func:`check_envelope` refuses a reference that leaves the envelope and names where (t or
tau, and the arc length) and which limit. ``python -m moto_control.envelope NAME`` prints the
table of a parameter set.
"""

from dataclasses import dataclass, field
from functools import cached_property
import math
import sys
from typing import Optional

from moto_dynamics._jit import njit
import numpy as np

from .eic import capsize_rate, ROLL_RATE_CAPSIZE_FRACTION
from .errors import EnvelopeError

__all__ = ['EnvelopeConfig', 'Envelope', 'bike_envelope', 'steady_roll', 'steady_roll_array',
           'steady_steer',
           'capsize_rate', 'check_envelope', 'dlc_speed_limit', 'envelope_use', 'EnvelopeReport',
           'load_envelope', 'main']


@dataclass(frozen=True)
class EnvelopeConfig:
    """Margins of the envelope (dimensionless shares, or as stated)."""

    v_min_factor: float = 1.5        #: v_min = factor * v* [1]
    drive_fraction: float = 0.8      #: v_max = fraction * omega_max r [1]
    lock_fraction: float = 0.7       #: steady steer at most this share of the stop [1]
    slip_margin: float = 0.7         #: steady tyre slips at most this share of the peak [1]
    clearance_margin: float = math.radians(20.0)   #: lean kept below roll_limit [rad]
    phi_e_max: float = math.radians(45.0)     #: the controller's equilibrium-roll clamp [rad]
    phi_e_margin: float = math.radians(5.0)   #: lean kept below that clamp [rad]
    steer_rate_fraction: float = 0.3  #: share of the steer-rate limit for lean changes [1]
    #: roll rate <= this [rad] x the capsize rate [1/s]
    capsize_fraction: float = ROLL_RATE_CAPSIZE_FRACTION
    a_long_cap: float = 4.0          #: longitudinal acceleration cap [m/s^2]
    v_max: float = math.inf          #: top speed of the set (its ``_envelope`` block) [m/s]
    lean_clearance: float = math.inf  #: lean at which a part touches the ground [rad]

    def __post_init__(self):
        """Validate the margins."""
        for name in ('lock_fraction', 'slip_margin', 'steer_rate_fraction', 'drive_fraction'):
            v = getattr(self, name)
            if not 0.0 < v <= 1.0:
                raise EnvelopeError(f'envelope.{name}: must be in (0, 1], got {v}')
        if not self.v_min_factor > 1.0:
            raise EnvelopeError(f'envelope.v_min_factor: must be > 1 (v_min above v*), got '
                                f'{self.v_min_factor}')
        if not self.v_max > 0.0:
            raise EnvelopeError(f'envelope.v_max: must be > 0, got {self.v_max}')
        if not self.lean_clearance > 0.0:
            raise EnvelopeError(f'envelope.lean_clearance: must be > 0, got '
                                f'{self.lean_clearance}')
        for name in ('clearance_margin', 'phi_e_margin', 'capsize_fraction', 'a_long_cap',
                     'phi_e_max'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise EnvelopeError(f'envelope.{name}: must be finite and >= 0, got {v}')


#: speeds whose :meth:`Envelope.kappa_max` an envelope keeps [1]
_KAPPA_MEMO_SIZE = 1 << 16


def _k_t(params) -> float:
    return params.g * params.b * params.l_t * math.cos(params.xi) / (params.h * params.l)


def steady_roll(params, v: float, kappa: float) -> float:
    """
    Return the steady-turn roll [rad] of path curvature ``kappa`` [1/m] at speed ``v`` [m/s].

    The root of ``g tan(phi) + h v^2 kappa^2 s_phi - (v^2 - k_t l) kappa = 0`` (eq. 55 with
    ``sigma = l kappa``, ``psi' = v kappa``, ``a_ry = 0``); same sign as ``kappa`` above v*
    (SAE: a right turn, kappa > 0, leans right, phi > 0). Safeguarded Newton on (-pi/2, pi/2),
    compiled (:func:`_steady_roll`).
    """
    return _steady_roll(params.g, params.h, _k_t(params) * params.l, float(v), float(kappa))


@njit
def _steady_roll(g, h, k_t_l, v, kappa):
    """Return :func:`steady_roll` of ``g, h`` and ``k_t l`` (scalar floats: numba-compiled)."""
    c0 = (v * v - k_t_l) * kappa
    k2 = h * v * v * kappa * kappa
    lo, hi = -0.5 * math.pi + 1e-9, 0.5 * math.pi - 1e-9
    phi = math.atan(c0 / (g + k2))
    for _ in range(60):
        c = math.cos(phi)
        G = g * math.tan(phi) + k2 * math.sin(phi) - c0
        if G < 0.0:
            lo = phi
        else:
            hi = phi
        step = G / (g / (c * c) + k2 * c)
        phi_n = phi - step
        if not lo < phi_n < hi:
            phi_n = 0.5 * (lo + hi)
        if abs(phi_n - phi) < 1e-13:
            return phi_n
        phi = phi_n
    return phi


@njit
def _kappa_max(g, h, k_t_l, wheelbase, xi, steer_cap, phi_cap, v):
    """Return :meth:`Envelope.kappa_max` at ``v`` (scalar floats: numba-compiled)."""
    # the steer of the steady turn grows with kappa; so does the roll above v*
    hi = math.tan(steer_cap) * math.cos(xi) / wheelbase     # steer cap at c_phi = 1
    lo = 0.0
    if _turn_inside(g, h, k_t_l, wheelbase, xi, steer_cap, phi_cap, v, hi):
        # c_phi < 1 lowers the steer: look further
        k = hi
        while _turn_inside(g, h, k_t_l, wheelbase, xi, steer_cap, phi_cap, v, k * 1.05) \
                and k < 1e3:
            k *= 1.05
        lo, hi = k, k * 1.05
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _turn_inside(g, h, k_t_l, wheelbase, xi, steer_cap, phi_cap, v, mid):
            lo = mid
        else:
            hi = mid
    return lo


@njit
def _turn_inside(g, h, k_t_l, wheelbase, xi, steer_cap, phi_cap, v, k):
    """Return whether the steady turn of curvature ``k`` at ``v`` is within both caps."""
    phi = _steady_roll(g, h, k_t_l, v, k)
    steer = math.atan(wheelbase * k * math.cos(phi) / math.cos(xi))
    return steer <= steer_cap and abs(phi) <= phi_cap


def steady_roll_array(params, v: np.ndarray, kappa: np.ndarray) -> np.ndarray:
    """Return :func:`steady_roll` elementwise for arrays of speed and curvature [rad]."""
    v = np.asarray(v, dtype=float)
    kappa = np.asarray(kappa, dtype=float)
    g, h = params.g, params.h
    c0 = (v * v - _k_t(params) * params.l) * kappa
    k2 = h * v * v * kappa * kappa
    phi = np.arctan(c0 / (g + k2))
    for _ in range(30):
        c = np.cos(phi)
        G = g * np.tan(phi) + k2 * np.sin(phi) - c0
        step = G / (g / (c * c) + k2 * c)
        phi = np.clip(phi - step, -0.5 * math.pi + 1e-6, 0.5 * math.pi - 1e-6)
        if np.all(np.abs(step) < 1e-13):
            break
    return phi


def steady_steer(params, v: float, kappa: float) -> float:
    """Return the steady-turn steer angle [rad]: ``tan(steer) = l kappa c_phi / c_xi`` (3)."""
    phi = steady_roll(params, v, kappa)
    return math.atan(params.l * kappa * math.cos(phi) / math.cos(params.xi))


def _tyre_lean_cap(params, slip_margin: float) -> float:
    """Return the largest steady lean whose side slips stay within ``slip_margin lam_gm``."""
    # steady turn: each tyre carries F_y = F_z tan(phi) (rear: its load share; front: the
    # same ratio), and the linear law gives F_y / F_z = (k_gamma lam_g + k_phi phi) / F_z0
    kg, kp, fz0 = params.k_gamma, params.k_phi, params.F_z0
    lam = slip_margin * params.lam_gm
    lo, hi = 0.0, 0.5 * math.pi - 1e-6
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if math.tan(mid) * fz0 <= kg * lam + kp * mid:
            lo = mid
        else:
            hi = mid
    return lo


@dataclass(frozen=True)
class Envelope:
    """The operating envelope of one parameter set (see the module docstring)."""

    name: str
    params: object = field(repr=False)        #: the LagrangianParams it was computed from
    config: EnvelopeConfig
    v_star: float            #: low-speed limit of the EIC, sqrt(k_t l) [m/s]
    v_min: float             #: lowest reference speed [m/s]
    v_max: float             #: highest reference speed [m/s]
    phi_cap: float           #: lean cap at any speed [rad]
    phi_cap_reason: str      #: which limit sets phi_cap
    capsize_rate: float      #: sqrt(m g h / (m h^2 + I_x)) [1/s]
    a_long_max: float        #: longitudinal acceleration limit [m/s^2]
    wheelbase: float         #: l [m]

    @cached_property
    def _kappa_table(self):
        """Return ``(speeds, kappa_max)`` on a grid from 0.5 v_min to 1.2 v_max."""
        vs = np.linspace(0.5 * self.v_min, 1.2 * self.v_max, 400)
        return vs, np.array([self.kappa_max(v) for v in vs])

    def kappa_max_array(self, v: np.ndarray) -> np.ndarray:
        """Return :meth:`kappa_max` at many speeds, interpolated on a 400-point grid [1/m]."""
        vs, ks = self._kappa_table
        return np.interp(v, vs, ks)

    def _steer_cap(self) -> float:
        return self.config.lock_fraction * self.params.steer_max

    @cached_property
    def _kappa_memo(self) -> dict:
        """Return the :meth:`kappa_max` values computed so far, by speed."""
        return {}

    def kappa_max(self, v: float) -> float:
        """Return the largest path curvature [1/m] whose steady turn is inside at ``v``."""
        # a pure function of the speed, asked again and again at the same speeds (R_min,
        # phi_limit and a_lat_limit of one speed; a reference's samples at one speed): each
        # speed's bisection runs once, the value is the same float
        memo = self._kappa_memo
        k = memo.get(v)
        if k is None:
            if len(memo) >= _KAPPA_MEMO_SIZE:
                memo.clear()
            k = memo[v] = self._kappa_max(v)
        return k

    def _kappa_max(self, v: float) -> float:
        p = self.params
        return _kappa_max(p.g, p.h, _k_t(p) * p.l, p.l, p.xi, self._steer_cap(), self.phi_cap,
                          float(v))

    def R_min(self, v: float) -> float:
        """Return the smallest turn radius [m] at ``v`` [m/s]."""
        k = self.kappa_max(v)
        return 1.0 / k if k > 0.0 else math.inf

    def phi_limit(self, v: float) -> float:
        """Return the lean limit [rad] at ``v``: the steady roll of the tightest turn."""
        return abs(steady_roll(self.params, v, self.kappa_max(v)))

    def a_lat_limit(self, v: float) -> float:
        """Return the lateral-acceleration limit ``v^2 kappa_max(v)`` [m/s^2]."""
        return v * v * self.kappa_max(v)

    def limiting(self, v: float) -> str:
        """Return which limit sets the tightest turn at ``v``: ``'steering lock'`` or the cap."""
        k = self.kappa_max(v)
        phi = abs(steady_roll(self.params, v, k))
        return self.phi_cap_reason if phi >= self.phi_cap * (1.0 - 1e-6) else 'steering lock'

    def roll_rate_limit(self, v):
        """Return the roll rate a reference may ask for at ``v`` [rad/s] (``v`` may be array)."""
        p = self.params
        steer = self.config.steer_rate_fraction * p.steer_rate_max * math.cos(p.xi)
        rate = np.minimum(steer * np.square(v) / (p.g * p.l),
                          self.config.capsize_fraction * self.capsize_rate)
        return float(rate) if np.ndim(rate) == 0 else rate

    def curvature_rate_limit(self, v: float) -> float:
        """Return the path-curvature rate [1/(m s)] at ``v`` (upright: ``g phi' / v^2``)."""
        return self.params.g * self.roll_rate_limit(v) / (v * v)

    def table(self, speeds=None) -> str:
        """Return a text table of the envelope, one row per speed."""
        if speeds is None:
            speeds = np.unique(np.round(np.concatenate((
                [self.v_min], np.linspace(self.v_min, self.v_max, 8)[1:-1], [self.v_max])), 2))
        deg = 180.0 / math.pi
        lines = [
            f'envelope of {self.name}: v* = {self.v_star:.2f} m/s, speeds '
            f'{self.v_min:.2f}-{self.v_max:.2f} m/s, lean cap {self.phi_cap * deg:.1f} deg '
            f'({self.phi_cap_reason}), capsize rate {self.capsize_rate:.2f} 1/s, '
            f'|a_long| <= {self.a_long_max:.2f} m/s^2',
            f'{"v [m/s]":>8} {"R_min [m]":>10} {"lean [deg]":>10} {"steer [deg]":>11} '
            f'{"a_lat [m/s2]":>12} {"roll rate [deg/s]":>17} {"kappa rate [1/m/s]":>18}  '
            'limited by']
        for v in speeds:
            k = self.kappa_max(v)
            lines.append(
                f'{v:8.2f} {1.0 / k:10.2f} {self.phi_limit(v) * deg:10.1f} '
                f'{steady_steer(self.params, v, k) * deg:11.1f} {v * v * k:12.2f} '
                f'{self.roll_rate_limit(v) * deg:17.1f} {self.curvature_rate_limit(v):18.4f}'
                f'  {self.limiting(v)}')
        return '\n'.join(lines)


def bike_envelope(params, config: Optional[EnvelopeConfig] = None,
                  name: Optional[str] = None) -> Envelope:
    """Return the :class:`Envelope` of a ``LagrangianParams`` set."""
    cfg = config or EnvelopeConfig()
    v_star = math.sqrt(_k_t(params) * params.l)
    caps = [(_tyre_lean_cap(params, cfg.slip_margin),
             f'tyre side slip at {cfg.slip_margin:g} of its peak'),
            (params.roll_limit - cfg.clearance_margin,
             f'roll limit less {math.degrees(cfg.clearance_margin):g} deg'),
            (cfg.lean_clearance, 'ground clearance'),
            (cfg.phi_e_max - cfg.phi_e_margin, 'equilibrium-roll clamp of the EIC')]
    phi_cap, reason = min(caps)
    a_long = cfg.slip_margin * params.k_lambda * params.lam_sm / params.F_z0 * params.g \
        * (params.l - params.b) / params.l
    v_max = min(cfg.drive_fraction * params.omega_max * params.r, cfg.v_max)
    v_min = cfg.v_min_factor * v_star
    if not v_max > v_min:
        raise EnvelopeError(f'{name or "bike"}: empty speed range: v_min {v_min:.2f} >= '
                            f'v_max {v_max:.2f} m/s')
    return Envelope(name or getattr(params, 'name', 'bike'), params, cfg, v_star, v_min, v_max,
                    phi_cap, reason, capsize_rate(params), min(a_long, cfg.a_long_cap),
                    params.l)


def load_envelope(name_or_path, **overrides) -> Envelope:
    """
    Return the envelope of a parameter file, with its ``_envelope:`` block applied.

    The block holds :class:`EnvelopeConfig` fields (angles as ``{deg: x}``), each with its
    basis in the file's ``sources``; ``overrides`` go on top.

    :raises EnvelopeError: an unknown or bad field of the block (names the file)
    """
    from dataclasses import fields as dc_fields
    from moto_dynamics.params import params_from_file_data, read_param_file
    path, data = read_param_file(name_or_path)
    params = params_from_file_data(data, str(path))
    block = dict(data.get('_envelope') or {})
    names = {f.name for f in dc_fields(EnvelopeConfig)}
    kw = {}
    for key, value in {**block, **overrides}.items():
        if key not in names:
            raise EnvelopeError(f'{path}: _envelope.{key}: unknown field; known: '
                                f'{sorted(names)}')
        if isinstance(value, dict) and set(value) == {'deg'}:
            value = math.radians(float(value['deg']))
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise EnvelopeError(f'{path}: _envelope.{key}: expected a number, got {value!r}')
        kw[key] = float(value)
    name = str(data.get('name', path.stem))
    return bike_envelope(params, EnvelopeConfig(**kw), name)


@dataclass(frozen=True)
class EnvelopeReport:
    """What :func:`check_envelope` measured (maxima over the reference)."""

    v_min: float             #: smallest speed [m/s]
    v_max: float             #: largest speed [m/s]
    turn_use: float          #: largest |kappa| / kappa_max(v) [1]
    roll_rate_use: float     #: largest |phi'| / roll_rate_limit(v) [1]
    a_long_max: float        #: largest |tangential acceleration| [m/s^2]
    phi_max: float           #: largest steady roll [rad]


def _samples(traj, env: Envelope, mode: str, samples: int, v_path_max: float):
    """Return the sampled reference: t, arc length, speed, curvature, a_t, phi rate, limits."""
    T = traj.span
    t = np.linspace(0.0, T, samples + 1)
    D = traj.evaluate_many(t)
    vel, acc = D[:, 1], D[:, 2]
    speed = np.hypot(vel[:, 0], vel[:, 1])
    sp = np.maximum(speed, 1e-9)
    cross = vel[:, 0] * acc[:, 1] - vel[:, 1] * acc[:, 0]
    kappa = cross / sp ** 3
    a_t = (vel[:, 0] * acc[:, 0] + vel[:, 1] * acc[:, 1]) / sp
    scale = np.ones_like(speed)
    if mode == 'path' and math.isfinite(v_path_max):
        scale = np.minimum(1.0, v_path_max / sp)
    v = speed * scale
    a_t = a_t * scale * scale
    ds = 0.5 * (speed[1:] + speed[:-1]) * np.diff(t)
    s = np.concatenate(([0.0], np.cumsum(ds)))
    p = env.params
    phi = steady_roll_array(p, v, kappa)
    dt_eff = np.gradient(t) / np.maximum(scale, 1e-9)     # time per sample at speed v
    phi_rate = np.abs(np.gradient(phi)) / dt_eff
    return t, s, v, kappa, a_t, phi, phi_rate, env.kappa_max_array(v), env.roll_rate_limit(v)


def envelope_use(traj, env: Envelope, mode: str = 'tracking', samples: int = 4000,
                 v_path_max: float = math.inf) -> EnvelopeReport:
    """Return how much of ``env`` the reference uses (as :func:`check_envelope`, no refusal)."""
    t, s, v, kappa, a_t, phi, phi_rate, kmax, rr = _samples(traj, env, mode, samples,
                                                            v_path_max)
    return EnvelopeReport(float(v.min()), float(v.max()),
                          float(np.max(np.abs(kappa) / np.maximum(kmax, 1e-12))),
                          float(np.max(phi_rate / rr)), float(np.abs(a_t).max()),
                          float(np.abs(phi).max()))


def check_envelope(traj, env: Envelope, mode: str = 'tracking', samples: int = 4000,
                   v_path_max: float = math.inf) -> EnvelopeReport:
    """
    Refuse a reference that leaves ``env``; return how much of it the reference uses.

    Tracking: the reference's own time law. Path following: the velocity field runs the
    path at about ``|P'(tau)|`` (tau' = 1, capped at ``v_path_max``), so the same checks
    apply in tau. Each sample is checked for speed, turn radius (:meth:`Envelope.R_min`),
    roll rate of the steady-turn roll along the reference, and longitudinal acceleration.

    :raises EnvelopeError: the first limit exceeded, naming t (or tau), the arc length,
        the value and the limit
    """
    t, s, v, kappa, a_t, phi, phi_rate, kmax, rr = _samples(traj, env, mode, samples,
                                                            v_path_max)
    turn_use = np.abs(kappa) / np.maximum(kmax, 1e-12)
    rate_use = phi_rate / rr
    var = 'tau' if mode == 'path' else 't'
    name = getattr(traj, 'name', 'reference')
    deg = 180.0 / math.pi

    def where(i):
        return f'at {var} = {t[i]:.2f} s (arc length {s[i]:.1f} m, speed {v[i]:.2f} m/s)'

    def refuse(i, what):
        raise EnvelopeError(f'{name}: leaves the envelope of {env.name} {where(i)}: {what}')

    lo = v < env.v_min * (1.0 - 1e-9)
    if lo.any():
        refuse(int(np.argmax(lo)),
               f'speed below v_min {env.v_min:.2f} m/s ({env.config.v_min_factor:g} v*, '
               f'v* = {env.v_star:.2f} m/s: the EIC cannot balance by steering near v*)')
    hi = v > env.v_max * (1.0 + 1e-9)
    if hi.any():
        refuse(int(np.argmax(hi)), f'speed above v_max {env.v_max:.2f} m/s (the drive)')
    if turn_use.max() > 1.0:
        i = int(np.argmax(turn_use))
        refuse(i, f'turn radius {1.0 / abs(kappa[i]):.2f} m below R_min {1.0 / kmax[i]:.2f} m '
                  f'(limit: {env.limiting(v[i])}; steady lean {abs(phi[i]) * deg:.1f} deg)')
    if rate_use.max() > 1.0:
        i = int(np.argmax(rate_use))
        refuse(i, f'roll rate {phi_rate[i] * deg:.1f} deg/s above the limit '
                  f'{rr[i] * deg:.1f} deg/s (lean changes faster than steering can make them)')
    if np.abs(a_t).max() > env.a_long_max:
        i = int(np.argmax(np.abs(a_t)))
        refuse(i, f'longitudinal acceleration {abs(a_t[i]):.2f} m/s^2 above '
                  f'{env.a_long_max:.2f} m/s^2 (rear-tyre traction)')
    return EnvelopeReport(float(v.min()), float(v.max()), float(turn_use.max()),
                          float(rate_use.max()), float(np.abs(a_t).max()),
                          float(np.abs(phi).max()))


def dlc_speed_limit(env: Envelope, scale: Optional[float] = None, samples: int = 1500):
    """
    Return ``(v, scale)``: the top speed at which the ISO 3888-1 double lane change is inside.

    The course is scaled to the wheelbase (``scale = l / 2.7 m``, a car's wheelbase, unless
    given); speeds from ``v_min`` up in steps of 2 % of the range, then refined by bisection.
    ``v`` is ``nan`` if the course is outside even at ``v_min``.
    """
    from .references.spec import build_reference
    sc = float(scale if scale is not None else env.wheelbase / 2.7)

    def inside(v):
        tr = build_reference({'type': 'double_lane_change', 'speed': float(v), 'scale': sc})
        u = envelope_use(tr, env, samples=samples)
        return u.turn_use <= 1.0 and u.roll_rate_use <= 1.0 and u.v_max <= env.v_max
    if not inside(env.v_min):
        return math.nan, sc
    lo, hi = env.v_min, None
    for v in np.linspace(env.v_min, env.v_max, 51)[1:]:
        if inside(v):
            lo = v
        else:
            hi = v
            break
    if hi is None:
        return env.v_max, sc
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if inside(mid) else (lo, mid)
    return lo, sc


def main(argv=None) -> int:
    """Print the envelope table of parameter sets: ``python -m moto_control.envelope NAME...``."""
    import argparse
    from moto_dynamics.errors import MotoDynamicsError
    ap = argparse.ArgumentParser(prog='envelope', description=__doc__.splitlines()[1])
    ap.add_argument('params', nargs='*', default=['pocket_bike', 'table1_racing'],
                    help='parameter set names (config/params) or paths')
    args = ap.parse_args(argv)
    try:
        for i, name in enumerate(args.params):
            try:
                env = load_envelope(name)
            except (MotoDynamicsError, EnvelopeError) as exc:
                print(f'envelope: {exc}', file=sys.stderr)
                return 2
            if i:
                print()
            print(env.table())
            v_dlc, sc = dlc_speed_limit(env)
            mid = 0.5 * (env.v_min + env.v_max)
            print(f'ISO 3888-1 double lane change scaled by l / 2.7 m = {sc:.2f}: inside up to '
                  f'{v_dlc:.2f} m/s (mid speed {mid:.2f} m/s)')
        sys.stdout.flush()      # a reader that closed early (| head) shows here at the latest
    except BrokenPipeError:
        # the reader has what it wanted: end quietly (128 + SIGPIPE, as a killed writer),
        # stdout pointed at /dev/null so that the exit's own flush finds nothing to write
        import os
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    return 0


if __name__ == '__main__':
    sys.exit(main())
