"""
Compiled EIC step (numba): :func:`eic_step_jit`, the commands of ``controller.eic_step``.

:func:`moto_control.eic.controller.eic_step` (plain Python) stays the reference; this module
runs the same arithmetic compiled, as the plant is compiled (:mod:`moto_dynamics._jit`:
``cache=True``, ``MOTO_NO_JIT=1`` runs it as plain Python). It costs a few microseconds a
step instead of about 60 (so the offline closed loop runs at >= 100x real time).

One source, two steps: every function the step runs is written once, in
:mod:`moto_control.eic.controller`, and *compiled from that source here*
(:func:`_compile_helpers`: each function's code object with a globals mapping in which the
other helpers are their compiled versions). That covers the kinematics (3)-(5), (44)-(47),
the external control (51), (54), the equilibrium (55), the inverter (60)-(61), the
directional derivatives (70)-(72), the internal control (57)-(58), ``v*``, the lock roll,
the loads (32), the slip inverse, Cramer's rule, the steer-rate roll-off, the lateral bound,
the longitudinal stiffness, the input transformation (``controller._allocation``) and the
step itself (``controller._step``). The plain-Python step calls them with the configuration
dataclass and the parameters as floats; the compiled one with :data:`EICConfigTuple`, a named
tuple of the same fields (numba cannot read the dataclass), and the parameter array. Two
names are bound differently here: ``_model_matrices`` is the plant's compiled
``eom_matrices`` itself (the Python step converts its arrays to lists), and
``_coupled_longitudinal`` the compiled tyre law (the Python step calls its ``py_func``).
What remains here is the packing: :data:`CONFIG_FIELDS`, :func:`pack_config`,
:func:`_config` and :func:`_step_packed` (a new EICConfig field must be added to them;
:data:`COMPATIBLE` is False until it is). test/test_eic_jit.py compares the two steps along
closed-loop runs of both modes (commands to 1e-9).

The results agree with the reference to rounding (numba evaluates ``x ** 2`` as ``x * x``,
CPython as ``pow``), not always bit for bit.
"""

from collections import namedtuple
import dataclasses
import math
import types

from moto_dynamics._jit import JIT_ENABLED, njit
from moto_dynamics.lagrangian.model import eom_matrices
from moto_dynamics.lagrangian.tyre import coupled_longitudinal
import numpy as np

from . import controller as _eic
from .controller import BikeState, EICConfig, EICFlags, EICOutput, EICState
from ..errors import ControllerError
from ..references import smoothstep7

__all__ = ['CONFIG_FIELDS', 'COMPATIBLE', 'EICConfigTuple', 'GainsTuple', 'JIT_ENABLED',
           'pack_config', 'eic_step_jit']

#: The fields of :class:`~moto_control.eic.controller.EICConfig` but ``params`` and ``gains``,
#: in order.
CONFIG_FIELDS = ('allocation', 'steer_map', 'roll_a_ry', 'front_drag', 'sigma_min', 'v_min',
                 'v_blend_width', 'k_centre', 'v_lat_lo', 'v_lat_hi', 'lat_limit',
                 'roll_margin', 'lock_fraction', 'jerk_antiwindup', 'speed_axis', 'v_cmd_lo',
                 'v_cmd_hi', 'phi_e_max', 'a_rx_max', 'lag_slip_max', 'a_ry_max', 'u_j_max',
                 'steer_margin', 'slip_margin', 'v_int_lo', 'v_int_hi', 'int_boost',
                 'steer_filter_tau', 'v_filter_lo', 'v_filter_hi', 'steer_filter_tau_fast',
                 'v_tau_lo', 'roll_rate_max')
#: The configuration as numba reads it: a named tuple of the same fields.
EICConfigTuple = namedtuple('EICConfigTuple', CONFIG_FIELDS)
#: :class:`~moto_control.eic.controller.EICGains` as a named tuple.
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

#: the functions of moto_control.eic.controller compiled from their own source (the module
#: docstring), the step's callees first
_HELPERS = ('sigma_from_steer', 'steer_rate_from_omega_sigma', 'omega_sigma_from_steer_rate',
            'external_control', 'U_term', 'body_jerk', '_k_t', 'F_phi', 'dF_phi_dphi',
            'E_inverter', 'lie_u_ext', 'lie_u_body', 'L2_phi_e', 'internal_control', 'v_star',
            'lock_roll', 'lock_lateral_accel', '_loads', '_slip_for_force', '_solve3',
            '_wheel_speed', 'steer_roll_off', '_lateral_bound', '_long_stiffness',
            '_allocation', '_step')
#: names the shared source calls that are bound to compiled code here (see the docstring)
_COMPILED_BINDINGS = {'_model_matrices': eom_matrices,
                      '_coupled_longitudinal': coupled_longitudinal}


def _compile_helpers() -> dict:
    """Return ``{name: compiled helper}`` of :data:`_HELPERS` (and ``smoothstep7``)."""
    scope = dict(vars(_eic))
    scope.update(_COMPILED_BINDINGS)
    done = {'smoothstep7': njit(smoothstep7)}      # it calls nothing
    for name in _HELPERS:
        f = getattr(_eic, name)
        done[name] = njit(types.FunctionType(f.__code__, scope, name, f.__defaults__))
    scope.update(done)          # the compiled helpers call each other
    return done


_H = _compile_helpers()
_step = _H['_step']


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
    """Run the compiled step on arrays and floats (numba dispatches those fast, tuples slowly)."""
    return _step(_config(c), GainsTuple(g[0], g[1], g[2], g[3], g[4], g[5]), p, p,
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
        raise ControllerError('moto_control.eic.compiled does not know every field of '
                              'EICConfig or EICGains: update CONFIG_FIELDS and _config')
    c = [float(_OPTIONS[n].index(getattr(cfg, n)) if n in _OPTIONS else getattr(cfg, n))
         for n in CONFIG_FIELDS]
    g = [float(getattr(cfg.gains, n)) for n in GainsTuple._fields]
    return (np.array(c), np.array(g), np.ascontiguousarray(cfg.p, dtype=np.float64))


_PACKED = {}
_FLOAT64 = np.dtype(np.float64)
#: the named tuples of the step's results from its tuples (``_make``: their lengths checked)
_make_state, _make_output, _make_flags = EICState._make, EICOutput._make, EICFlags._make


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
    hit = _PACKED.get(id(cfg))
    c, g, p = hit[1] if hit is not None and hit[0] is cfg else _packed(cfg)
    if type(ref) is not np.ndarray or ref.dtype is not _FLOAT64:
        ref = np.asarray(ref, dtype=np.float64)
    state, out, flags = _step_packed(c, g, p, ref, float(dt), *map(float, st), *map(float, x))
    return _make_state(state), _make_output((*out, _make_flags(flags)))
