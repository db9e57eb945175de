"""
moto_control: trajectories, controllers and estimation for the riderless bike (no ROS imports).

One module or subpackage per controller or tool; each module's docstring gives its state
order, units and the paper's equation numbers. This package must import with no rclpy on the path
(test/test_core_imports_without_ros.py checks it). Everything is SAE (x forward, y right,
z down), SI.

- :mod:`moto_control.references`: C^4 references with analytic derivatives up to the 4th
  (Lissajous eqs. 68-69, circles, smoothed lines and arcs, waypoint splines, the Sec. 4.3
  track and "8"), closest point and arc length, and the C^4/feasibility check; references
  from plain mappings (scenario files, ``references.spec``), made on the ride
  (``references.ride``) and seeded random ones inside a bike's envelope
  (``references.random_refs``).
- :mod:`moto_control.eic`: EIC trajectory tracking (Yi and Zhang, eqs. 43-61, App. C) and the
  actuator commands (steer rate by eq. 4, wheel speeds from slip ratios): the controller
  (``eic.controller``, plain Python, the reference), the same step compiled with numba from
  its source (``eic.compiled``, the offline loop's default) and the selector between them,
  ``eic_step_function``.
- :mod:`moto_control.velocity_field`: velocity-field path following (eqs. 65-67) and the
  special trajectory of Sec. 5.3.2.
- :mod:`moto_control.estimator`: sensor-only state estimation (IMU, odometry, encoders).
- :mod:`moto_control.reengage`: acquiring a reference from a moving bike (a controller that
  starts, restarts or leaves its safe command: tau of the nearest point ahead, or a re-timed
  tracking reference).
- :mod:`moto_control.offline`: the closed loop without ROS (tests, benchmarks, sweeps): one
  harness (``offline.loop``: the Lagrangian plant directly or any plant through the
  simulator core), the runs' set-ups (``offline.cases``), their metrics (``offline.metrics``:
  cross-track error against a reference's path) and closed-loop sweeps of random references
  on dask.distributed (``offline.sweep``).
- :mod:`moto_control.envelope`: a bike's operating envelope and the reference check against it.
- :mod:`moto_control.balance`: the lean-steer test law of the smoke demo.
"""

from .eic import BikeState, eic_init, eic_step, EICConfig, EICController, EICFlags, EICGains
from .eic import EICOutput, EICState
from .errors import ControllerError, GainError, InfeasibleReferenceError, MotoControlError
from .errors import ReferenceNotSmoothError, TrajectoryError
from .estimator import estimator_init, estimator_update, EstimatorConfig, SensorReading
from .references import Arc, check_reference, Circle, eq68, eq69, figure_eight
from .references import general_track, Line, Lissajous, ReferenceLimits, stadium
from .references import straights_and_arcs, Trajectory, waypoint_trajectory
from .velocity_field import VelocityFieldGains, vf_step

__all__ = ['ControllerError', 'MotoControlError', 'TrajectoryError', 'GainError',
           'InfeasibleReferenceError', 'ReferenceNotSmoothError',
           'BikeState', 'EICConfig', 'EICController', 'EICFlags', 'EICGains', 'EICOutput',
           'EICState', 'eic_init', 'eic_step',
           'EstimatorConfig', 'SensorReading', 'estimator_init', 'estimator_update',
           'Trajectory', 'Lissajous', 'Circle', 'Line', 'Arc', 'ReferenceLimits',
           'check_reference', 'eq68', 'eq69', 'figure_eight', 'general_track', 'stadium',
           'straights_and_arcs', 'waypoint_trajectory',
           'VelocityFieldGains', 'vf_step']
