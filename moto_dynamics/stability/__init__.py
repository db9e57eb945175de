"""
Linear stability of straight running (no ROS).

- :mod:`moto_dynamics.stability.linear`: numeric Jacobians, eigenvalues against speed, mode
  tracking, for any model ``f(x, u, v)`` (``python -m moto_dynamics.stability.linear``).
- :mod:`moto_dynamics.stability.whipple_benchmark`: the Meijaard et al. (2007) benchmark bicycle
  that checks the tool against published eigenvalues.
"""

__all__ = []
