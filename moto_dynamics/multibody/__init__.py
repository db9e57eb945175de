"""
The 11-DoF multibody motorcycle with Magic Formula tyres (Nehaoua et al. 2013).

- :mod:`moto_dynamics.multibody.model`: states, kinematics, mass matrix, right-hand side,
  integrator and :class:`~moto_dynamics.multibody.model.MultibodyPlant` (ISO axes), compiled.
- :mod:`moto_dynamics.multibody.reference`: the readable interpreted right-hand side that checks
  the compiled one.
- :mod:`moto_dynamics.multibody.magic_formula`: Pacejka's Magic Formula (MF-MC) tyre.
- :mod:`moto_dynamics.multibody.params`: the validated parameter set (Table 1 of Nehaoua et
  al. 2013).
- :mod:`moto_dynamics.multibody.actuators`: inner loops from the command to joint torques.
- :mod:`moto_dynamics.multibody.analysis`: trim, braking, counter-steer, Fig. 12 experiments.
- :mod:`moto_dynamics.multibody.sim_plant`: the plant behind the simulator's plant interface.
"""

from .params import load_multibody_params, MultibodyParams

__all__ = ['MultibodyParams', 'load_multibody_params']
