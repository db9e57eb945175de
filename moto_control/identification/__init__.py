"""
Identification of a bike's Lagrangian parameter set from its own rides (no ROS).

- :mod:`~moto_control.identification.ride`: a ride as the fit sees it (commands and SAE
  measurements on one grid) and its segments;
- :mod:`~moto_control.identification.simulate`: the plant over the segments with the recorded
  commands;
- :mod:`~moto_control.identification.fit`: the output-error estimate, its confidence and what
  the ride did not determine;
- :mod:`~moto_control.identification.excitation`: what the controller adds to its commands on
  the excitation ride.

The submodules are imported by name (the fit imports scipy).
"""

__all__ = ['excitation', 'fit', 'ride', 'simulate']
