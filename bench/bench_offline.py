"""
Offline closed-loop real-time factor: plant, sensors, estimator and controller, no ROS.

:func:`offline_rtf` returns the real-time factor of one shipped scenario
(``config/scenarios/NAME.yaml``) run through :func:`moto_control.offline.loop.run_closed_loop`:
simulated time over the loop's wall time (``LoopLog.wall``: the loop only, not the set-up),
the median over ``repeats`` runs after one warm-up run (numba caches, trajectory caches),
and the same over the process's CPU time (``time.process_time``) for a loaded machine.
``bench/bench_loop.py`` calls it for its "offline RTF" column.

The scenario maps onto the offline loop as the nodes read it (:mod:`moto_sim_node.logic.scenario`
validates it and gives the controller's parameter overrides): plant and controller model
sets, ``eic_preset`` and gain overrides (:mod:`moto_sim_node.runtime.parameters` defaults, 0 = from
the preset), the velocity field's gains, the estimator's noise levels, the sim's noise
levels and seed. The start is ``start:`` (upright) or, for ``from_reference``, the plant's
steady turn on the reference (:func:`moto_dynamics.lagrangian.steady_turn.start_state`).
The scenario's ENU numbers are used as SAE numbers unchanged (the offline convention: the
curves come out mirrored), as :mod:`moto_control.offline.loop` says.

:data:`CASES` are the four issue-11 cases: tracking and path following on ``pocket_bike``
and ``table1_racing``. Run::

    .venv/bin/python bench/bench_offline.py [--repeats 3] [--duration S] [NAME ...]

Prints per scenario: the mode, the bike, the simulated time, the median and spread of the
RTF, the controller step's median cost, and the machine's load (``os.getloadavg``).
"""

import argparse
import dataclasses
import math
import os
import statistics
import sys
import time
from typing import Dict, Optional

from moto_control.eic import EICConfig, EICGains
from moto_control.estimator import EstimatorConfig
from moto_control.offline import run_closed_loop
from moto_control.offline.cases import noise_from_parameters
from moto_control.references import build_reference
from moto_control.velocity_field import VelocityFieldGains
from moto_dynamics.lagrangian.model import initial_state
from moto_dynamics.lagrangian.steady_turn import start_state
from moto_dynamics.params import load_params
from moto_sim_node.logic.scenario import load_scenario
from moto_sim_node.runtime.parameters import CONTROLLER_PARAMETERS
import numpy as np
import yaml

__all__ = ['CASES', 'scenario_loop_kwargs', 'run_scenario', 'offline_rtf', 'main']

#: (scenario, mode, bike) of the issue-11 target: both modes on both bikes.
CASES = (('pocket_circle', 'tracking', 'pocket_bike'),
         ('pocket_figure8', 'path_following', 'pocket_bike'),
         ('general_track_tracking', 'tracking', 'table1_racing'),
         ('figure8_path_following', 'path_following', 'table1_racing'))

_EIC_OVERRIDES = ('lock_fraction', 'v_blend_width', 'v_lat_lo', 'v_lat_hi', 'slip_margin')
_GAIN_NAMES = ('b1', 'b2', 'b3', 'a1', 'a2', 'beta')


def scenario_loop_kwargs(name: str, duration: Optional[float] = None) -> Dict:
    """
    Return the :func:`~moto_control.offline.loop.run_closed_loop` arguments of a scenario.

    :param name: a shipped scenario's name or a scenario file
    :param duration: simulated time [s] (None: the scenario's)
    """
    sc = load_scenario(name)
    raw = yaml.safe_load(sc.path.read_text())
    v = {n: d for n, d, *_ in CONTROLLER_PARAMETERS}
    v.update(sc.controller_parameters)
    sim = sc.sim_parameters
    plant = load_params(sc.plant_params)
    model = load_params(v['params_file'])
    over = {k: v[k] for k in _EIC_OVERRIDES if v[k] > 0.0}
    cfg = EICConfig.preset(v['eic_preset'], params=model, **over)
    gains = {k: (v[k] if v[k] > 0.0 else getattr(cfg.gains, k)) for k in _GAIN_NAMES}
    cfg = dataclasses.replace(cfg, gains=EICGains(**gains))
    dt = 1.0 / v['rate_hz']
    est = EstimatorConfig(dt=dt, roll=v['noise_roll'], yaw=v['noise_yaw'],
                          gyro=v['noise_gyro'], velocity=v['noise_velocity'])
    noise = noise_from_parameters(sim)
    traj = build_reference(raw['reference'])
    start = raw.get('start', 'from_reference')
    if start == 'from_reference' or not start:
        x0 = start_state(plant, traj.evaluate(0.0))
    else:
        x0 = initial_state(plant, v0=sim['v0'], X=sim['x0'], Y=sim['y0'], psi=sim['yaw0'],
                           phi=sim['roll0'])
    kw = {'plant_params': plant, 'cfg': cfg, 'x0': x0,
          'T': sc.duration if duration is None else float(duration), 'noise': noise,
          'seed': int(sim['seed']), 'est_cfg': est, 'dt': dt}
    if sc.mode == 'tracking':
        kw['reference'] = traj
    else:
        kw['path'] = traj
        kw['vf_gains'] = VelocityFieldGains(
            beta1=v['beta1'], beta2=v['beta2'], k_f=v['field_gain'],
            length_scale=v['length_scale'], v_max=v['path_v_max'] or math.inf,
            jerk_feedforward=v['jerk_feedforward'])
    return kw


def run_scenario(name: str, duration: Optional[float] = None, **overrides):
    """Run a scenario offline; return its :class:`~moto_control.offline.loop.LoopLog`."""
    kw = scenario_loop_kwargs(name, duration)
    kw.update(overrides)
    return run_closed_loop(**kw)


def offline_rtf(name: str, repeats: int = 3, duration: Optional[float] = None) -> Dict:
    """
    Return the offline real-time factor of a scenario and its figures.

    :param name: scenario name (``config/scenarios``) or file
    :param repeats: timed runs (after one warm-up run of 1 s) [1]
    :param duration: simulated time [s] (None: the scenario's)
    :return: ``{'scenario', 'mode', 'bike', 'sim_time', 'rtf' (median), 'rtf_min',
        'rtf_max', 'rtf_cpu' (median of sim time over the process's CPU time: less
        sensitive to a loaded machine than the wall-clock RTF), 'step_us' (median
        controller step), 'fallen', 'load' (1-minute load average at the end)}``
    """
    kw = scenario_loop_kwargs(name, duration)
    run_closed_loop(**{**kw, 'T': 1.0})
    rtfs, cpus, steps = [], [], []
    log = None
    for _ in range(max(1, int(repeats))):
        c0 = time.process_time()
        log = run_closed_loop(**kw)
        cpus.append(log.t_end / (time.process_time() - c0))
        rtfs.append(log.t_end / log.wall)
        steps.append(float(np.median(log.step_us)))
    sc = load_scenario(name)
    return {'scenario': sc.name, 'mode': sc.mode, 'bike': sc.plant_params,
            'sim_time': float(log.t_end), 'rtf': statistics.median(rtfs),
            'rtf_min': min(rtfs), 'rtf_max': max(rtfs), 'rtf_cpu': statistics.median(cpus),
            'step_us': statistics.median(steps),
            'fallen': bool(log.fallen), 'load': os.getloadavg()[0]}


def main(argv=None) -> int:
    """Print the offline RTF of the issue-11 cases (or of the named scenarios)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('names', nargs='*', help='scenarios (default: the four issue-11 cases)')
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--duration', type=float, default=None)
    a = ap.parse_args(argv)
    names = a.names or [c[0] for c in CASES]
    print(f'load average at start: {os.getloadavg()[0]:.2f}')
    for n in names:
        r = offline_rtf(n, a.repeats, a.duration)
        print(f"{r['scenario']:24s} {r['mode']:15s} {r['bike']:14s} {r['sim_time']:6.1f} s "
              f"RTF {r['rtf']:6.1f} (min {r['rtf_min']:.1f}, max {r['rtf_max']:.1f}), "
              f"CPU RTF {r['rtf_cpu']:6.1f}, "
              f"controller step {r['step_us']:.0f} us, "
              f"{'fell' if r['fallen'] else 'up'}, load {r['load']:.2f}", flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
