"""
The offline closed loop without ROS: one harness, its cases, metrics and sweeps.

- :mod:`~moto_control.offline.loop`: the harness. :func:`run_closed_loop` (the Lagrangian
  plant stepped directly, the fast path) and :func:`run_sim_loop` (any plant through the
  simulator core), on one controller core, both logging a :class:`LoopLog`.
- :mod:`~moto_control.offline.cases`: the set-ups of closed-loop runs the sweep and the
  benches share (a sweep case's plant, controller and start; the paper's eq. 68 run).
- :mod:`~moto_control.offline.metrics`: cross-track and position errors of a run.
- :mod:`~moto_control.offline.sweep`: closed-loop sweeps of random references on
  dask.distributed (``python -m moto_control.offline.sweep``; imported on its own, it is
  not re-exported here).

The names below load their module on first use (PEP 562), so that importing one module of
the package (``offline.metrics`` for ``bag_report``) does not import the others.
"""

import importlib

#: where each re-exported name lives
_HOME = {
    'LoopLog': 'loop', 'SIM_COLS': 'loop', 'run_closed_loop': 'loop', 'run_sim_loop': 'loop',
    'sensor_reading': 'loop', 'true_bike_state': 'loop',
    'case_loop_kwargs': 'cases', 'controller_for': 'cases', 'paper_path_following': 'cases',
    'plant_params': 'cases', 'start_state': 'cases',
    'ERROR_WINDOW_START': 'metrics', 'closest_distances': 'metrics', 'cross_track': 'metrics',
    'finite_max_abs': 'metrics', 'polyline_errors': 'metrics',
    'reference_polyline': 'metrics', 'rms': 'metrics',
}
__all__ = list(_HOME)


def __getattr__(name):
    """Return a re-exported name from its module (imported on first use)."""
    if name in _HOME:
        value = getattr(importlib.import_module(f'{__name__}.{_HOME[name]}'), name)
        globals()[name] = value
        return value
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')


def __dir__():
    return sorted(set(globals()) | set(_HOME))
