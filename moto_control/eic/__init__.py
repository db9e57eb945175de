"""
EIC trajectory tracking and balancing (Yi and Zhang, Sec. 4, App. C), two backends, one selector.

- :mod:`~moto_control.eic.controller`: the controller (configuration, presets, states, the
  equations as functions, :func:`eic_init`, :func:`eic_step`), plain Python: the reference.
- :mod:`~moto_control.eic.compiled`: the same step compiled with numba
  (:func:`~moto_control.eic.compiled.eic_step_jit`), *generated from the controller's own
  source*: no function of the step is written twice. Imported on first use.
- :func:`eic_step_function` (here): the one place that chooses between them (compiled
  where numba is on and it knows the configuration).

Every public name of the controller is here too.
"""

from typing import Optional

from .controller import Allocation, BikeState, body_jerk, capsize_rate, dF_phi_dphi
from .controller import E_inverter, eic_init, EIC_PRESETS, eic_step, EICConfig
from .controller import EICController, EICFlags, EICGains, EICOutput, EICState
from .controller import external_control, external_state, F_phi, input_transformation
from .controller import internal_control, L2_phi_e, lateral_bound, lie_u_body, lie_u_ext
from .controller import lock_lateral_accel, lock_roll, omega_sigma_from_steer_rate
from .controller import ROLL_RATE_CAPSIZE_FRACTION, sigma_from_steer, solve_phi_e
from .controller import steer_rate_from_omega_sigma, U_term, v_star

__all__ = ['EICGains', 'EICConfig', 'EIC_PRESETS', 'BikeState', 'EICState', 'EICFlags',
           'EICOutput', 'sigma_from_steer', 'steer_rate_from_omega_sigma',
           'omega_sigma_from_steer_rate', 'external_state',
           'external_control', 'U_term', 'body_jerk', 'F_phi', 'dF_phi_dphi', 'E_inverter',
           'lie_u_ext', 'lie_u_body', 'L2_phi_e', 'internal_control', 'solve_phi_e',
           'v_star', 'lock_roll', 'lock_lateral_accel', 'lateral_bound', 'Allocation',
           'input_transformation', 'eic_init', 'eic_step', 'EICController', 'capsize_rate',
           'ROLL_RATE_CAPSIZE_FRACTION', 'eic_step_function']


def eic_step_function(compiled: Optional[bool] = None):
    """
    Return the EIC step function: compiled (:mod:`.compiled`) or the plain-Python reference.

    :param compiled: True: the compiled one (ValueError if it does not know EICConfig);
        False: the reference; None: the compiled one when numba is on (``MOTO_NO_JIT`` unset)
        and it knows the configuration, else the reference
    """
    if compiled is False:
        return eic_step
    from . import compiled as jit
    usable = jit.JIT_ENABLED and jit.COMPATIBLE
    if compiled and not jit.COMPATIBLE:
        raise ValueError('compiled=True: moto_control.eic.compiled does not match EICConfig')
    return jit.eic_step_jit if (compiled or usable) else eic_step
