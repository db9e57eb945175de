"""
Real-time factor of the 11-DoF multibody plant: numba-compiled against the numpy reference.

The compiled plant (:mod:`moto_dynamics.multibody.model`: scalar kinematics written into
preallocated scratch, analytic ``(dJ/dt) vartheta``, one Jacobian build per right-hand side)
runs its RK4 loop for 2 s of simulated time at the default step, five times; the median gives
the RTF. The baseline is :mod:`moto_dynamics.multibody.reference`, the straightforward interpreted
numpy formulation (small arrays per vector operation, Jacobians rebuilt three times for a
central-difference ``dJ/dt``), timed in the same run, interleaved with the compiled rounds, so
the ratio is one run's and both sides see the same machine load. The goal:
RTF >= 20 at the default step. Usage: ``.venv/bin/python bench/bench_multibody.py``.
"""

import statistics
import time

import numpy as np

RUNS = 5
SIM = 2.0
N_REF = 20


def main():
    """Print the RTF of the jitted RK4 loop and the speed-up over the numpy reference."""
    from moto_dynamics.multibody import model as mb
    from moto_dynamics.multibody import reference as ref
    from moto_dynamics.multibody.params import load_multibody_params
    params, front, rear = load_multibody_params('nehaoua_2013')
    p, cf, cr = mb.pack(params, front, rear)
    x = mb.initial_state(20.0, phi=0.01, delta_dot=0.1)
    u = np.array([1.0, 5.0, 0.0, 0.0])
    dt = params.dt
    steps = int(round(SIM / dt))
    mb.rk4_integrate(x, u, p, cf, cr, dt, 10)  # compile / load cache
    dx = np.empty(mb.NX)
    dx_ref = np.empty(mb.NX)
    out = np.empty(len(mb.OUTPUT_NAMES))
    walls, per_refs, ratios = [], [], []
    for _ in range(RUNS):  # interleaved, so that each round's ratio sees the same load
        t0 = time.perf_counter()
        mb.rk4_integrate(x, u, p, cf, cr, dt, steps)
        walls.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        for _ in range(N_REF):
            ref.evaluate(x, u, p, cf, cr, dx_ref, out)
        per_refs.append((time.perf_counter() - t0) / N_REF)
        ratios.append(per_refs[-1] / (walls[-1] / (4 * steps)))
    wall = statistics.median(walls)
    per_jit = wall / (4 * steps)
    per_ref = statistics.median(per_refs)
    mb.evaluate(x, u, p, cf, cr, dx, out)
    err = float(np.max(np.abs(dx - dx_ref) / (1.0 + np.abs(dx_ref))))
    print(f'multibody: dt = {dt * 1e3:.1f} ms RK4, {SIM:.0f} s simulated in {wall:.3f} s '
          f'(median of {RUNS}, {min(walls):.3f}-{max(walls):.3f} s): RTF {SIM / wall:.1f} '
          f'(goal >= 20)')
    print(f'multibody: rhs {per_jit * 1e6:.2f} us jitted (RK4 loop), {per_ref * 1e6:.0f} us '
          f'numpy reference: ratio {statistics.median(ratios):.0f}x (median of {RUNS} '
          f'interleaved rounds); numpy RTF {dt / (4 * per_ref):.3f}; max rel. difference of '
          f'dx {err:.1e}')


if __name__ == '__main__':
    main()
