"""
EIC trajectory tracking and balancing of the riderless motorcycle (Yi and Zhang, Sec. 4, App. C).

Designed on the plant of :mod:`moto_dynamics.lagrangian.model` (SAE: x forward, y right, z down),
whose model it reuses: ``eom_matrices`` for M, K_m, B_m and the plant's tyre law for forces.

Structure (one controller step, period ``dt``):

1. External state from the estimate: ``X, Y``, ``X' = R(psi) [v_rx, v_ry]``, and
   ``X'' = A``, the controller's own commanded acceleration of C2 in the ground frame
   (:class:`EICState`); the body accelerations of (44) are ``u_a = [a_rx, a_ry] =
   R(psi)^T A - psi_dot J [v_rx, v_ry]``, with ``psi_dot = sigma v_rx / l`` (5) and
   ``sigma = tan(steer) c_xi / c_phi`` (3). With ``speed_axis='reference'`` (the ``'agile'``
   preset) ``a_rx`` takes ``A`` along the reference velocity ``X_d'`` rather than along the
   heading: the roll loop turns the heading off the path on purpose (counter-steer, catch),
   and along the heading a centripetal ``A`` reads as braking (docs/errata.md).
2. External control (51) ``u_ext = Xd''' - b1 e - b2 e' - b3 e''`` and body jerks (54)
   ``[u_rx, u_ry] = R(psi)^T (-U + u_ext)`` with U of (47), ``u_psi^ext = 0``.
3. Internal equilibrium: the roll ``phi_e`` with ``F_phi = 0`` (55), tracked by the dynamic
   inverter (61) ``phi_e_hat' = -beta F_phi(phi_e_hat) + E`` (60); its directional
   derivatives ``L phi_e = E`` and ``L^2 phi_e`` (72) with (70)-(71).
4. Internal control (57)-(58): ``v_psiy = L^2 phi_e - a1 (phi - phi_e) - a2 (phi' - L phi_e)``,
   ``u_psiy = b u_psi + a_ry`` from the roll row, ``u_psi^int = (u_psiy - a_ry) / b``;
   combined control (59) ``u_j = [u_rx^ext, u_ry^ext, u_psi^int]``.
5. Actuators: ``omega_sigma = (l u_psi - sigma a_rx) / v_rx`` (inverse of the corrected (45)),
   steer rate from (4) ``steer_rate = omega_sigma c_phi / c_xi`` (or the exact inverse of
   (3)); the input transformation (43) gives the longitudinal forces that realise ``u_a``
   (Remark 3 when ``B_22`` is singular), the inverse tyre law at the loads of (32) the slip
   ratios, and ``omega = (v - lam v_bar) / r`` the wheel speeds (``v_bar = max(|v|, v_reg)``,
   the plant's regularised slip; ``omega = v (1 - lam) / r`` above ``v_reg``), plus a lead of
   ``tau_wheel a_rx / r`` for the plant's wheel-speed loop; the front never above free
   rolling. Then the states are integrated (explicit Euler): ``A += u_ext dt`` (after
   anti-windup), the inverter, and ``sigma_c += omega_sigma dt`` (reported).

Limits (:class:`EICFlags` says which bound): steer rate and steer stop; the slips at
``slip_margin`` of the peak (the acceleration state is taken back to what the tyres give,
never turning traction into braking); ``a_rx`` capped so that the front wheel's lag behind
free rolling stays below ``lag_slip_max``; the lateral acceleration ``psi' v + a_ry`` within
``a_ry_max``, ``g tan(phi_e_max)`` and what the steering lock can hold at the speed
(:func:`lateral_bound`: ``lock_fraction`` of the lock's ``sigma_max v^2 / l``, which turns no
tighter than ``l / (lock_fraction sigma_max)`` = 6.2 m for Table 1; or, ``lat_limit =
'roll_margin'``, the steady turn whose roll is ``roll_margin`` below the lock's,
:func:`lock_roll`), optionally with no lateral jerk beyond that bound (``jerk_antiwindup``).
:data:`EIC_PRESETS` names the option sets: ``'default'`` (eq. 68, tracking) and ``'agile'``
(tight turns at 3.5-5 m/s, eq. 69: the roll-margin bound, its jerk anti-windup and the speed
along the reference). Low
speed (see :func:`v_star`): below ``v* = sqrt(k_t l)`` (1.31 m/s for Table 1) the steering is
held straight and the EIC fades in over ``v_blend_width``; the lateral demand fades in over
``[v_lat_lo, v_lat_hi]``, the commanded ``a_ry`` of (58) over ``[v_cmd_lo, v_cmd_hi]``.

Re-derivation for the corrected plant (docs/errata.md, "Yi and Zhang (2012)"): the roll row of
``eom_matrices`` is (18) with ``M_11 = h^2 + I_x/m`` and an extra ``-J_s c s omega_sigma^2 /
(m c_xi^2)``. Dividing it by ``h c_phi`` gives, with ``h_eff = (h^2 + I_x/m)/h`` and
``k_t = g b l_t c_xi / (h l)``,

    (h_eff / c_phi) phi'' = g tan phi + k_t sigma - psi' v_rx + h psi'^2 s_phi
                            - J_s s_phi omega_sigma^2 / (m h c_xi^2) - (b u_psi + a_ry),

so the equilibrium (55) is unchanged (``F_phi`` is the right side without the J_s term at
``u_psi = 0``; ``k_t sigma`` is the paper's ``g b l_t psi' c_xi / (h v_rx)``) and only
(57a) changes (``h -> h_eff``, J_s term added with the previous ``omega_sigma``).

Lateral allocation (``EICConfig.allocation``):

- ``'paper'``: (43) as printed. ``B_22`` maps ``[F_fx, F_rx]`` to the (x, y) rows; only the
  front brake's lateral component ``sigma F_fx / sqrt(1 + sigma^2)`` can realise ``a_ry``.
  Used when ``|sigma| >= sigma_min``; else Remark 3. The front force is clipped to braking and
  to the tyre peak, and the flag ``a_ry_unrealised`` is raised when the y row cannot be met.
- ``'longitudinal'`` (default): Remark 3 at every sigma. ``a_ry`` stays a *virtual* input:
  it moves the equilibrium roll ``phi_e`` (55), and the internal loop turns the lean into yaw
  rate. See docs/errata.md for why: on this plant the lateral tyre forces stiffly hold
  ``v_ry`` near its quasi-static value, so a commanded ``a_ry`` costs a front braking force
  ``~ m a_ry / sigma`` (thousands of newtons at sigma = 0.03) that the tyre cannot give.

Passive front wheel (``front_passive`` of the controller's model, the Rutgers pocket bike:
rear-wheel drive, steering and rear-wheel speed its only inputs): the allocation is Remark 3
with every longitudinal force from the rear wheel, braking included; there is no front lag
drag (the free wheel rolls at zero slip) and no ``lag_slip_max`` cap on ``a_rx``; the front
command ``EICOutput.omega_f`` is nan (not used: the command names only steering and
rear_wheel).

Remark 3 split: traction from the rear wheel only; braking shared in proportion to the normal
loads (32), i.e. equal friction use front and rear. With point contacts at road level the
pitch moment about G of the longitudinal forces is ``h (F_fx + F_rx)`` whatever the split, so
"no net moment about G" cannot select the split; the load-proportional split is the one for
which each wheel's contact-force resultant is parallel to the total.
"""

from dataclasses import dataclass, field
from functools import cached_property
import math
from typing import NamedTuple, Optional

from moto_dynamics.lagrangian.model import eom_matrices
from moto_dynamics.lagrangian.model import tyre_forces as plant_tyre_forces
from moto_dynamics.lagrangian.tyre import coupled_longitudinal
from moto_dynamics.params import LagrangianParams, P
import numpy as np

from ..errors import ControllerError, GainError
from ..references import smoothstep7

__all__ = ['EICGains', 'EICConfig', 'EIC_PRESETS', 'BikeState', 'EICState', 'EICFlags',
           'EICOutput', 'sigma_from_steer', 'steer_rate_from_omega_sigma',
           'omega_sigma_from_steer_rate', 'external_state',
           'external_control', 'U_term', 'body_jerk', 'F_phi', 'dF_phi_dphi', 'E_inverter',
           'lie_u_ext', 'lie_u_body', 'L2_phi_e', 'internal_control', 'solve_phi_e',
           'v_star', 'lock_roll', 'lock_lateral_accel', 'lateral_bound', 'Allocation',
           'input_transformation', 'eic_init', 'eic_step', 'EICController', 'capsize_rate',
           'ROLL_RATE_CAPSIZE_FRACTION']

# plain-int indices of the parameter vector (an IntEnum index costs 3x a plain int)
_P_F_z0 = int(P.F_z0)
_P_I_x = int(P.I_x)
_P_J_s = int(P.J_s)
_P_a_1 = int(P.a_1)
_P_b = int(P.b)
_P_coupled = int(P.coupled)
_P_front_passive = int(P.front_passive)
_P_g = int(P.g)
_P_h = int(P.h)
_P_k_lambda = int(P.k_lambda)
_P_l = int(P.l)
_P_l_t = int(P.l_t)
_P_lam_sm = int(P.lam_sm)
_P_m = int(P.m)
_P_omega_max = int(P.omega_max)
_P_r = int(P.r)
_P_steer_max = int(P.steer_max)
_P_steer_rate_max = int(P.steer_rate_max)
_P_tau_wheel = int(P.tau_wheel)
_P_v_reg = int(P.v_reg)
_P_xi = int(P.xi)


# ----------------------------------------------------------------------------------------
# Configuration, inputs and states
# ----------------------------------------------------------------------------------------

#: the roll rate a reference may ask, as a fraction of the capsize rate [rad]
#: (moto_control.envelope); also a starting point for ``EICConfig.roll_rate_max``
ROLL_RATE_CAPSIZE_FRACTION = 0.25


def capsize_rate(params) -> float:
    """Return the bike's upright capsize rate ``sqrt(m g h / (m h^2 + I_x))`` [1/s]."""
    return math.sqrt(params.m * params.g * params.h / (params.m * params.h ** 2 + params.I_x))


@dataclass(frozen=True)
class EICGains:
    """
    EIC gains: external (51), internal (57b) and inverter (61).

    ``s^3 + b3 s^2 + b2 s + b1`` and ``s^2 + a2 s + a1`` must be Hurwitz. Defaults
    (``from_poles(1.2, 8.0, 4.0)``): external poles at -1.2 rad/s (triple), internal at -8 rad/s
    (double: 6.7x faster than the external loop and above the 3.7 rad/s capsize rate of the
    Table 1 bike), inverter ``beta g = 39 /s`` (stable under explicit Euler at 100 Hz:
    ``beta g dt < 2``). Chosen by closed-loop sweeps on the eq. (68) start from 0.1 m/s
    (docs/errata.md): faster external poles (1.6-3 rad/s) lose the bike in the 2-4 m/s
    transition, where the steer-rate limit binds; internal poles 8-11 rad/s all work.
    """

    b1: float = 1.728    #: position gain [1/s^3]
    b2: float = 4.32     #: velocity gain [1/s^2]
    b3: float = 3.6      #: acceleration gain [1/s]
    a1: float = 64.0     #: roll gain [1/s^2]
    a2: float = 16.0     #: roll-rate gain [1/s]
    beta: float = 4.0    #: inverter gain [rad s / m]

    def __post_init__(self):
        """Check the Hurwitz conditions (Routh) and the inverter gain."""
        if not (self.b1 > 0 and self.b2 > 0 and self.b3 > 0 and self.b3 * self.b2 > self.b1):
            raise GainError(f's^3 + {self.b3} s^2 + {self.b2} s + {self.b1} is not Hurwitz '
                            '(need b1, b2, b3 > 0 and b3 b2 > b1)')
        if not (self.a1 > 0 and self.a2 > 0):
            raise GainError(f's^2 + {self.a2} s + {self.a1} is not Hurwitz (need a1, a2 > 0)')
        if not self.beta > 0:
            raise GainError(f'inverter gain beta must be > 0, got {self.beta}')

    @classmethod
    def from_poles(cls, p_ext: float, p_int: float, beta: float = 4.0) -> 'EICGains':
        """Return gains with a triple external pole at ``-p_ext`` and a double internal one."""
        return cls(p_ext ** 3, 3 * p_ext ** 2, 3 * p_ext, p_int ** 2, 2 * p_int, beta)

    @classmethod
    def for_bike(cls, params, ext_ratio: float = 0.33, int_ratio: float = 2.8,
                 beta: float = 4.0) -> 'EICGains':
        """
        Return gains placed relative to the bike's capsize rate ``sqrt(m g h / (m h^2 + I_x))``.

        Internal (roll) poles at ``int_ratio`` times the capsize rate (double), external at
        ``ext_ratio`` times it (triple). Table 1 (3.65 /s): -1.2 and -10.2 rad/s (the paper
        tuning has -8); the pocket bike (4.87 /s): -1.6 and -13.6 rad/s. ``int_ratio`` 2.8
        rather than 2.2: on the random suite (bench_envelope, 50 cases per bike) the quick
        manoeuvres in tracking lose 5-10 mm of cross-track error (pocket p95 0.256 ->
        0.248 m, Table 1 0.452 -> 0.440 m), every case still up (docs/errata.md).

        :param params: the controller's ``LagrangianParams``
        :param ext_ratio: external poles / capsize rate [1]
        :param int_ratio: internal poles / capsize rate [1]
        :param beta: inverter gain [rad s / m]
        """
        lam = capsize_rate(params)
        return cls.from_poles(ext_ratio * lam, int_ratio * lam, beta)


#: Named option sets of :class:`EICConfig` (:meth:`EICConfig.preset`).
#:
#: - ``'bike'`` (the default of the node and of scenarios): everything derived from the
#:   bike's parameter set (:meth:`EICConfig.for_bike`), for any set and any reference inside
#:   its envelope (:mod:`moto_control.envelope`).
#: - ``'paper'`` (alias ``'default'``, the first round's default): the eq. (68) tuning on the
#:   Table 1 bike, kept so that the paper's runs keep their figures.
#: - ``'agile'``: ``'paper'`` with the eq. (69) options: tight turns at low speed (R = 3.4 m
#:   at 3.5-5 m/s, 50-70 % of the steering lock). The paper bound (0.35 of the lock) turns no
#:   tighter than 6.2 m; the roll-margin bound follows what the lock can hold at the speed;
#:   along the heading the speed command brakes in a tight turn (docs/errata.md, "Eq. (69)").
#:   On eq. (68) it moves the cross-track error from 0.217 to 0.234 m.
EIC_PRESETS = {
    'bike': None,
    'paper': {},
    'default': {},
    'agile': {'lat_limit': 'roll_margin', 'jerk_antiwindup': True, 'speed_axis': 'reference'},
}


@dataclass(frozen=True)
class EICConfig:
    """Controller configuration: model parameters, gains, allocation and limits."""

    params: LagrangianParams = field(default_factory=LagrangianParams)  #: controller's model
    gains: EICGains = field(default_factory=EICGains)
    allocation: str = 'longitudinal'     #: 'longitudinal' (Remark 3 always) or 'paper' (43)
    steer_map: str = 'eq4'               #: 'eq4' (small angle) or 'exact' inverse of (3)
    roll_a_ry: str = 'commanded'         #: a_ry in (57)-(58): 'commanded' (58) or 'physical'
    front_drag: str = 'model'            #: front lag drag: 'model', 'measured' or 'none'
    sigma_min: float = 0.02              #: |sigma| below which (43) uses Remark 3 [1]
    v_min: float = 1.0                   #: speed floor in the 1/v_rx terms [m/s]
    v_blend_width: float = 0.5           #: EIC steering fades in over [v*, v* + width] [m/s]
    k_centre: float = 2.0                #: below v*: steering re-centring rate [1/s]
    v_lat_lo: float = 1.5                #: below: no lateral (path) demand [m/s]
    v_lat_hi: float = 5.0                #: above: full lateral demand [m/s]
    lat_limit: str = 'lock_fraction'     #: lateral bound: 'lock_fraction' or 'roll_margin'
    roll_margin: float = math.radians(8.0)  #: steady roll kept below the lock's roll [rad]
    lock_fraction: float = 0.35          #: 'lock_fraction': share of sigma_max v^2/l [1]
    jerk_antiwindup: bool = False        #: no lateral jerk beyond the lateral bound
    speed_axis: str = 'heading'          #: a_rx is A along the 'heading' or 'reference' velocity
    v_cmd_lo: float = 4.0                #: 'commanded' a_ry in (58) fades in from [m/s]
    v_cmd_hi: float = 8.0                #: ... to [m/s]
    phi_e_max: float = math.radians(45.0)    #: clamp of the equilibrium roll [rad]
    a_rx_max: float = 6.0                #: |a_rx| state clamp [m/s^2]
    lag_slip_max: float = 0.05           #: front lag slip allowed when accelerating [1]
    a_ry_max: float = 6.0                #: |a_ry| state clamp [m/s^2]
    u_j_max: float = 30.0                #: |u_rx|, |u_ry| clamp [m/s^3]
    steer_margin: float = math.radians(1.0)  #: stop steering further this close to the stop
    slip_margin: float = 0.95            #: use this fraction of the peak slip [1]
    v_int_lo: float = 0.0                #: below: internal poles times int_boost [m/s]
    v_int_hi: float = 0.0                #: above: internal poles as given; 0: no boost [m/s]
    int_boost: float = 1.0               #: low-speed factor on the internal (roll) poles [1]
    steer_filter_tau: float = 0.0        #: steer-rate command roll-off (2 stages); 0: off [s]
    v_filter_lo: float = 0.0             #: below: the roll-off fully on [m/s]
    v_filter_hi: float = 0.0             #: above: no roll-off; 0: on at every speed [m/s]
    steer_filter_tau_fast: float = 0.0   #: roll-off time constant from v_filter_lo; 0: the same
    v_tau_lo: float = 0.0                #: the time constant fades over [v_tau_lo, v_filter_lo]
    roll_rate_max: float = 0.0           #: slew limit of phi_e (0: off) [rad/s]

    def __post_init__(self):
        """Validate the options."""
        if self.allocation not in ('longitudinal', 'paper'):
            raise ControllerError(f"allocation must be 'longitudinal' or 'paper', "
                                  f'got {self.allocation!r}')
        if self.steer_map not in ('eq4', 'exact'):
            raise ControllerError(f"steer_map must be 'eq4' or 'exact', got {self.steer_map!r}")
        if self.lat_limit not in ('lock_fraction', 'roll_margin'):
            raise ControllerError(f"lat_limit must be 'lock_fraction' or 'roll_margin', "
                                  f'got {self.lat_limit!r}')
        if self.speed_axis not in ('reference', 'heading'):
            raise ControllerError(f"speed_axis must be 'reference' or 'heading', "
                                  f'got {self.speed_axis!r}')
        if self.roll_a_ry not in ('physical', 'commanded'):
            raise ControllerError(f"roll_a_ry must be 'physical' or 'commanded', "
                                  f'got {self.roll_a_ry!r}')
        if self.front_drag not in ('model', 'measured', 'none'):
            raise ControllerError(f"front_drag must be 'model', 'measured' or 'none', "
                                  f'got {self.front_drag!r}')
        if not (self.v_min > 0.0 and self.sigma_min >= 0.0 and 0.0 < self.slip_margin <= 1.0):
            raise ControllerError('need v_min > 0, sigma_min >= 0, 0 < slip_margin <= 1')
        if not self.roll_margin >= 0.0:
            raise ControllerError(f'need roll_margin >= 0, got {self.roll_margin}')
        if not (math.isfinite(self.int_boost) and self.int_boost > 0.0):
            raise ControllerError(f'need int_boost > 0, got {self.int_boost}')
        if not (math.isfinite(self.steer_filter_tau) and self.steer_filter_tau >= 0.0):
            raise ControllerError(f'need steer_filter_tau >= 0 [s], got {self.steer_filter_tau}')
        if not (math.isfinite(self.steer_filter_tau_fast) and self.steer_filter_tau_fast >= 0.0):
            raise ControllerError(f'need steer_filter_tau_fast >= 0 [s], got '
                                  f'{self.steer_filter_tau_fast}')
        if self.steer_filter_tau_fast > 0.0 and not 0.0 <= self.v_tau_lo < self.v_filter_lo:
            raise ControllerError(f'steer-rate roll-off: need 0 <= v_tau_lo < v_filter_lo [m/s] '
                                  f'with steer_filter_tau_fast, got {self.v_tau_lo}, '
                                  f'{self.v_filter_lo}')
        if self.v_filter_hi != 0.0 and not 0.0 <= self.v_filter_lo < self.v_filter_hi:
            raise ControllerError(f'steer-rate roll-off: need 0 <= v_filter_lo < v_filter_hi '
                                  f'[m/s] (or v_filter_hi = 0: every speed), got '
                                  f'{self.v_filter_lo}, {self.v_filter_hi}')
        if not (math.isfinite(self.roll_rate_max) and self.roll_rate_max >= 0.0):
            raise ControllerError(f'need roll_rate_max >= 0 [rad/s] (0: off), got '
                                  f'{self.roll_rate_max}')
        if self.v_int_hi != 0.0 and not 0.0 <= self.v_int_lo < self.v_int_hi:
            raise ControllerError(f'internal-pole boost: need 0 <= v_int_lo < v_int_hi [m/s] '
                                  f'(or v_int_hi = 0: off), got {self.v_int_lo}, '
                                  f'{self.v_int_hi}')

    @classmethod
    def for_bike(cls, params: LagrangianParams, **kwargs) -> 'EICConfig':
        """
        Return the configuration derived from the bike's own parameters (the default).

        Speeds in units of the bike's ``v* = sqrt(k_t l)`` (:func:`v_star`): the EIC steering
        fades in over ``[v*, 1.2 v*]``, the lateral demand over ``[1.2 v*, 1.45 v*]`` (below
        the envelope's ``v_min = 1.5 v*``), the commanded ``a_ry`` of (58) over
        ``[3 v*, 6 v*]``; gains from the capsize rate (:meth:`EICGains.for_bike`); the
        steer-rate command rolled off (two first-order stages of ``steer_filter_tau`` =
        30 ms below ``2 v*``, shortening to 20 ms at ``3 v*``, ``steer_filter_tau_fast``, for
        delay margin), the roll-off fading out from ``3 v*`` by ``4 v*``: below about 3.5 v* the
        roll loop's rate feedback destabilises the plant's roll/side-slip mode (70-95 rad/s),
        and without the roll-off the loop sits in a steer-rate limit cycle (docs/errata.md,
        "Low speed from 1.5 v*"); the internal-pole boost (``int_boost``) is off (1): it
        made that mode more unstable; the slew limit of ``phi_e`` (``roll_rate_max``)
        is off: it keeps some upright starts on a curve up and loses others at high speed
        (docs/errata.md, "Upright starts on a curve"); the
        lateral bound at ``lock_fraction`` = 0.85 of the lock (above the envelope's 0.7, so
        that the loop keeps authority for corrections), no lateral jerk beyond it, and the
        speed held along the reference. ``kwargs`` override any field.
        """
        vs = v_star(params.to_array().tolist())
        kw = {'params': params, 'gains': EICGains.for_bike(params), 'v_blend_width': 0.2 * vs,
              'v_lat_lo': 1.2 * vs, 'v_lat_hi': 1.45 * vs, 'v_cmd_lo': 3.0 * vs,
              'v_cmd_hi': 6.0 * vs, 'lat_limit': 'lock_fraction', 'lock_fraction': 0.85,
              'jerk_antiwindup': True, 'speed_axis': 'reference', 'roll_a_ry': 'physical',
              'a_ry_max': 10.0, 'v_int_lo': 1.7 * vs, 'v_int_hi': 2.5 * vs, 'int_boost': 1.0,
              'steer_filter_tau': 0.03, 'v_filter_lo': 3.0 * vs, 'v_filter_hi': 4.0 * vs,
              'steer_filter_tau_fast': 0.02, 'v_tau_lo': 2.0 * vs}
        kw.update(kwargs)
        return cls(**kw)

    @classmethod
    def preset(cls, name: str, **kwargs) -> 'EICConfig':
        """Return the configuration of :data:`EIC_PRESETS` ``name``, with ``kwargs`` on top."""
        if name not in EIC_PRESETS:
            raise ControllerError(f'unknown EIC preset {name!r}; known: {sorted(EIC_PRESETS)}')
        if EIC_PRESETS[name] is None:
            kw = dict(kwargs)
            return cls.for_bike(kw.pop('params', LagrangianParams()), **kw)
        return cls(**{**EIC_PRESETS[name], **kwargs})

    @cached_property
    def p(self) -> np.ndarray:
        """Return the packed parameter vector of the controller's model (for numba calls)."""
        return self.params.to_array()

    @cached_property
    def pt(self) -> tuple:
        """Return the same parameters as a tuple of Python floats (fast scalar arithmetic)."""
        return tuple(self.params.to_array().tolist())


class BikeState(NamedTuple):
    """Estimated bike state the controller reads (SAE, SI): sensor quantities only."""

    X: float             #: C2 position [m]
    Y: float             #: C2 position [m]
    psi: float           #: yaw [rad]
    phi: float           #: roll [rad]
    phi_dot: float       #: roll rate [rad/s]
    v_rx: float          #: C2 longitudinal velocity [m/s]
    v_ry: float          #: C2 lateral velocity [m/s]
    steer: float         #: steer angle about the steering axis [rad]
    steer_rate: float = 0.0  #: steer rate [rad/s]
    omega_f: float = math.nan  #: front wheel spin [rad/s] (nan: not measured)
    omega_r: float = math.nan  #: rear wheel spin [rad/s] (nan: not measured)


class EICState(NamedTuple):
    """
    The controller's own integrated states.

    The commanded acceleration of C2 is kept in the ground frame, ``A = [X'', Y'']``,
    integrated with the external control (51). The body accelerations of (44) follow as
    ``[a_rx, a_ry] = R(psi)^T A - psi' J [v_rx, v_ry]``; with ``u_psi = 0`` this is the
    paper's integration of (54), but the yaw acceleration of the internal control then
    does not leak into the commanded acceleration (a body-frame ``a_ry`` would turn the
    roll loop's own yaw rate into more demanded lean: positive feedback).
    """

    A_X: float           #: commanded C2 acceleration along X (ground frame) [m/s^2]
    A_Y: float           #: commanded C2 acceleration along Y (ground frame) [m/s^2]
    phi_e: float         #: inverter estimate of the equilibrium roll (61) [rad]
    sigma_c: float       #: integral of the commanded omega_sigma (17) [1]
    omega_sigma: float   #: last commanded omega_sigma [1/s]
    sr_f1: float = 0.0   #: steer-rate roll-off, first stage (steer_filter_tau) [rad/s]
    sr_f2: float = 0.0   #: ... second stage [rad/s]


class EICFlags(NamedTuple):
    """Which limits bound in a step (False: none)."""

    remark3: bool = False            #: straight-running split of (43) used
    a_ry_unrealised: bool = False    #: 'paper': the y row of (43) could not be met
    front_saturated: bool = False    #: front braking slip at its peak
    rear_saturated: bool = False     #: rear slip at its peak
    steer_rate_limited: bool = False  #: steer-rate command clipped
    steer_angle_limited: bool = False  #: steering held at the stop
    low_speed: bool = False          #: v_rx < v_min: 1/v terms use v_min
    phi_e_limited: bool = False      #: equilibrium roll clipped
    accel_limited: bool = False      #: a_rx/a_ry state or jerk clipped
    wheel_limited: bool = False      #: wheel-speed command clipped

    def any_bound(self) -> bool:
        """Return True if any limit bound."""
        return any(self)


class EICOutput(NamedTuple):
    """Command and diagnostics of one step."""

    steer_rate: float    #: steer-rate command [rad/s]
    omega_f: float       #: front wheel-speed command [rad/s] (nan: passive front, unused)
    omega_r: float       #: rear wheel-speed command [rad/s]
    omega_sigma: float   #: virtual steering velocity (17) [1/s]
    u_rx: float          #: body jerk x (54) [m/s^3]
    u_ry: float          #: body jerk y (54) [m/s^3]
    u_psi: float         #: yaw acceleration (58) [rad/s^2]
    phi_e: float         #: equilibrium roll estimate [rad]
    L_phi_e: float       #: L phi_e (60) [rad/s]
    L2_phi_e: float      #: L^2 phi_e (72) [rad/s^2]
    lam_fs: float        #: commanded front slip (braking > 0) [1]
    lam_rs: float        #: commanded rear slip [1]
    F_fx: float          #: allocated front force, wheel frame [N]
    F_rx: float          #: allocated rear force [N]
    a_rx: float          #: commanded u_a[0] = v_rx' (44) [m/s^2]
    a_ry: float          #: commanded u_a[1] = v_ry' (44) [m/s^2]
    flags: EICFlags


# ----------------------------------------------------------------------------------------
# Kinematics (3)-(5), (44)-(47)
# ----------------------------------------------------------------------------------------

def sigma_from_steer(steer: float, phi: float, xi: float) -> float:
    """Return ``sigma = tan(steer) c_xi / c_phi`` (eq. 3) [1]."""
    return math.tan(steer) * math.cos(xi) / math.cos(phi)


def steer_rate_from_omega_sigma(omega_sigma: float, phi: float, xi: float, steer: float = 0.0,
                                phi_dot: float = 0.0, exact: bool = False) -> float:
    """
    Return the steer rate [rad/s] for ``omega_sigma`` [1/s].

    ``exact=False``: eq. (4), ``steer_rate = omega_sigma c_phi / c_xi``. ``exact=True``: the
    inverse of the time derivative of (3), ``omega_sigma = c_xi (steer_rate sec^2(steer) /
    c_phi + tan(steer) s_phi phi_dot / c_phi^2)``.
    """
    c = math.cos(phi)
    if not exact:
        return omega_sigma * c / math.cos(xi)
    cs = math.cos(steer)
    return cs * cs * c * (omega_sigma / math.cos(xi) - math.tan(steer) * math.sin(phi)
                          * phi_dot / (c * c))


def omega_sigma_from_steer_rate(steer_rate: float, phi: float, xi: float, steer: float = 0.0,
                                phi_dot: float = 0.0, exact: bool = False) -> float:
    """Return ``omega_sigma`` [1/s] for a steer rate [rad/s] (inverse of the function above)."""
    c = math.cos(phi)
    if not exact:
        return steer_rate * math.cos(xi) / c
    cs = math.cos(steer)
    return math.cos(xi) * (steer_rate / (cs * cs * c) + math.tan(steer) * math.sin(phi)
                           * phi_dot / (c * c))


def external_state(psi, psi_dot, v_rx, v_ry, a_rx, a_ry):
    """
    Return ``(X', Y', X'', Y'')`` from body velocities and accelerations (44)-(46).

    ``[X', Y'] = R(psi) v_b`` and ``[X'', Y''] = R(psi) (a_b + psi' J v_b)`` with
    ``J = [[0, -1], [1, 0]]``.
    """
    c, s = math.cos(psi), math.sin(psi)
    Xd = c * v_rx - s * v_ry
    Yd = s * v_rx + c * v_ry
    ax = a_rx - psi_dot * v_ry
    ay = a_ry + psi_dot * v_rx
    return Xd, Yd, c * ax - s * ay, s * ax + c * ay


def external_control(ref, X, Y, Xd, Yd, Xdd, Ydd, g: EICGains):
    """
    Return ``(u_X, u_Y)`` of eq. (51) [m/s^3].

    :param ref: (5, 2) reference ``[pos, vel, acc, jerk, snap]``
    """
    uX = (ref[3][0] - g.b1 * (X - ref[0][0]) - g.b2 * (Xd - ref[1][0])
          - g.b3 * (Xdd - ref[2][0]))
    uY = (ref[3][1] - g.b1 * (Y - ref[0][1]) - g.b2 * (Yd - ref[1][1])
          - g.b3 * (Ydd - ref[2][1]))
    return uX, uY


def U_term(psi, psi_dot, v_rx, v_ry, a_rx, a_ry):
    """Return ``U`` of eq. (47) (jerk of ``R(psi) v_b`` at zero body jerk and u_psi)."""
    c, s = math.cos(psi), math.sin(psi)
    Ux = (-2 * a_rx * s - 2 * a_ry * c - v_rx * psi_dot * c + v_ry * psi_dot * s) * psi_dot
    Uy = (2 * a_rx * c - 2 * a_ry * s - v_rx * psi_dot * s - v_ry * psi_dot * c) * psi_dot
    return Ux, Uy


def body_jerk(psi, Ux, Uy, uX, uY):
    """Return ``(u_rx, u_ry)`` of eq. (54): ``R(psi)^T (-U + u_ext)`` (``u_psi^ext = 0``)."""
    c, s = math.cos(psi), math.sin(psi)
    jx, jy = uX - Ux, uY - Uy
    return c * jx + s * jy, -s * jx + c * jy


# ----------------------------------------------------------------------------------------
# Internal equilibrium (55), inverter (60)-(61), directional derivatives (70)-(72)
# ----------------------------------------------------------------------------------------

def _k_t(p):
    """Return ``k_t = g b l_t c_xi / (h l)`` [m/s^2], the trail term of (55) per unit sigma."""
    return p[_P_g] * p[_P_b] * p[_P_l_t] * math.cos(p[_P_xi]) / (p[_P_h] * p[_P_l])


def F_phi(phi, sigma, v_rx, psi_dot, a_ry, p):
    """
    Return ``F_phi`` of eq. (55) [m/s^2] (its zero is the equilibrium roll).

    ``F = g tan phi + k_t sigma - psi' v_rx + h psi'^2 s_phi - a_ry``; ``k_t sigma`` is the
    printed ``g b l_t psi' c_xi / (h v_rx)`` and ``-psi' v + h psi'^2 s_phi`` the printed
    ``-(1 - h psi' s_phi / v_rx) psi' v_rx``.
    """
    return (p[_P_g] * math.tan(phi) + _k_t(p) * sigma - psi_dot * v_rx
            + p[_P_h] * psi_dot * psi_dot * math.sin(phi) - a_ry)


def dF_phi_dphi(phi, psi_dot, p):
    """
    Return ``dF_phi/dphi = g sec^2 phi + h psi'^2 c_phi`` [m/s^2/rad].

    Erratum: (60) and (72) print ``h psi' c_phi`` (the square is missing).
    """
    c = math.cos(phi)
    return p[_P_g] / (c * c) + p[_P_h] * psi_dot * psi_dot * c


def E_inverter(phi_e, sigma, v_rx, psi_dot, a_rx, u_ry, p, v_min=1e-6):
    """
    Return ``E`` of eq. (60): ``d phi_e / dt`` along N_ext (psi' constant) [rad/s].

    ``E = (k_t sigma a_rx / v + psi' a_rx + u_ry) / (g sec^2 phi_e + h psi'^2 c)``; the first
    term is the printed ``g b l_t c_xi psi' v_rx' / (h v_rx^2)`` (``sigma / v = l psi' / v^2``).
    """
    v = max(v_rx, v_min)
    num = _k_t(p) * sigma * a_rx / v + psi_dot * a_rx + u_ry
    return num / dF_phi_dphi(phi_e, psi_dot, p)


def solve_phi_e(sigma, v_rx, psi_dot, a_ry, p, phi0=0.0, tol=1e-13):
    """Return the root of ``F_phi = 0`` (55) by Newton's method [rad]."""
    phi = phi0
    for _ in range(50):
        f = F_phi(phi, sigma, v_rx, psi_dot, a_ry, p)
        step = f / dF_phi_dphi(phi, psi_dot, p)
        phi = min(max(phi - step, -1.5), 1.5)
        if abs(step) < tol:
            return phi
    raise ControllerError('F_phi = 0 (55) did not converge')


def lie_u_ext(ref, uX, uY, Xd, Yd, Xdd, Ydd, g: EICGains):
    """
    Return ``(L u_X, L u_Y)`` (Appendix C) [m/s^4].

    ``L u_X = Xd'''' - b3 (u_X - Xd''') - b1 (X' - Xd') - b2 (X'' - Xd'')``.
    """
    LuX = (ref[4][0] - g.b3 * (uX - ref[3][0]) - g.b1 * (Xd - ref[1][0])
           - g.b2 * (Xdd - ref[2][0]))
    LuY = (ref[4][1] - g.b3 * (uY - ref[3][1]) - g.b1 * (Yd - ref[1][1])
           - g.b2 * (Ydd - ref[2][1]))
    return LuX, LuY


def lie_u_body(psi, psi_dot, a_rx, a_ry, u_rx, u_ry, uX, uY, LuX, LuY):
    """
    Return ``(L u_rx^ext, L u_ry^ext)`` of eqs. (70)-(71) as printed (final forms).

    ``L u_rx = a_rx psi'^2 + (2 u_ry - u_X s + u_Y c) psi' + L u_X c + L u_Y s``;
    ``L u_ry = a_ry psi'^2 - (2 u_rx + u_X c + u_Y s) psi' - L u_X s + L u_Y c``.
    (The intermediate line of (70) misses a ``-psi'^3 R' v_b`` term of ``L U``; the final
    forms are right, see test/test_eic.py.)
    """
    c, s = math.cos(psi), math.sin(psi)
    Lurx = a_rx * psi_dot ** 2 + (2 * u_ry - uX * s + uY * c) * psi_dot + LuX * c + LuY * s
    Lury = a_ry * psi_dot ** 2 - (2 * u_rx + uX * c + uY * s) * psi_dot - LuX * s + LuY * c
    return Lurx, Lury


def L2_phi_e(phi_e, sigma, v_rx, psi_dot, a_rx, u_rx, L_ury, L_phi, p, v_min=1e-6):
    """
    Return ``L^2 phi_e`` of eq. (72), corrected [rad/s^2].

    ``[k_t sigma (u_rx - 2 a_rx^2 / v) / v + psi' u_rx + L u_ry
    + (h psi'^2 s - 2 g sec^2 tan) (L phi_e)^2] / (g sec^2 + h psi'^2 c)``.
    Errata of (72): ``h psi'`` for ``h psi'^2`` (twice) and ``psi' u_rx`` for
    ``psi' u_rx / v^2`` in the trail term.
    """
    v = max(v_rx, v_min)
    c = math.cos(phi_e)
    sec2 = 1.0 / (c * c)
    h = p[_P_h]
    num = (_k_t(p) * sigma * (u_rx - 2.0 * a_rx * a_rx / v) / v + psi_dot * u_rx + L_ury
           + (h * psi_dot ** 2 * math.sin(phi_e) - 2.0 * p[_P_g] * sec2 * math.tan(phi_e))
           * L_phi * L_phi)
    return num / dF_phi_dphi(phi_e, psi_dot, p)


def internal_control(phi, phi_dot, sigma, v_rx, psi_dot, a_ry, phi_e, L_phi, L2_phi,
                     omega_sigma_prev, g: EICGains, p, k_int=1.0):
    """
    Return ``(u_psi^int, u_psiy^int, v_psiy)`` of eqs. (57)-(58) for the corrected roll row.

    ``v_psiy = L^2 phi_e - a1 (phi - phi_e) - a2 (phi' - L phi_e)`` (57b), with the internal
    poles times ``k_int`` (``a1 k_int^2``, ``a2 k_int``; 1: the gains as given);
    ``u_psiy = g tan phi + k_t sigma - psi' v + h psi'^2 s - J_s s omega_sigma^2 /
    (m h c_xi^2) - (h_eff / c_phi) v_psiy`` (57a; the paper's ``h`` is ``h_eff`` here);
    ``u_psi = (u_psiy - a_ry) / b`` (58).
    """
    a1, a2 = g.a1, g.a2
    if k_int != 1.0:
        a1, a2 = a1 * k_int * k_int, a2 * k_int
    v_psiy = L2_phi - a1 * (phi - phi_e) - a2 * (phi_dot - L_phi)
    h = p[_P_h]
    h_eff = (h * h + p[_P_I_x] / p[_P_m]) / h
    c = math.cos(phi)
    s = math.sin(phi)
    cxi = math.cos(p[_P_xi])
    G = (p[_P_g] * math.tan(phi) + _k_t(p) * sigma - psi_dot * v_rx + h * psi_dot ** 2 * s
         - p[_P_J_s] * s * omega_sigma_prev ** 2 / (p[_P_m] * h * cxi * cxi))
    u_psiy = G - h_eff * v_psiy / c
    return (u_psiy - a_ry) / p[_P_b], u_psiy, v_psiy


# ----------------------------------------------------------------------------------------
# Input transformation (43), Remark 3, inverse tyre law
# ----------------------------------------------------------------------------------------

def v_star(p) -> float:
    """
    Return ``v* = sqrt(k_t l)`` [m/s], where the trail and centrifugal effects of sigma cancel.

    Linearised upright (``a_rx = 0``): ``h_eff phi'' = g phi + (k_t - v^2 / l) sigma -
    (b v / l) omega_sigma`` and ``sigma' = omega_sigma``, so ``phi / omega_sigma = (beta -
    gamma s) / (s (s^2 - alpha))`` with ``alpha = g / h_eff``, ``beta = (k_t - v^2/l) / h_eff``,
    ``gamma = b v / (l h_eff)``. Below ``v*`` the zero ``beta / gamma`` is in the right half
    plane; it meets the capsize pole ``sqrt(alpha)`` (uncontrollable capsize) at
    ``v^2 + sqrt(alpha) b v - k_t l = 0`` (0.50 m/s for Table 1) and stays below it up to
    ``v*`` (1.31 m/s). The EIC law, whose input is the yaw acceleration, has the steering
    sigma as zero dynamics with rate ``(k_t l - v^2) / (b v)``: unstable below ``v*``.
    """
    return math.sqrt(_k_t(p) * p[_P_l])


def lock_roll(v: float, p) -> float:
    """
    Return the steady-turn roll at the steering lock at speed ``v`` [rad] (0 below ``v*``).

    The root of (55) at ``u_psi = a_ry = 0`` with ``sigma_L = tan(steer_max) c_xi / c_phi``
    (3) and ``psi' = sigma_L v / l``: multiplied by ``c_phi``,
    ``g s_phi + h S^2 v^2 tan(phi) / l^2 - S (v^2 / l - k_t) = 0``, ``S = tan(steer_max)
    c_xi``. A bike leaned further than this at speed ``v`` cannot be righted by steering.
    """
    g, h, wb = p[_P_g], p[_P_h], p[_P_l]
    S = math.tan(p[_P_steer_max]) * math.cos(p[_P_xi])
    c0 = S * (v * v / wb - _k_t(p))
    if c0 <= 0.0:
        return 0.0
    k2 = h * S * S * v * v / (wb * wb)
    # G(phi) = g s_phi + k2 tan(phi) - c0 rises on (0, pi/2); as s_phi <= tan(phi), the root
    # lies in [atan(q), min(asin(q), atan(c0 / k2))], q = c0 / (g + k2): safeguarded Newton
    q = c0 / (g + k2)
    lo, hi = math.atan(q), math.atan(c0 / k2)
    if q < 1.0:
        hi = min(hi, math.asin(q))
    phi = lo
    for _ in range(30):
        c = math.cos(phi)
        G = g * math.sin(phi) + k2 * math.tan(phi) - c0
        if G < 0.0:
            lo = phi
        else:
            hi = phi
        phi_n = phi - G / (g * c + k2 / (c * c))
        if not lo <= phi_n <= hi:
            phi_n = 0.5 * (lo + hi)
        if abs(phi_n - phi) < 1e-12:
            return phi_n
        phi = phi_n
    return phi


def lock_lateral_accel(v: float, margin: float, p) -> float:
    """
    Return the steady lateral acceleration whose roll is ``margin`` below :func:`lock_roll`.

    Steady turn of (55): ``A = g tan(phi) + k_t sigma + h psi'^2 s_phi`` with ``sigma = A l /
    v^2`` and ``psi' = A / v``, i.e. ``k A^2 - d A + g tan(phi) = 0`` with ``k = h s_phi /
    v^2``, ``d = 1 - k_t l / v^2``; its smaller root at ``phi = lock_roll(v) - margin``
    [m/s^2]. 0 where that roll is <= 0.
    """
    phi = lock_roll(v, p) - margin
    if phi <= 0.0:
        return 0.0
    g, h, wb = p[_P_g], p[_P_h], p[_P_l]
    d = 1.0 - _k_t(p) * wb / (v * v)
    k = h * math.sin(phi) / (v * v)
    gt = g * math.tan(phi)
    return 2.0 * gt / (d + math.sqrt(max(d * d - 4.0 * k * gt, 0.0)))


def lateral_bound(v: float, cfg: 'EICConfig') -> float:
    """
    Return the bound of the commanded lateral acceleration ``psi' v + a_ry`` at speed ``v``.

    ``min(a_ry_max, g tan(phi_e_max), a_lock)`` with ``a_lock`` the steering lock's share:
    ``lock_fraction sigma_max v^2 / l`` (``lat_limit='lock_fraction'``) or the steady turn
    ``roll_margin`` below the lock's roll (:func:`lock_lateral_accel`, ``'roll_margin'``).
    """
    return _lateral_bound(v, cfg, cfg.pt)


def _lateral_bound(v, cfg, p):
    """Return :func:`lateral_bound` with the parameter vector ``p`` (the compiled step's)."""
    if cfg.lat_limit == 'roll_margin':
        a_lock = lock_lateral_accel(v, cfg.roll_margin, p)
    else:
        sig_max = math.tan(p[_P_steer_max]) * math.cos(p[_P_xi])
        a_lock = cfg.lock_fraction * sig_max * v * v / p[_P_l]
    return min(cfg.a_ry_max, p[_P_g] * math.tan(cfg.phi_e_max), a_lock)


def _loads(a_Gx, p):
    """Return normal loads ``(F_fz, F_rz)`` of eq. (32) [N], clipped at zero."""
    m, g, b, l, h = p[_P_m], p[_P_g], p[_P_b], p[_P_l], p[_P_h]
    F_fz = max(m * g * b / l - m * h * a_Gx / l, 0.0)
    return F_fz, max(m * g * (l - b) / l + m * h * a_Gx / l, 0.0)


#: the plant's coupled tyre law as plain Python (the compiled step calls the compiled one)
_coupled_longitudinal = coupled_longitudinal.py_func


def _long_stiffness(F_z, lam_g, p):
    """Return ``(k_x, lam_sm)`` of the longitudinal tyre at load ``F_z`` and side slip."""
    k0 = p[_P_k_lambda] * F_z / p[_P_F_z0]
    if p[_P_coupled] > 0.5:
        return _coupled_longitudinal(k0, p[_P_lam_sm], lam_g, p[_P_a_1])
    return k0, p[_P_lam_sm]


def _slip_for_force(F_x, k_x, lam_sm, margin):
    """Invert ``F_x = -k_x lam`` on the rising branch; return ``(lam, saturated)``."""
    lim = margin * lam_sm
    if k_x <= 0.0:
        return 0.0, F_x != 0.0
    lam = -F_x / k_x
    if lam > lim:
        return lim, True
    if lam < -lim:
        return -lim, True
    return lam, False


class Allocation(NamedTuple):
    """Result of the input transformation (43) with its limits."""

    F_fx: float          #: front force on the bike, wheel frame (braking < 0) [N]
    F_rx: float          #: rear force on the bike [N]
    lam_fs: float        #: front slip command (braking > 0) [1]
    lam_rs: float        #: rear slip command [1]
    a_rx: float          #: a_rx the model predicts with the clipped forces [m/s^2]
    a_ry: float          #: a_ry the model predicts with the clipped forces [m/s^2]
    v_fxw: float         #: front contact speed along the wheel (28) [m/s]
    remark3: bool        #: straight-running split used
    a_ry_unrealised: bool  #: 'paper': the y row could not be met
    front_saturated: bool  #: front slip at the peak
    rear_saturated: bool   #: rear slip at the peak


def _solve3(M, f):
    """Solve ``M q = f`` for a symmetric 3x3 ``M`` (Cramer's rule, Python floats)."""
    a, b, c = M[0][0], M[0][1], M[0][2]
    d, e, g = M[1][1], M[1][2], M[2][2]
    c00 = d * g - e * e
    c01 = c * e - b * g
    c02 = b * e - c * d
    det = a * c00 + b * c01 + c * c02
    c11 = a * g - c * c
    c12 = b * c - a * e
    c22 = a * d - b * b
    return ((c00 * f[0] + c01 * f[1] + c02 * f[2]) / det,
            (c01 * f[0] + c11 * f[1] + c12 * f[2]) / det,
            (c02 * f[0] + c12 * f[1] + c22 * f[2]) / det)


def steer_roll_off(steer_rate, v, f1, f2, srm, dt, tau, tau_fast, v_tau_lo, v_filter_lo,
                   v_filter_hi):
    """
    Roll the steer-rate command off: two first-order stages on it clipped to +-``srm``.

    Time constant ``tau`` [s], shortening to ``tau_fast`` over ``[v_tau_lo, v_filter_lo]``
    (when ``tau_fast > 0``); the filtered command faded back to the raw one over
    ``[v_filter_lo, v_filter_hi]`` (when ``v_filter_hi > 0``). ``tau <= 0``: off.

    :returns: ``(steer_rate, f1, f2, rolled_off)``: the command, the stages' new states and
        whether the filtered command took any part
    """
    if tau <= 0.0:
        return steer_rate, f1, f2, False
    tau_f = tau
    if tau_fast > 0.0 and v > v_tau_lo:
        # a shorter roll-off towards v_filter_lo (the delay margin at mid speed)
        w_t = smoothstep7((v - v_tau_lo) / max(v_filter_lo - v_tau_lo, 1e-9))[0]
        tau_f = tau_f + w_t * (tau_fast - tau_f)
    a_f = dt / max(tau_f, dt)
    f1 = f1 + a_f * (min(max(steer_rate, -srm), srm) - f1)
    f2 = f2 + a_f * (f1 - f2)
    w_f = 1.0
    if v_filter_hi > 0.0:
        w_f = 1.0 - smoothstep7((v - v_filter_lo) / (v_filter_hi - v_filter_lo))[0]
    if w_f > 0.0:
        return w_f * f2 + (1.0 - w_f) * steer_rate, f1, f2, True
    return steer_rate, f1, f2, False


def input_transformation(x: 'BikeState', sigma: float, steer_rate: float, omega_sigma: float,
                         a_rx: float, a_ry: float, u_psi: float,
                         cfg: EICConfig) -> Allocation:
    """
    Return the longitudinal forces and slips that realise ``u_a = [a_rx, a_ry]`` (43).

    The model is the plant's: ``M, K_m, B_m = eom_matrices(...)``; the roll row gives the
    roll acceleration under ``u_a`` and ``omega_sigma``, the x and y rows the generalised
    forces ``Q = B_m[1:, 1:] F`` that ``u_a`` needs. Lateral forces come from the plant's tyre
    law at the quasi-static side slips and the loads of (32).

    - ``'paper'`` and ``|sigma| >= sigma_min``: the y row fixes ``F_fx`` (through the
      front force's lateral component), the x row then ``F_rx``.
    - Remark 3 (otherwise): ``F_tot = m Q_x = sqrt(1+sigma^2) F_fx + F_rx``; traction from the
      rear only, braking split in proportion to the normal loads. The front wheel's lag
      behind free rolling while accelerating (``front_drag``: ``'model'``, slip
      ``a_rx tau_wheel / max(v, v_reg)``; ``'measured'``, from the front wheel speed, noisy at
      low speed; ``'none'``) is an unavoidable front braking force; the rear supplies it too.
    - passive front (``front_passive`` of the model): Remark 3 with ``F_fx = 0`` and no lag
      drag; the rear gives every longitudinal force, braking too.

    Forces are clipped to braking-only at the front and to ``slip_margin`` times the peak
    slip; the accelerations the model then predicts are returned for anti-windup.
    """
    return Allocation(*_allocation(x, sigma, steer_rate, omega_sigma, a_rx, a_ry, u_psi, cfg,
                                   cfg.pt, cfg.p))


def _model_matrices(phi, sigma, phi_dot, v_rx, v_ry, omega_sigma, pa):
    """Return ``eom_matrices`` as nested lists of floats (the compiled step: the arrays)."""
    M, K, B = eom_matrices(phi, sigma, phi_dot, v_rx, v_ry, omega_sigma, pa)
    return M.tolist(), K.tolist(), B.tolist()


def _allocation(x, sigma, steer_rate, omega_sigma, a_rx, a_ry, u_psi, cfg, p, pa):
    """
    Return :func:`input_transformation` as a tuple, the fields of :class:`Allocation`.

    Written once for both steps: :func:`eic_step` calls it with ``p = cfg.pt`` (floats) and
    ``pa = cfg.p`` (the array the plant's compiled model takes); the compiled step
    (:mod:`moto_control.eic.compiled`) compiles this source with a configuration named tuple
    and ``p = pa`` the array.
    """
    m, l, h, r, b = p[_P_m], p[_P_l], p[_P_h], p[_P_r], p[_P_b]
    phi, phi_dot, v_rx, v_ry = x.phi, x.phi_dot, x.v_rx, x.v_ry
    M, K, B = _model_matrices(phi, sigma, phi_dot, v_rx, v_ry, omega_sigma, pa)
    # roll acceleration the model predicts under u_a and omega_sigma (row 1 of (44))
    phi_dd = (K[0] + B[0][0] * omega_sigma - M[0][1] * a_rx - M[0][2] * a_ry) / M[0][0]
    Q1 = M[1][0] * phi_dd + M[1][1] * a_rx + M[1][2] * a_ry - K[1] - B[1][0] * omega_sigma
    Q2 = M[2][0] * phi_dd + M[2][1] * a_rx + M[2][2] * a_ry - K[2] - B[2][0] * omega_sigma
    # loads from (32) with the x-acceleration of G (Appendix B), psi'' = u_psi
    psi_dot = sigma * v_rx / l
    a_Gx = (a_rx - v_ry * psi_dot - h * u_psi * math.sin(phi) - b * psi_dot * psi_dot
            - 2.0 * h * psi_dot * phi_dot * math.cos(phi))
    F_fz, F_rz = _loads(a_Gx, p)
    # contact kinematics (25), (28) and quasi-static side slips, as in the plant
    v_reg = p[_P_v_reg]
    sxi = math.sin(p[_P_xi])
    rt = math.sqrt(1.0 + sigma * sigma)
    v_fy = v_ry + sigma * v_rx - r * steer_rate * sxi * math.cos(phi)
    v_fxw = (v_rx + sigma * v_fy) / rt
    v_fyw = (-sigma * v_rx + v_fy) / rt
    lam_gf = -v_fyw / max(abs(v_fxw), v_reg)
    lam_gr = -v_ry / max(abs(v_rx), v_reg)
    k_f, lsm_f = _long_stiffness(F_fz, lam_gf, p)
    k_r, lsm_r = _long_stiffness(F_rz, lam_gr, p)
    margin = cfg.slip_margin
    F_f_max = k_f * margin * lsm_f
    passive = p[_P_front_passive] > 0.5
    remark3 = passive or cfg.allocation == 'longitudinal' or abs(sigma) < cfg.sigma_min
    a_ry_bad = False
    F_drag = 0.0
    F_fx_exp = 0.0
    if not remark3:
        # (43): [B11 B13; B21 B23] [F_fx; F_rx] = Q - (lateral-force columns); F_fy depends
        # on the front slip through the coupling (63): a few fixed-point passes
        camber_f = phi + x.steer * sxi
        lam_fs = 0.0
        F_fx = 0.0
        F_fy = 0.0
        _, F_ry, _ = plant_tyre_forces(0.0, lam_gr, phi, F_rz, pa)
        for _ in range(3):
            _, F_fy, _ = plant_tyre_forces(lam_fs, lam_gf, camber_f, F_fz, pa)
            F_fx = (Q2 - B[2][2] * F_fy - B[2][4] * F_ry) / B[2][1]
            lam_fs = min(max(-F_fx / k_f, 0.0), margin * lsm_f) if k_f > 0 else 0.0
        F_fx_req = F_fx
        F_fx = min(max(F_fx, -F_f_max), 0.0)
        a_ry_bad = abs(F_fx - F_fx_req) > 1e-9 * max(1.0, abs(F_fx_req))
        F_rx = (Q1 - B[1][1] * F_fx - B[1][2] * F_fy - B[1][4] * F_ry) / B[1][3]
    else:
        F_tot = m * Q1                     # = sqrt(1 + sigma^2) F_fx + F_rx
        F_drag = 0.0
        if passive:
            pass                           # a free wheel: no lag, no brake
        elif cfg.front_drag == 'model':
            lam_lag = max(a_rx, 0.0) * p[_P_tau_wheel] / max(abs(v_fxw), v_reg)
            F_drag = -min(k_f * lam_lag, F_f_max)
        elif cfg.front_drag == 'measured' and math.isfinite(x.omega_f):
            lam_f_meas = max(v_fxw - r * x.omega_f, 0.0) / max(abs(v_fxw), v_reg)
            F_drag = -min(k_f * lam_f_meas, F_f_max)
        F_fx = 0.0                         # commanded front braking
        if F_tot < 0.0 and not passive:
            F_fx = F_tot * F_fz / max(F_fz + F_rz, 1e-9) / rt
        F_fx_exp = min(F_fx, F_drag)       # what the front will give
        F_rx = F_tot - rt * F_fx_exp
    lam_fs, front_sat = _slip_for_force(F_fx, k_f, lsm_f, margin)
    lam_fs = max(lam_fs, 0.0)
    lam_rs, rear_sat = _slip_for_force(F_rx, k_r, lsm_r, margin)
    F_fx_real = -k_f * lam_fs
    if remark3:
        F_fx = F_fx_exp
        F_fx_real = min(F_fx_real, F_drag)
    F_rx_real = -k_r * lam_rs
    a_rx_real, a_ry_real = a_rx, a_ry
    if front_sat or rear_sat or a_ry_bad:
        dF1 = B[1][1] * (F_fx_real - F_fx) + B[1][3] * (F_rx_real - F_rx)
        dF2 = 0.0 if remark3 else B[2][1] * (F_fx_real - F_fx)
        # change of (phi'', v_rx', v_ry') for the force change: M dq = [0, dF1, dF2]
        dq = _solve3(M, (0.0, dF1, dF2))
        a_rx_real = a_rx + dq[1]
        if not remark3:
            a_ry_real = a_ry + dq[2]
    return (F_fx_real, F_rx_real, lam_fs, lam_rs, a_rx_real, a_ry_real, v_fxw,
            remark3, a_ry_bad, front_sat, rear_sat)


def _wheel_speed(v, lam, v_reg, r):
    """Return ``omega`` with ``(v - r omega) / max(|v|, v_reg) = lam`` [rad/s]."""
    return (v - lam * max(abs(v), v_reg)) / r


# ----------------------------------------------------------------------------------------
# One controller step
# ----------------------------------------------------------------------------------------

def eic_init(cfg: EICConfig, x: BikeState, ref=None) -> EICState:
    """Return the initial controller state: zero accelerations, ``phi_e`` at the root of (55)."""
    p = cfg.pt
    sigma = sigma_from_steer(x.steer, x.phi, p[_P_xi])
    psi_dot = sigma * x.v_rx / p[_P_l]
    # a balanced start: the commanded acceleration is the one the yaw rate already gives
    A_X, A_Y = external_state(x.psi, psi_dot, x.v_rx, x.v_ry, 0.0, 0.0)[2:]
    phi_e = solve_phi_e(sigma, x.v_rx, psi_dot, 0.0, p, x.phi)
    return EICState(A_X, A_Y, phi_e, sigma, 0.0, 0.0, 0.0)


def eic_step(cfg: EICConfig, st: EICState, x: BikeState, ref, dt: float):
    """
    Run one EIC step; return ``(new_state, output)``.

    :param cfg: configuration
    :param st: controller state
    :param x: estimated bike state (SAE)
    :param ref: (5, 2) reference ``[pos, vel, acc, jerk, snap]`` at this time
    :param dt: step [s]
    """
    if type(ref) is np.ndarray:
        ref = ref.tolist()              # float arithmetic (the same numbers as on the array)
    if not math.isfinite(sum(x[:9])):
        raise ControllerError(f'non-finite bike state {x}')
    state, out, flags = _step(cfg, cfg.gains, cfg.pt, cfg.p, st, x, ref, dt)
    return EICState(*state), EICOutput(*out, EICFlags(*flags))


def _step(cfg, g, p, pa, st, x, ref, dt):
    """
    Return one EIC step as flat tuples ``(state, outputs, flags)``.

    The fields of :class:`EICState`, of :class:`EICOutput` but ``flags``, and of
    :class:`EICFlags`. Written once for both steps: :func:`eic_step` calls it with the
    configuration, its gains, ``p = cfg.pt`` (floats), ``pa = cfg.p`` and ``ref`` as lists;
    :mod:`moto_control.eic.compiled` compiles this same source (numba) with named tuples of
    the configuration and gains, ``p = pa`` the array and ``ref`` an array.
    """
    l, xi = p[_P_l], p[_P_xi]
    sigma = sigma_from_steer(x.steer, x.phi, xi)
    v = x.v_rx
    low_speed = v < cfg.v_min
    v_eff = max(v, cfg.v_min)
    psi_dot = sigma * v / l
    c, s = math.cos(x.psi), math.sin(x.psi)
    # commanded body accelerations u_a = [a_rx, a_ry] (44) from the commanded inertial one
    A_X, A_Y = st.A_X, st.A_Y
    # a_rx: A along the reference velocity (speed_axis='reference') or the heading. The roll
    # loop turns the heading off the reference (counter-steer, then the catch); along the
    # heading a centripetal A then reads -|A| sin(heading error): braking in a tight turn,
    # which lowers the roll the lock can hold (lock_roll) below the lean
    tx, ty = c, s
    if cfg.speed_axis == 'reference':
        v_ref = math.hypot(ref[1][0], ref[1][1])
        if v_ref > 1e-6:
            tx, ty = ref[1][0] / v_ref, ref[1][1] / v_ref
    a_t = tx * A_X + ty * A_Y
    a_rx = a_t + psi_dot * x.v_ry
    a_ry = -s * A_X + c * A_Y - psi_dot * v
    # 1-2: external state, external control (51), body jerks (54) with u_psi^ext = 0
    Xd = c * v - s * x.v_ry
    Yd = s * v + c * x.v_ry
    uX, uY = external_control(ref, x.X, x.Y, Xd, Yd, A_X, A_Y, g)
    # below v_lat_hi the lateral demand fades out: the lateral acceleration the steering can
    # give vanishes with v^2, so the bike first accelerates upright along its heading
    w_lat = 1.0
    if v < cfg.v_lat_hi:
        w_lat = smoothstep7((v - cfg.v_lat_lo) / (cfg.v_lat_hi - cfg.v_lat_lo))[0]
        jl = w_lat * (-s * uX + c * uY)
        jx = c * uX + s * uY
        uX, uY = c * jx - s * jl, s * jx + c * jl
    # bound of the lateral acceleration psi' v + a_ry (lateral_bound): the steering lock's
    # share (lock_fraction, or what it holds with roll_margin to spare: nothing below
    # 2.21 m/s for Table 1), the roll limit g tan(phi_e_max) and a_ry_max
    a_lat = w_lat * _lateral_bound(v, cfg, p)
    if cfg.jerk_antiwindup:
        # the lateral acceleration at its bound cannot grow: no jerk beyond it, so that the
        # inverter's L phi_e, L^2 phi_e (60), (72) see the acceleration the bound allows
        A_n = -s * A_X + c * A_Y
        jl = -s * uX + c * uY
        if a_lat <= 0.0 or (abs(A_n) >= a_lat and jl * A_n > 0.0):
            jx = c * uX + s * uY
            uX, uY = c * jx, s * jx
    accel_limited = math.hypot(uX, uY) > cfg.u_j_max
    if accel_limited:
        k = cfg.u_j_max / math.hypot(uX, uY)
        uX, uY = k * uX, k * uY
    Ux, Uy = U_term(x.psi, psi_dot, v, x.v_ry, a_rx, a_ry)
    u_rx, u_ry = body_jerk(x.psi, Ux, Uy, uX, uY)
    # 3: inverter (60)-(61) and directional derivatives (70)-(72)
    phi_e = st.phi_e
    L_phi = E_inverter(phi_e, sigma, v, psi_dot, a_rx, u_ry, p, cfg.v_min)
    LuX, LuY = lie_u_ext(ref, uX, uY, Xd, Yd, A_X, A_Y, g)
    _, L_ury = lie_u_body(x.psi, psi_dot, a_rx, a_ry, u_rx, u_ry, uX, uY, LuX, LuY)
    L2_phi = L2_phi_e(phi_e, sigma, v, psi_dot, a_rx, u_rx, L_ury, L_phi, p, cfg.v_min)
    # slew limit of phi_e (roll_rate_max > 0; off in every preset): the roll the loop is
    # asked to follow changes no faster than this (an upright start on a tight curve asks a
    # step of lean: followed at full speed, the roll can overshoot while the steer is rate
    # limited, and the catch saturate the tyres). The feedforward L phi_e is clipped with
    # it, and L^2 phi_e dropped while it is
    rr = cfg.roll_rate_max
    if rr > 0.0 and abs(L_phi) > rr:
        L_phi = math.copysign(rr, L_phi)
        L2_phi = 0.0
    # 4: internal control (57)-(58), combined (59). (58) subtracts the commanded a_ry; with
    # the 'longitudinal' allocation a_ry is virtual (the tyres keep v_ry' ~ 0), and
    # roll_a_ry='physical' uses 0 instead (the roll row's actual v_ry'). 'commanded' tracks
    # better at speed but loses the bike in the start transient: it fades in over
    # [v_cmd_lo, v_cmd_hi] (docs/errata.md)
    w_cmd = 0.0
    if cfg.roll_a_ry == 'commanded':
        w_cmd = smoothstep7((v - cfg.v_cmd_lo) / (cfg.v_cmd_hi - cfg.v_cmd_lo))[0]
    a_ry_roll = a_ry if cfg.allocation == 'paper' else w_cmd * a_ry
    # low speed (v_int_hi > 0): the internal (roll) poles times int_boost below v_int_lo,
    # fading to the gains as given at v_int_hi. Below ~1.7 v* the roll loop at the normal
    # poles lets the steer drift into a lock-to-lock limit cycle (docs/errata.md, "Low speed")
    k_int = 1.0
    if cfg.v_int_hi > 0.0 and v < cfg.v_int_hi:
        w_i = smoothstep7((v - cfg.v_int_lo) / (cfg.v_int_hi - cfg.v_int_lo))[0]
        k_int = cfg.int_boost + w_i * (1.0 - cfg.int_boost)
    u_psi, _, _ = internal_control(x.phi, x.phi_dot, sigma, v, psi_dot, a_ry_roll, phi_e,
                                   L_phi, L2_phi, st.omega_sigma, g, p, k_int)
    # 5: actuators. omega_sigma from the corrected (45): l psi'' = v omega_sigma + sigma a_rx
    omega_sigma = (l * u_psi - sigma * a_rx) / v_eff
    # low speed: below v* = sqrt(k_t l) the EIC's zero dynamics (the steering) are unstable
    # and the steering cannot balance robustly (see :func:`v_star`); the steering is held
    # straight while the bike accelerates upright, and the EIC fades in above v*
    vs = v_star(p)
    if v < vs + cfg.v_blend_width:
        w_v = smoothstep7((v - vs) / cfg.v_blend_width)[0]
        omega_sigma = w_v * omega_sigma - (1.0 - w_v) * cfg.k_centre * sigma
        low_speed = True
    steer_rate = steer_rate_from_omega_sigma(omega_sigma, x.phi, xi, x.steer, x.phi_dot,
                                             cfg.steer_map == 'exact')
    srm = p[_P_steer_rate_max]
    # roll-off of the steer-rate command (steer_filter_tau > 0): two first-order stages on the
    # command clipped to the rate limit, faded out over [v_filter_lo, v_filter_hi]. The
    # plant's roll/side-slip mode (~70 rad/s, the tyres' lateral stiffness) is destabilised
    # by the roll loop's rate feedback, which the model (v_ry' = 0) does not see
    steer_rate, f1, f2, rolled_off = steer_roll_off(
        steer_rate, v, st.sr_f1, st.sr_f2, srm, dt, cfg.steer_filter_tau,
        cfg.steer_filter_tau_fast, cfg.v_tau_lo, cfg.v_filter_lo, cfg.v_filter_hi)
    steer_rate_limited = abs(steer_rate) > srm
    steer_rate = min(max(steer_rate, -srm), srm)
    lim = p[_P_steer_max] - cfg.steer_margin
    steer_angle_limited = ((x.steer >= lim and steer_rate > 0.0)
                           or (x.steer <= -lim and steer_rate < 0.0))
    if steer_angle_limited:
        steer_rate = 0.0
    if steer_rate_limited or steer_angle_limited or rolled_off:
        omega_sigma = omega_sigma_from_steer_rate(steer_rate, x.phi, xi, x.steer, x.phi_dot,
                                                  cfg.steer_map == 'exact')
    (al_F_fx, al_F_rx, al_lam_fs, al_lam_rs, al_a_rx, al_a_ry, al_v_fxw, al_remark3,
     al_a_ry_unrealised, al_front_saturated, al_rear_saturated) = _allocation(
        x, sigma, steer_rate, omega_sigma, a_rx, a_ry, u_psi, cfg, p, pa)
    r, v_reg, om_max = p[_P_r], p[_P_v_reg], p[_P_omega_max]
    # wheel speeds for the slips; lead tau_wheel * (d omega / dt ~ a_rx / r) so that the
    # plant's first-order wheel-speed loop lands on the target
    lead = p[_P_tau_wheel] * al_a_rx / r
    om_r = _wheel_speed(v, al_lam_rs, v_reg, r) + lead
    om_f = _wheel_speed(al_v_fxw, al_lam_fs, v_reg, r) + lead
    # the front wheel only brakes: never above its free-rolling speed. A passive front has
    # no actuator: no command (nan)
    passive = p[_P_front_passive] > 0.5
    om_f_free = max(al_v_fxw, 0.0) / r
    wheel_limited = not (0.0 <= om_r <= om_max
                         and (passive or 0.0 <= om_f <= min(om_max, om_f_free)))
    om_r = min(max(om_r, 0.0), om_max)
    om_f = math.nan if passive else min(max(om_f, 0.0), om_max, om_f_free)
    # controller states. Anti-windup in the body frame: the longitudinal command is taken
    # back to what the tyres can give (al_a_rx); the front wheel (no motor) follows free
    # rolling through the plant's wheel-speed lag tau_wheel, so accelerating at a brakes it
    # with a slip ~ a tau_wheel / max(v, v_reg): a_rx is capped to keep that below
    # lag_slip_max. The lateral acceleration psi' v + a_ry is bounded by a_lat (above).
    a_up = cfg.a_rx_max
    if not passive:
        a_up = min(a_up, cfg.lag_slip_max * max(abs(v), v_reg) / p[_P_tau_wheel])
    a_rx_aw = al_a_rx
    if a_rx > 0.0:
        # traction-limited: cap the demand at what the rear can give, but never turn a
        # traction demand into a braking one
        a_rx_aw = max(al_a_rx, 0.0)
    A_bx = a_rx_aw - psi_dot * x.v_ry            # inertial acceleration along (tx, ty)
    A_by = al_a_ry + psi_dot * v                 # ... and across the heading
    if A_bx > a_up or A_bx < -cfg.a_rx_max or abs(A_by) > a_lat:
        accel_limited = True
        A_bx = min(max(A_bx, -cfg.a_rx_max), a_up)
        A_by = min(max(A_by, -a_lat), a_lat)
    if cfg.speed_axis == 'reference':
        # only the bound components move A: along (tx, ty) and across the heading
        dA_t = A_bx - a_t
        dA_n = A_by - (-s * A_X + c * A_Y)
        A_X = A_X + tx * dA_t - s * dA_n + dt * uX
        A_Y = A_Y + ty * dA_t + c * dA_n + dt * uY
    else:
        A_X = c * A_bx - s * A_by + dt * uX
        A_Y = s * A_bx + c * A_by + dt * uY
    F = F_phi(phi_e, sigma, v, psi_dot, a_ry, p)
    phi_e_n = phi_e + dt * (-g.beta * F + L_phi)
    if rr > 0.0:
        phi_e_n = min(max(phi_e_n, phi_e - dt * rr), phi_e + dt * rr)
    phi_e_limited = abs(phi_e_n) > cfg.phi_e_max
    phi_e_n = min(max(phi_e_n, -cfg.phi_e_max), cfg.phi_e_max)
    sigma_c = st.sigma_c + dt * omega_sigma
    flags = (al_remark3, al_a_ry_unrealised, al_front_saturated, al_rear_saturated,
             steer_rate_limited, steer_angle_limited, low_speed, phi_e_limited,
             accel_limited, wheel_limited)
    out = (steer_rate, om_f, om_r, omega_sigma, u_rx, u_ry, u_psi, phi_e, L_phi,
           L2_phi, al_lam_fs, al_lam_rs, al_F_fx, al_F_rx, a_rx, a_ry)
    return (A_X, A_Y, phi_e_n, sigma_c, omega_sigma, f1, f2), out, flags


class EICController:
    """Stateful convenience wrapper of :func:`eic_step` for a time-parameterised reference."""

    def __init__(self, cfg: EICConfig, reference, dt: float = 0.01):
        """Keep the configuration, the reference (a ``Trajectory``) and the period [s]."""
        self.cfg = cfg
        self.reference = reference
        self.dt = float(dt)
        self.state: Optional[EICState] = None

    def reset(self, x: BikeState) -> None:
        """Initialise the controller's states at the bike state ``x``."""
        self.state = eic_init(self.cfg, x)

    def step(self, t: float, x: BikeState) -> EICOutput:
        """Return the command for time ``t`` [s] and advance the controller's states."""
        if self.state is None:
            self.reset(x)
        self.state, out = eic_step(self.cfg, self.state, x, self.reference.evaluate(t), self.dt)
        return out
