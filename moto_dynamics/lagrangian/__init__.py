"""
The constrained-Lagrangian riderless motorcycle with tyre slip and load transfer (Yi and Zhang).

- :mod:`moto_dynamics.lagrangian.model`: states, outputs, equations of motion, integrator and
  :class:`~moto_dynamics.lagrangian.model.LagrangianPlant` (SAE axes).
- :mod:`moto_dynamics.lagrangian.tyre`: piecewise-linear and coupled friction (eqs. 29-31, 62-63).
- :mod:`moto_dynamics.lagrangian.steady_turn`: the plant's steady turns, consistent start states.

The model's names are re-exported here, so ``from moto_dynamics.lagrangian import evaluate``
works.
"""

from .model import (eom_matrices, evaluate, initial_state, LagrangianPlant, OUT, OUTPUT_NAMES,
                    point_acceleration, rhs, rk4_integrate, S, STATE_NAMES, STATE_UNITS,
                    tyre_forces)

__all__ = ['S', 'STATE_NAMES', 'STATE_UNITS', 'OUT', 'OUTPUT_NAMES', 'rhs', 'evaluate',
           'eom_matrices', 'tyre_forces', 'rk4_integrate', 'point_acceleration', 'initial_state',
           'LagrangianPlant']
