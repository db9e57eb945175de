"""
Benchmark the Lagrangian plant: real-time factor and a solve_ivp (RK45) comparison.

Scenario: the Table 1 bike at 8 m/s starting at 0.05 rad roll, balanced by the lean-steer
test law sampled every 10 ms (zero-order hold, as sim_node runs it), for 60 s of sim time.

1. Real-time factor at the sim node's default step (RK4, dt from the parameter set).
2. The same closed loop integrated by ``scipy.integrate.solve_ivp`` (RK45) segment by segment
   on the same (compiled) right-hand side, with rtol/atol chosen so that its error against a
   fine RK4 reference is no larger than ours, then the cost ratio.
3. The plain-Python interpreter cost of the same right-hand side (``.py_func``), for context.

Run: ``make bench`` or ``.venv/bin/python bench/bench_plant.py``. Prints figures only.
"""

import os
import statistics
import subprocess
import sys
import time

from moto_control.balance import lean_steer_rate
from moto_dynamics.lagrangian.model import initial_state, rhs, rk4_integrate, S
from moto_dynamics.params import load_params
import numpy as np
from scipy.integrate import solve_ivp

PERIOD = 0.01
V0 = 8.0


def _u(x, p):
    w = V0 / p.r
    return np.array([lean_steer_rate(x[S.phi], x[S.phi_dot], x[S.steer]), w, w])


def run_rk4(p, T, dt):
    """Run the closed loop with our RK4; return the final state and the wall time."""
    pv = p.to_array()
    x = initial_state(p, v0=V0, phi=0.05)
    n = int(round(PERIOD / dt))
    t0 = time.perf_counter()
    for _ in range(int(round(T / PERIOD))):
        x, _, status = rk4_integrate(x, _u(x, p), pv, dt, n)
        if status:
            raise RuntimeError(f'plant status {status}')
    return x, time.perf_counter() - t0


def run_ivp(p, T, rtol, atol):
    """Run the closed loop with solve_ivp RK45 per 10 ms segment on the same rhs."""
    pv = p.to_array()
    x = initial_state(p, v0=V0, phi=0.05)
    nfev = 0
    t0 = time.perf_counter()
    for _ in range(int(round(T / PERIOD))):
        u = _u(x, p)
        sol = solve_ivp(lambda t, y: rhs(t, y, u, pv), (0.0, PERIOD), x, method='RK45',
                        rtol=rtol, atol=atol)
        x = sol.y[:, -1]
        nfev += sol.nfev
    return x, time.perf_counter() - t0, nfev


def err(x, ref):
    """Return the max abs error over position, attitude and speeds."""
    idx = [S.X, S.Y, S.psi, S.phi, S.v_rx, S.v_ry, S.steer]
    return float(np.max(np.abs(x[idx] - ref[idx])))


def main():
    """Print the plant benchmark figures."""
    p = load_params('table1_racing')
    T = 60.0
    run_rk4(p, 0.1, p.dt)  # compile / load cache
    walls = []
    for _ in range(5):
        x_ours, wall = run_rk4(p, T, p.dt)
        walls.append(wall)
    wall = statistics.median(walls)
    print(f'plant RK4 dt={p.dt * 1e3:g} ms: {T:g} s sim in {wall * 1e3:.1f} ms (median of 5) '
          f'-> real-time factor {T / wall:.0f}x')
    ref, _ = run_rk4(p, T, p.dt / 10.0)
    e_ours = err(x_ours, ref)
    print(f'  error vs RK4 dt/10 reference after {T:g} s: {e_ours:.2e}')
    Tc = 10.0
    x10, w10 = run_rk4(p, Tc, p.dt)
    ref10, _ = run_rk4(p, Tc, p.dt / 10.0)
    e10 = err(x10, ref10)
    run_ivp(p, 0.05, 1e-3, 1e-5)  # warm up
    chosen = None
    for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        xi, wi, nfev = run_ivp(p, Tc, rtol, rtol * 1e-2)
        ei = err(xi, ref10)
        print(f'  solve_ivp RK45 rtol={rtol:g}: error {ei:.2e}, {nfev} rhs calls, '
              f'{wi * 1e3:.0f} ms for {Tc:g} s')
        if ei <= max(e10, 1e-12):
            chosen = (rtol, wi, ei)
            break
    print(f'  ours over {Tc:g} s: error {e10:.2e}, {w10 * 1e3:.1f} ms, '
          f'{4 * int(round(Tc / p.dt))} rhs calls')
    if chosen:
        print(f'speed ratio solve_ivp/ours at matched accuracy (rtol={chosen[0]:g}): '
              f'{chosen[1] / w10:.0f}x')
    else:
        print('solve_ivp did not reach our accuracy within rtol >= 1e-9')
    # interpreter cost of the same rhs: a child process with the JIT off
    code = ('import time, numpy as np\n'
            'from moto_dynamics.lagrangian.model import initial_state, rhs\n'
            'from moto_dynamics.params import load_params\n'
            'p = load_params("table1_racing"); pv = p.to_array()\n'
            'x = initial_state(p, v0=8.0, phi=0.05); u = np.array([0.1, 26.0, 26.0])\n'
            't0 = time.perf_counter()\n'
            'for _ in range(2000): rhs(0.0, x, u, pv)\n'
            'print((time.perf_counter() - t0) / 2000)\n')
    env = dict(os.environ, MOTO_NO_JIT='1')
    py = float(subprocess.run([sys.executable, '-c', code], env=env, check=True,
                              capture_output=True, text=True).stdout)
    pv = p.to_array()
    x = initial_state(p, v0=V0, phi=0.05)
    u = _u(x, p)
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        rhs(0.0, x, u, pv)
    jit = (time.perf_counter() - t0) / n
    print(f'rhs call: plain Python (MOTO_NO_JIT=1) {py * 1e6:.1f} us, compiled (called from '
          f'Python) {jit * 1e6:.2f} us; a plain-Python RK4 would run at about '
          f'{p.dt / (4 * py):.1f}x real time')
    return 0


if __name__ == '__main__':
    sys.exit(main())
