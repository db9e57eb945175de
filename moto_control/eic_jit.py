"""
Compiled EIC step (numba): :func:`eic_step_jit`, the commands of ``eic.eic_step``.

:func:`moto_control.eic.eic_step` (plain Python) stays the reference; this module runs the same
arithmetic compiled, as the plant is compiled (:mod:`moto_dynamics._jit`: ``cache=True``,
``MOTO_NO_JIT=1`` runs it as plain Python). It costs a few microseconds a step instead of
about 60 (issue 11: the offline closed loop at >= 100x real time).

What is shared and what is a copy:

- The helpers of :mod:`moto_control.eic` (kinematics (3)-(5), (44)-(47), the external
  control (51), (54), the equilibrium (55), the inverter (60)-(61), the directional
  derivatives (70)-(72), the internal control (57)-(58), ``v*``, the lock roll, the loads
  (32), the slip inverse, Cramer's rule, the steer-rate roll-off) are *compiled from their
  source in eic.py*
  (:func:`_compile_helpers`: each function's code object with a globals mapping in which
  the other helpers are their compiled versions). A change to a helper in eic.py is
  picked up here.
- :func:`_step` and :func:`_allocation` are a line-by-line copy of
  :func:`~moto_control.eic.eic_step` and :func:`~moto_control.eic.input_transformation`
  (and :func:`_lateral_bound`, :func:`_long_stiffness` of their namesakes), because those
  take the configuration dataclass, which numba cannot read; here it is
  :data:`EICConfigTuple`, a named tuple of the same fields. A change to ``eic_step`` or
  ``input_transformation`` must be made in both places: test/test_eic_jit.py compares the
  two step by step along closed-loop runs of both modes (commands to 1e-9) and fails
  otherwise.

The results agree with the reference to rounding (numba evaluates ``x ** 2`` as ``x * x``,
CPython as ``pow``), not always bit for bit.
"""

from collections import namedtuple
import dataclasses
import math
import types

from moto_dynamics._jit import JIT_ENABLED, njit
from moto_dynamics.lagrangian.model import eom_matrices
from moto_dynamics.lagrangian.model import tyre_forces as plant_tyre_forces
from moto_dynamics.lagrangian.tyre import coupled_longitudinal
from moto_dynamics.params import P
import numpy as np

from . import eic as _eic
from .eic import BikeState, EICConfig, EICFlags, EICOutput, EICState
from .errors import ControllerError
from .references import smoothstep7

__all__ = ['CONFIG_FIELDS', 'COMPATIBLE', 'EICConfigTuple', 'GainsTuple', 'JIT_ENABLED',
           'pack_config', 'eic_step_jit']

#: The fields of :class:`~moto_control.eic.EICConfig` but ``params`` and ``gains``, in order.
CONFIG_FIELDS = ('allocation', 'steer_map', 'roll_a_ry', 'front_drag', 'sigma_min', 'v_min',
                 'v_blend_width', 'k_centre', 'v_lat_lo', 'v_lat_hi', 'lat_limit',
                 'roll_margin', 'lock_fraction', 'jerk_antiwindup', 'speed_axis', 'v_cmd_lo',
                 'v_cmd_hi', 'phi_e_max', 'a_rx_max', 'lag_slip_max', 'a_ry_max', 'u_j_max',
                 'steer_margin', 'slip_margin', 'v_int_lo', 'v_int_hi', 'int_boost',
                 'steer_filter_tau', 'v_filter_lo', 'v_filter_hi', 'steer_filter_tau_fast',
                 'v_tau_lo', 'roll_rate_max')
#: The configuration as numba reads it: a named tuple of the same fields.
EICConfigTuple = namedtuple('EICConfigTuple', CONFIG_FIELDS)
#: :class:`~moto_control.eic.EICGains` as a named tuple.
GainsTuple = namedtuple('GainsTuple', ('b1', 'b2', 'b3', 'a1', 'a2', 'beta'))
#: The named options, packed as their index here.
_ALLOCATION = ('longitudinal', 'paper')
_STEER_MAP = ('eq4', 'exact')
_ROLL_A_RY = ('physical', 'commanded')
_FRONT_DRAG = ('model', 'measured', 'none')
_LAT_LIMIT = ('lock_fraction', 'roll_margin')
_SPEED_AXIS = ('heading', 'reference')
_OPTIONS = {'allocation': _ALLOCATION, 'steer_map': _STEER_MAP, 'roll_a_ry': _ROLL_A_RY,
            'front_drag': _FRONT_DRAG, 'lat_limit': _LAT_LIMIT, 'speed_axis': _SPEED_AXIS}
#: True when this module knows every field of EICConfig and EICGains (else: not usable).
COMPATIBLE = ({f.name for f in dataclasses.fields(EICConfig)}
              == {'params', 'gains', *CONFIG_FIELDS}
              and tuple(f.name for f in dataclasses.fields(_eic.EICGains))
              == GainsTuple._fields)

#: helpers of moto_control.eic compiled from their own source (see the module docstring)
_HELPERS = ('sigma_from_steer', 'steer_rate_from_omega_sigma', 'omega_sigma_from_steer_rate',
            'external_control', 'U_term', 'body_jerk', '_k_t', 'F_phi', 'dF_phi_dphi',
            'E_inverter', 'lie_u_ext', 'lie_u_body', 'L2_phi_e', 'internal_control', 'v_star',
            'lock_roll', 'lock_lateral_accel', '_loads', '_slip_for_force', '_solve3',
            '_wheel_speed', 'steer_roll_off')

_P_F_z0 = int(P.F_z0)
_P_a_1 = int(P.a_1)
_P_b = int(P.b)
_P_coupled = int(P.coupled)
_P_front_passive = int(P.front_passive)
_P_g = int(P.g)
_P_h = int(P.h)
_P_k_lambda = int(P.k_lambda)
_P_l = int(P.l)
_P_lam_sm = int(P.lam_sm)
_P_m = int(P.m)
_P_omega_max = int(P.omega_max)
_P_r = int(P.r)
_P_steer_max = int(P.steer_max)
_P_steer_rate_max = int(P.steer_rate_max)
_P_tau_wheel = int(P.tau_wheel)
_P_v_reg = int(P.v_reg)
_P_xi = int(P.xi)


def _compile_helpers() -> dict:
    """Return ``{name: compiled helper}`` of :data:`_HELPERS` (and ``smoothstep7``)."""
    scope = dict(vars(_eic))
    done = {'smoothstep7': njit(smoothstep7)}      # it calls nothing
    for name in _HELPERS:
        f = getattr(_eic, name)
        done[name] = njit(types.FunctionType(f.__code__, scope, name, f.__defaults__))
    scope.update(done)          # the compiled helpers call each other
    return done


_H = _compile_helpers()
_smoothstep7 = _H['smoothstep7']
_sigma_from_steer = _H['sigma_from_steer']
_steer_rate_from_omega_sigma = _H['steer_rate_from_omega_sigma']
_omega_sigma_from_steer_rate = _H['omega_sigma_from_steer_rate']
_external_control = _H['external_control']
_U_term = _H['U_term']
_body_jerk = _H['body_jerk']
_F_phi = _H['F_phi']
_E_inverter = _H['E_inverter']
_lie_u_ext = _H['lie_u_ext']
_lie_u_body = _H['lie_u_body']
_L2_phi_e = _H['L2_phi_e']
_internal_control = _H['internal_control']
_v_star = _H['v_star']
_lock_lateral_accel = _H['lock_lateral_accel']
_loads = _H['_loads']
_slip_for_force = _H['_slip_for_force']
_solve3 = _H['_solve3']
_wheel_speed = _H['_wheel_speed']
_steer_roll_off = _H['steer_roll_off']


@njit
def _lateral_bound(v, cfg, p):
    """Return :func:`moto_control.eic.lateral_bound` (a copy: ``cfg`` an EICConfigTuple)."""
    if cfg.lat_limit == 'roll_margin':
        a_lock = _lock_lateral_accel(v, cfg.roll_margin, p)
    else:
        sig_max = math.tan(p[_P_steer_max]) * math.cos(p[_P_xi])
        a_lock = cfg.lock_fraction * sig_max * v * v / p[_P_l]
    return min(cfg.a_ry_max, p[_P_g] * math.tan(cfg.phi_e_max), a_lock)


@njit
def _long_stiffness(F_z, lam_g, p):
    """Return :func:`moto_control.eic._long_stiffness` (a copy: the compiled tyre law)."""
    k0 = p[_P_k_lambda] * F_z / p[_P_F_z0]
    if p[_P_coupled] > 0.5:
        return coupled_longitudinal(k0, p[_P_lam_sm], lam_g, p[_P_a_1])
    return k0, p[_P_lam_sm]


@njit
def _allocation(x, sigma, steer_rate, omega_sigma, a_rx, a_ry, u_psi, cfg, p):
    """
    Return :func:`moto_control.eic.input_transformation` as a tuple (a copy, see the module).

    ``(F_fx, F_rx, lam_fs, lam_rs, a_rx, a_ry, v_fxw, remark3, a_ry_unrealised,
    front_saturated, rear_saturated)``, the fields of :class:`~moto_control.eic.Allocation`.
    """
    pa = p
    m, l, h, r, b = p[_P_m], p[_P_l], p[_P_h], p[_P_r], p[_P_b]
    phi, phi_dot, v_rx, v_ry = x.phi, x.phi_dot, x.v_rx, x.v_ry
    M, K, B = eom_matrices(phi, sigma, phi_dot, v_rx, v_ry, omega_sigma, pa)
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


@njit
def _step(cfg, g, p, st, x, ref, dt):
    """
    Return :func:`moto_control.eic.eic_step` as flat tuples (a copy, see the module).

    ``(state, outputs, flags)``: the fields of :class:`~moto_control.eic.EICState`, of
    :class:`~moto_control.eic.EICOutput` but ``flags``, and of
    :class:`~moto_control.eic.EICFlags`.
    """
    l, xi = p[_P_l], p[_P_xi]
    sigma = _sigma_from_steer(x.steer, x.phi, xi)
    v = x.v_rx
    low_speed = v < cfg.v_min
    v_eff = max(v, cfg.v_min)
    psi_dot = sigma * v / l
    c, s = math.cos(x.psi), math.sin(x.psi)
    # commanded body accelerations u_a = [a_rx, a_ry] (44) from the commanded inertial one
    A_X, A_Y = st.A_X, st.A_Y
    # a_rx: A along the reference velocity (speed_axis='reference') or the heading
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
    uX, uY = _external_control(ref, x.X, x.Y, Xd, Yd, A_X, A_Y, g)
    # below v_lat_hi the lateral demand fades out
    w_lat = 1.0
    if v < cfg.v_lat_hi:
        w_lat = _smoothstep7((v - cfg.v_lat_lo) / (cfg.v_lat_hi - cfg.v_lat_lo))[0]
        jl = w_lat * (-s * uX + c * uY)
        jx = c * uX + s * uY
        uX, uY = c * jx - s * jl, s * jx + c * jl
    # bound of the lateral acceleration psi' v + a_ry (lateral_bound)
    a_lat = w_lat * _lateral_bound(v, cfg, p)
    if cfg.jerk_antiwindup:
        # the lateral acceleration at its bound cannot grow: no jerk beyond it
        A_n = -s * A_X + c * A_Y
        jl = -s * uX + c * uY
        if a_lat <= 0.0 or (abs(A_n) >= a_lat and jl * A_n > 0.0):
            jx = c * uX + s * uY
            uX, uY = c * jx, s * jx
    accel_limited = math.hypot(uX, uY) > cfg.u_j_max
    if accel_limited:
        k = cfg.u_j_max / math.hypot(uX, uY)
        uX, uY = k * uX, k * uY
    Ux, Uy = _U_term(x.psi, psi_dot, v, x.v_ry, a_rx, a_ry)
    u_rx, u_ry = _body_jerk(x.psi, Ux, Uy, uX, uY)
    # 3: inverter (60)-(61) and directional derivatives (70)-(72)
    phi_e = st.phi_e
    L_phi = _E_inverter(phi_e, sigma, v, psi_dot, a_rx, u_ry, p, cfg.v_min)
    LuX, LuY = _lie_u_ext(ref, uX, uY, Xd, Yd, A_X, A_Y, g)
    _, L_ury = _lie_u_body(x.psi, psi_dot, a_rx, a_ry, u_rx, u_ry, uX, uY, LuX, LuY)
    L2_phi = _L2_phi_e(phi_e, sigma, v, psi_dot, a_rx, u_rx, L_ury, L_phi, p, cfg.v_min)
    # slew limit of phi_e (roll_rate_max > 0; eic.eic_step says why)
    rr = cfg.roll_rate_max
    if rr > 0.0 and abs(L_phi) > rr:
        L_phi = math.copysign(rr, L_phi)
        L2_phi = 0.0
    # 4: internal control (57)-(58), combined (59)
    w_cmd = 0.0
    if cfg.roll_a_ry == 'commanded':
        w_cmd = _smoothstep7((v - cfg.v_cmd_lo) / (cfg.v_cmd_hi - cfg.v_cmd_lo))[0]
    a_ry_roll = a_ry if cfg.allocation == 'paper' else w_cmd * a_ry
    # low speed: the internal poles times int_boost below v_int_lo, as given at v_int_hi
    k_int = 1.0
    if cfg.v_int_hi > 0.0 and v < cfg.v_int_hi:
        w_i = _smoothstep7((v - cfg.v_int_lo) / (cfg.v_int_hi - cfg.v_int_lo))[0]
        k_int = cfg.int_boost + w_i * (1.0 - cfg.int_boost)
    u_psi, _, _ = _internal_control(x.phi, x.phi_dot, sigma, v, psi_dot, a_ry_roll, phi_e,
                                    L_phi, L2_phi, st.omega_sigma, g, p, k_int)
    # 5: actuators. omega_sigma from the corrected (45): l psi'' = v omega_sigma + sigma a_rx
    omega_sigma = (l * u_psi - sigma * a_rx) / v_eff
    # low speed: below v* the steering is held straight, the EIC fades in above v*
    vs = _v_star(p)
    if v < vs + cfg.v_blend_width:
        w_v = _smoothstep7((v - vs) / cfg.v_blend_width)[0]
        omega_sigma = w_v * omega_sigma - (1.0 - w_v) * cfg.k_centre * sigma
        low_speed = True
    steer_rate = _steer_rate_from_omega_sigma(omega_sigma, x.phi, xi, x.steer, x.phi_dot,
                                              cfg.steer_map == 'exact')
    srm = p[_P_steer_rate_max]
    # roll-off of the steer-rate command (steer_filter_tau > 0; eic.steer_roll_off)
    steer_rate, f1, f2, rolled_off = _steer_roll_off(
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
        omega_sigma = _omega_sigma_from_steer_rate(steer_rate, x.phi, xi, x.steer, x.phi_dot,
                                                   cfg.steer_map == 'exact')
    (al_F_fx, al_F_rx, al_lam_fs, al_lam_rs, al_a_rx, al_a_ry, al_v_fxw, al_remark3,
     al_a_ry_unrealised, al_front_saturated, al_rear_saturated) = _allocation(
        x, sigma, steer_rate, omega_sigma, a_rx, a_ry, u_psi, cfg, p)
    r, v_reg, om_max = p[_P_r], p[_P_v_reg], p[_P_omega_max]
    # wheel speeds for the slips; lead tau_wheel * (d omega / dt ~ a_rx / r)
    lead = p[_P_tau_wheel] * al_a_rx / r
    om_r = _wheel_speed(v, al_lam_rs, v_reg, r) + lead
    om_f = _wheel_speed(al_v_fxw, al_lam_fs, v_reg, r) + lead
    # the front wheel only brakes: never above its free-rolling speed; passive: nan
    passive = p[_P_front_passive] > 0.5
    om_f_free = max(al_v_fxw, 0.0) / r
    wheel_limited = not (0.0 <= om_r <= om_max
                         and (passive or 0.0 <= om_f <= min(om_max, om_f_free)))
    om_r = min(max(om_r, 0.0), om_max)
    om_f = math.nan if passive else min(max(om_f, 0.0), om_max, om_f_free)
    # controller states, anti-windup in the body frame
    a_up = cfg.a_rx_max
    if not passive:
        a_up = min(a_up, cfg.lag_slip_max * max(abs(v), v_reg) / p[_P_tau_wheel])
    a_rx_aw = al_a_rx
    if a_rx > 0.0:
        a_rx_aw = max(al_a_rx, 0.0)
    A_bx = a_rx_aw - psi_dot * x.v_ry            # inertial acceleration along (tx, ty)
    A_by = al_a_ry + psi_dot * v                 # ... and across the heading
    if A_bx > a_up or A_bx < -cfg.a_rx_max or abs(A_by) > a_lat:
        accel_limited = True
        A_bx = min(max(A_bx, -cfg.a_rx_max), a_up)
        A_by = min(max(A_by, -a_lat), a_lat)
    if cfg.speed_axis == 'reference':
        dA_t = A_bx - a_t
        dA_n = A_by - (-s * A_X + c * A_Y)
        A_X = A_X + tx * dA_t - s * dA_n + dt * uX
        A_Y = A_Y + ty * dA_t + c * dA_n + dt * uY
    else:
        A_X = c * A_bx - s * A_by + dt * uX
        A_Y = s * A_bx + c * A_by + dt * uY
    F = _F_phi(phi_e, sigma, v, psi_dot, a_ry, p)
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


@njit
def _config(c):
    """Return the :data:`EICConfigTuple` of a packed configuration (:func:`pack_config`)."""
    return EICConfigTuple(_ALLOCATION[int(c[0])], _STEER_MAP[int(c[1])], _ROLL_A_RY[int(c[2])],
                          _FRONT_DRAG[int(c[3])], c[4], c[5], c[6], c[7], c[8], c[9],
                          _LAT_LIMIT[int(c[10])], c[11], c[12], c[13] > 0.5,
                          _SPEED_AXIS[int(c[14])], c[15], c[16], c[17], c[18], c[19], c[20],
                          c[21], c[22], c[23], c[24], c[25], c[26], c[27],
                          c[28], c[29], c[30], c[31], c[32])


@njit
def _step_packed(c, g, p, ref, dt, A_X, A_Y, phi_e, sigma_c, omega_sigma, sr_f1, sr_f2, X, Y,
                 psi, phi, phi_dot, v_rx, v_ry, steer, steer_rate, omega_f, omega_r):
    """Run :func:`_step` on arrays and floats (numba dispatches those fast, tuples slowly)."""
    return _step(_config(c), GainsTuple(g[0], g[1], g[2], g[3], g[4], g[5]), p,
                 EICState(A_X, A_Y, phi_e, sigma_c, omega_sigma, sr_f1, sr_f2),
                 BikeState(X, Y, psi, phi, phi_dot, v_rx, v_ry, steer, steer_rate, omega_f,
                           omega_r), ref, dt)


def pack_config(cfg: EICConfig):
    """
    Return ``(config, gains, parameters)`` float arrays of a configuration.

    ``config``: :data:`CONFIG_FIELDS` in order, a named option as its index in the option's
    tuple here, a flag as 0 or 1; ``gains``: the :class:`~moto_control.eic.EICGains` fields;
    ``parameters``: the controller model's packed vector.
    """
    if not COMPATIBLE:
        raise ControllerError('moto_control.eic_jit does not know every field of EICConfig '
                              'or EICGains: update CONFIG_FIELDS, _config and _step')
    c = [float(_OPTIONS[n].index(getattr(cfg, n)) if n in _OPTIONS else getattr(cfg, n))
         for n in CONFIG_FIELDS]
    g = [float(getattr(cfg.gains, n)) for n in GainsTuple._fields]
    return (np.array(c), np.array(g), np.ascontiguousarray(cfg.p, dtype=np.float64))


_PACKED = {}


def _packed(cfg: EICConfig):
    """Return :func:`pack_config` of ``cfg``, kept per configuration object."""
    hit = _PACKED.get(id(cfg))
    if hit is not None and hit[0] is cfg:
        return hit[1]
    packed = pack_config(cfg)
    if len(_PACKED) > 64:
        _PACKED.clear()
    _PACKED[id(cfg)] = (cfg, packed)
    return packed


def eic_step_jit(cfg: EICConfig, st: EICState, x: BikeState, ref, dt: float):
    """
    Run one EIC step compiled; return ``(new_state, output)`` as ``eic.eic_step`` does.

    :param cfg: configuration
    :param st: controller state
    :param x: estimated bike state (SAE)
    :param ref: (5, 2) reference ``[pos, vel, acc, jerk, snap]`` at this time
    :param dt: step [s]
    """
    if not math.isfinite(sum(x[:9])):
        raise ControllerError(f'non-finite bike state {x}')
    c, g, p = _packed(cfg)
    if type(ref) is not np.ndarray or ref.dtype != np.float64:
        ref = np.asarray(ref, dtype=np.float64)
    state, out, flags = _step_packed(c, g, p, ref, float(dt), *map(float, st), *map(float, x))
    return EICState(*state), EICOutput(*out, EICFlags(*flags))
