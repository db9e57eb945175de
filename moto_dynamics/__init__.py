"""
moto_dynamics: plants of the riderless pocket bike (no ROS imports).

- :mod:`moto_dynamics.lagrangian.model`: constrained-Lagrangian model with tyre slip (Yi and
  Zhang).
- :mod:`moto_dynamics.lagrangian.tyre`: piecewise-linear and coupled friction (eqs. 29-31, 62-63).
- :mod:`moto_dynamics.params`: frozen, validated parameter sets loaded from YAML.
- :mod:`moto_dynamics.frames`: the one SAE <-> REP 103 adapter.
- :mod:`moto_dynamics.sensors`: IMU / odometry / encoder models with seeded noise.
- :mod:`moto_dynamics.lagrangian.steady_turn`: the plant's own steady turns; consistent start
  states.
"""

from .errors import MotoDynamicsError, ParameterError
from .params import LagrangianParams, load_params

__all__ = ['MotoDynamicsError', 'ParameterError', 'LagrangianParams', 'load_params']
