"""
Benchmark the EIC controller offline (plant, sensors, estimator, controller; no ROS).

Scenario (Yi and Zhang, Sec. 5.4): eq. (68) path following on the Table 1 bike from (0, 40) at
0.1 m/s with beta1 = 0.0025, beta2 = 100 and the paper's sensor noise (seeded), controller at
100 Hz, plant RK4 at 1 ms, SAE coordinates (the ENU scenario numbers used unchanged, so the
curve is the mirror image of the ROS run). Runs until the path parameter completes one loop
(tau = 40 s) plus 5 s.

Prints: controller step cost (median and p99 [us] over the run; the step is the estimator,
the velocity field and the EIC), the closed-loop real-time factor, the loop time, the
cross-track error against the true path (max and RMS after 5 s), peak slip angles, max roll
and steer; then a beta2 sweep (Fig. 16), the agile eq. (69), trajectory tracking on the
Sec. 4.3 general track and "8", and a small robustness batch (plant mass and tyre stiffness
off by 10 % and 20 % from the controller's model). Figures only, no timed assertions.

Run: ``make bench`` or ``.venv/bin/python bench/bench_controller.py``.
"""

import dataclasses
import math
import time

from moto_control.eic import BikeState, eic_init, eic_step, EICConfig
from moto_control.offline import closest_distances, paper_path_following, run_closed_loop
from moto_control.references import eq68, eq69, figure_eight, general_track
from moto_control.velocity_field import VelocityFieldGains
from moto_dynamics.lagrangian.model import initial_state
from moto_dynamics.params import load_params
from moto_dynamics.sensors import NoiseConfig
import numpy as np

P = load_params('table1_racing')


def _cte(path, log, t0=5.0):
    """Return the distance to the path (closest point) of each logged sample after t0."""
    m = log.col('t') >= t0
    return closest_distances(path, zip(log.col('X')[m], log.col('Y')[m]))


def _path_run(path, start, vf, T, plant=P, seed=1, record_every=2, preset='default'):
    """Run the paper's path following (``offline.cases``) on ``path`` from ``start``."""
    return run_closed_loop(**paper_path_following(T, vf, plant=plant, preset=preset,
                                                  path=path, start=start, seed=seed,
                                                  record_every=record_every))


def _summary(path, log):
    cte = _cte(path, log)
    ok = 'fell at %.1f s' % log.t_end if log.fallen else 'up'
    if cte.size == 0:
        return ok
    return ('%s, cte after 5 s max %.3f m rms %.3f m, max roll %.1f deg' % (
        ok, cte.max(), math.sqrt(np.mean(cte ** 2)), math.degrees(np.abs(log.col('phi')).max())))


def main_run():
    """Eq. (68): the full loop with timing."""
    path = eq68()
    vf = VelocityFieldGains(beta1=0.0025, beta2=100.0)
    _path_run(path, None, vf, 1.0)                      # warm the numba caches
    t0 = time.perf_counter()
    log = _path_run(path, None, vf, 60.0)
    wall = time.perf_counter() - t0
    tau = log.col('tau')
    t = log.col('t')
    i_loop = int(np.argmax(tau >= 40.0)) if tau[-1] >= 40.0 else None
    print('== eq. (68) path following, Table 1 bike, paper noise (seed 1), 100 Hz ==')
    print(f'gains: {EICConfig().gains}')
    print(f'field: {vf}')
    print(f'controller step (estimator + field + EIC): median {np.median(log.step_us):.0f} us,'
          f' p99 {np.percentile(log.step_us, 99):.0f} us over {log.step_us.size} steps')
    print(f'closed loop (plant + sensors + controller): {log.t_end:.1f} s simulated in '
          f'{wall:.2f} s wall: real-time factor {log.t_end / wall:.0f} '
          f'(1/{log.t_end / wall:.0f} of sim time)')
    if i_loop is not None:
        print(f'one loop of the 8 (tau 0 -> 40 s): {t[i_loop]:.1f} s (paper: about 65 s); '
              f'wall for it {wall * t[i_loop] / log.t_end:.2f} s')
    print('result:', _summary(path, log))
    print(f'peak slip angles: front {math.degrees(np.abs(log.col("gamma_f")).max()):.1f} deg, '
          f'rear {math.degrees(np.abs(log.col("gamma_r")).max()):.1f} deg (paper: 15, 6); '
          f'peak slip ratios: front {log.col("lam_s_f").max():.3f}, '
          f'rear {np.abs(log.col("lam_s_r")).max():.3f}; '
          f'max steer {math.degrees(np.abs(log.col("steer")).max()):.1f} deg')


def micro_step():
    """Cost of one EIC step alone (no estimator, no field)."""
    cfg = EICConfig(params=P)
    x = BikeState(1.0, 2.0, 0.3, 0.1, 0.05, 8.0, 0.02, 0.03, 0.01, 26.0, 26.5)
    st = eic_init(cfg, x)
    ref = eq68().evaluate(3.0)
    from moto_control.eic.compiled import eic_step_jit
    for name, step in (('plain Python + numba plant model calls', eic_step),
                       ('compiled (moto_control.eic.compiled, offline default)', eic_step_jit)):
        step(cfg, st, x, ref, 0.01)
        n = 3000
        best = math.inf
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(n):
                step(cfg, st, x, ref, 0.01)
            best = min(best, (time.perf_counter() - t0) / n * 1e6)
        print(f'EIC step alone ({name}): {best:.1f} us (best of 5)')


def beta2_sweep():
    """Fig. 16: error and progression against beta2."""
    print('== beta2 sweep (eq. 68, 40 s, paper noise) ==')
    path = eq68()
    for b2 in (0.0, 50.0, 100.0, 200.0, 400.0):
        log = _path_run(path, None, VelocityFieldGains(beta2=b2), 40.0, record_every=5)
        m = log.col('t') >= 5.0
        td = log.col('tau_dot')[m]
        extra = f', mean tau_dot {td.mean():.4f}, min {td.min():.3f}' if td.size else ''
        print(f'beta2 = {b2:5.0f}: {_summary(path, log)}{extra}')
    print('printed potential (length_scale 1 m):',
          _summary(path, _path_run(path, None, VelocityFieldGains(length_scale=1.0), 40.0)))
    print('no dV/dt feedforward (printed special trajectory):',
          _summary(path, _path_run(path, None, VelocityFieldGains(feedforward=False), 40.0)))


def agile():
    """
    Eq. (69) from (0, 15), beta2 = 80, beta1 = 0.00825: the agile scenario, and without it.

    The scenario (config/scenarios/agile_figure8.yaml): EIC preset ``'agile'``, the path
    driven at ``v_max`` = 5 m/s, the turning field's jerk feedforward; docs/errata.md.
    """
    print('== eq. (69) agile path following ==')
    path = eq69()
    start = {'v0': 0.1, 'X': 0.0, 'Y': 15.0}
    base = {'beta1': 0.00825, 'beta2': 80.0}
    ff = {'jerk_feedforward': 1.0}
    cases = [('scenario: agile preset, v_max 5, jerk ff', 'agile', {'v_max': 5.0, **ff}),
             ('agile preset, v_max 4.5, jerk ff', 'agile', {'v_max': 4.5, **ff}),
             ('agile preset, v_max 4, jerk ff', 'agile', {'v_max': 4.0, **ff}),
             ('agile preset, v_max 5, no jerk ff', 'agile', {'v_max': 5.0}),
             ('default EIC, v_max 5, jerk ff', 'default', {'v_max': 5.0, **ff}),
             ('default EIC and field (paper settings)', 'default', {}),
             ('default EIC, a_lat_max 4', 'default', {'a_lat_max': 4.0})]
    for name, preset, kw in cases:
        log = _path_run(path, start, VelocityFieldGains(**base, **kw), 30.0, preset=preset)
        tau, t = log.col('tau'), log.col('t')
        loop = f'loop {t[np.argmax(tau >= 8.0)]:.1f} s' if tau[-1] >= 8.0 else 'no loop'
        m = t >= 5.0
        extra = ''
        if m.any():
            extra = (f', slip angles front {math.degrees(np.abs(log.col("gamma_f")).max()):.1f}'
                     f' rear {math.degrees(np.abs(log.col("gamma_r")).max()):.1f} deg, max '
                     f'steer {math.degrees(np.abs(log.col("steer")[m]).max()):.1f} deg')
        print(f'eq. (69), {name}: {_summary(path, log)} (tau reached {tau[-1]:.1f} s, '
              f'{loop}){extra}')


def tracking():
    """Sec. 4.3: general track and the "8" (time-parameterised tracking)."""
    print('== trajectory tracking (Sec. 4.3), paper noise ==')
    for make in (general_track, figure_eight):
        ref = make()
        D = ref.evaluate(0.0)
        x0 = initial_state(P, v0=math.hypot(*D[1]), X=D[0, 0], Y=D[0, 1],
                           psi=math.atan2(D[1, 1], D[1, 0]))
        log = run_closed_loop(P, EICConfig(params=P), x0, ref.period, reference=ref,
                              noise=NoiseConfig(), seed=2, record_every=5)
        err = np.hypot(log.col('X') - log.col('ref_X'), log.col('Y') - log.col('ref_Y'))
        state = 'fell at %.1f s' % log.t_end if log.fallen else 'up'
        print(f'{ref.name}: {state} over {log.t_end:.0f} s, position error max {err.max():.3f}'
              f' m, rms {math.sqrt(np.mean(err ** 2)):.3f} m, max roll '
              f'{math.degrees(np.abs(log.col("phi")).max()):.1f} deg')


def robustness():
    """Plant mass and tyre stiffness perturbed against the controller's model, noise on."""
    print('== robustness: eq. (68), 30 s, plant != model, paper noise, seeded batch ==')
    path = eq68()
    rng = np.random.default_rng(2024)
    ok, errs = 0, []
    cases = [(fm, fk) for fm in (0.8, 0.9, 1.1, 1.2) for fk in (0.8, 1.2)]
    for i, (fm, fk) in enumerate(cases):
        plant = dataclasses.replace(P, m=P.m * fm, I_x=P.I_x * fm, k_lambda=P.k_lambda * fk,
                                    k_gamma=P.k_gamma * fk, k_phi=P.k_phi * fk)
        log = _path_run(path, None, VelocityFieldGains(), 30.0, plant=plant,
                        seed=int(rng.integers(1 << 30)), record_every=5)
        cte = _cte(path, log)
        up = not log.fallen
        ok += up
        if up:
            errs.append(cte.max())
        print(f'mass x{fm:.1f}, tyre stiffness x{fk:.1f}: {_summary(path, log)}')
    print(f'success {ok}/{len(cases)}; cte max over the successes: '
          f'{max(errs) if errs else float("nan"):.3f} m, median {np.median(errs):.3f} m')


if __name__ == '__main__':
    main_run()
    micro_step()
    beta2_sweep()
    agile()
    tracking()
    robustness()
