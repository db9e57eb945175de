"""
Closed-loop sweeps of random references on dask.distributed (no ROS).

:func:`run_case` runs one case (a plain dict, as
:func:`~moto_control.references.random_refs.random_suite` makes) offline,
:func:`run_closed_loop` with the paper's sensor noise and the case's seed, and returns one
flat row; :func:`run_sweep` runs many on a ``LocalCluster`` (or a given scheduler) and keeps
the rows in case order; :func:`run_suite` (the CLI) draws each case of a random suite on the
worker that runs it. Usage::

    python -m moto_control.offline.sweep --bike pocket_bike --n 50 --seed 0 --out runs/sweep
        [--scheduler ADDR] [--workers 2] [--duration 30] [--modes tracking path_following]

(``--bike`` a set name of config/params or a path, ``~`` expanded: the cases carry it as an
absolute path and are named after the file's stem, :func:`bike_label`) writes ``table.csv``
(one row per case), ``cases.yaml`` (the inputs, each ``spec`` a scenario ``reference:``
mapping), ``scenarios/*.yaml`` (each case as a demo scenario,
:func:`scenario_for`: ``make demo DEMO_ARGS='--scenario runs/sweep/scenarios/NAME.yaml'``),
``summary.json``, ``envelope_map.png`` (speed x tightest
radius, coloured by the largest cross-track error, falls marked x, with the envelope's
smallest radius) and ``error_hist.png``.

Frames: a case's ``spec`` is in ENU ``odom`` numbers, as a scenario's ``reference:``;
:func:`run_case` runs it in the controller's SAE axes
(:class:`~moto_control.references.spec.SaeReference`, through :mod:`moto_dynamics.frames`), as
``controller_node`` does, so that the offline loop and the ROS run see the same curve, start
and noise draws (the errors are measured against the SAE curve).

Case fields: ``bike`` (parameter set), ``kind``, ``mode`` (``'tracking'`` or
``'path_following'``), ``entry`` (``'straight'``: upright at the reference's start point,
heading and speed; ``'steady'``: in the steady turn there, from
``moto_dynamics.lagrangian.steady_turn.steady_state`` when that module exists, else upright,
and the row says ``steady_fallback``), ``seed`` (sensor noise), ``duration`` [s], ``spec``;
optional
``perturb`` (factors on the *plant's* ``m, k_gamma, k_phi, k_lambda, h, I_x``; the controller
keeps the nominal set), ``plant`` (``'lagrangian'``, the default: the Lagrangian plant of
``bike``; or ``'multibody'``: the multibody set ``plant_params``, e.g. ``nehaoua_2013``,
through the simulator core, :func:`moto_control.offline.loop.run_sim_loop`, with the controller on
``bike``, its matched Lagrangian set, :data:`MULTIBODY_MODELS`; upright straight entry, no
``perturb``), ``transient`` [s] (left out of the error figures; default
:data:`~moto_control.offline.metrics.ERROR_WINDOW_START`), ``design`` (copied into the row as
``design_*``).

Row figures: ``fallen``, ``t_end`` [s], ``cross_track_max`` and ``cross_track_rms`` [m]
(distance to the nearest point of the reference path, samples after the transient),
``position_error_max`` [m] (to the moving reference point, same window), ``max_abs_roll``,
``max_abs_steer`` [rad], ``wall_time`` [s], and the reference's own ``ref_v_min, ref_v_max,
ref_R_min, ref_v_at_R_min`` (the speed where it is tightest), ``ref_lean_max``.
"""

import argparse
from contextlib import contextmanager
import json
import math
from pathlib import Path
import sys
import threading
import time
from typing import Any, Dict, List, Mapping, Optional, Sequence

from moto_dynamics import frames
from moto_dynamics.lagrangian.model import S
from moto_dynamics.params import is_set_name, resolve_config_file
import numpy as np

from .cases import case_loop_kwargs, PERTURBABLE, plant_params
from .loop import run_closed_loop, run_sim_loop
from .metrics import cross_track, ERROR_WINDOW_START, finite_max_abs, rms
from ..references.random_refs import G, MODES, path_samples
from ..references.spec import build_reference, SaeReference

__all__ = ['MULTIBODY_MODELS', 'PLANTS', 'WALL_FIELDS', 'bike_label', 'case_cost', 'connect',
           'plot_sweep', 'run_case', 'run_suite', 'run_sweep', 'scenario_for', 'summarise',
           'main']

#: Plant models of a case (``plant``): the Lagrangian plant of the controller's own set
#: (perturbed), or a multibody set through the simulator core (:mod:`moto_control.offline.loop`).
PLANTS = ('lagrangian', 'multibody')
#: The multibody sets and the Lagrangian set each one's controller runs on (its matched
#: model, as scenario figure8_multibody does): a case's ``bike`` when ``plant_params`` is one.
MULTIBODY_MODELS = {'nehaoua_2013': 'nehaoua_2013_eic', 'pocket_bike_multibody': 'pocket_bike'}
#: Row fields that vary from run to run of the same case.
WALL_FIELDS = ('wall_time', 'loop_wall_time')


def scenario_for(case: Mapping[str, Any], entry: Optional[str] = None,
                 reference=None) -> Dict[str, Any]:
    """
    Return a scenario mapping (``moto_sim_node.logic.scenario``) that runs the case in the demo.

    The plant is the nominal Lagrangian set (a scenario cannot scale parameters, so
    ``perturb`` is left out), the noise the paper's, and the seed the case's. The start is
    the case's entry: ``from_reference`` (in the steady turn where the reference curves at
    t = 0, upright where it is straight) for ``'steady'``; for ``'straight'`` on a reference
    that curves at t = 0, an explicit upright start on it (x, y, course, speed, roll 0), as
    :func:`run_case` starts it.

    :param case: the case
    :param entry: the entry to write (default the case's; e.g. the row's ``entry_used``)
    :param reference: the case's reference, ``build_reference(case['spec'])``, when built
    """
    from moto_dynamics.lagrangian.steady_turn import KAPPA_MIN   # the scenario's own test
    entry = entry or case.get('entry', 'straight')
    start: Any = 'from_reference'
    if entry == 'straight':
        if reference is None:
            reference = build_reference(case['spec'])
        D = reference.evaluate(0.0)
        v = float(math.hypot(D[1, 0], D[1, 1]))
        kappa = float((D[1, 0] * D[2, 1] - D[1, 1] * D[2, 0]) / v ** 3)
        if abs(kappa) > KAPPA_MIN:      # from_reference would start in the steady turn
            start = {'x': float(D[0, 0]), 'y': float(D[0, 1]),
                     'yaw': float(math.atan2(D[1, 1], D[1, 0])), 'v': v, 'roll': 0.0}
    return {'name': f"sweep_{bike_label(case['bike'])}_{int(case.get('index', 0)):03d}_"
                    f"{case['kind']}",
            'description': f"random {case['kind']} from moto_control.references.random_refs "
                           f"({case['mode']}, entry {case.get('entry', 'straight')}, "
                           f"seed {case['seed']})",
            'plant': {'model': 'lagrangian', 'params': case['bike']},
            'controller': {'mode': case['mode']},
            'reference': case['spec'], 'start': start,
            'duration': float(case.get('duration', 30.0)), 'seed': int(case['seed'])}


def bike_label(bike: str) -> str:
    """
    Return the name of a case's ``bike`` in case names and summaries: a path's file stem.

    :param bike: a parameter set name (returned as it is) or a path
    """
    return str(bike) if is_set_name(str(bike)) else Path(str(bike)).stem


def _flat_inputs(case: Mapping[str, Any]) -> Dict[str, Any]:
    """Return the case's inputs as flat row fields."""
    row = {k: case[k] for k in ('index', 'bike', 'controller_bike', 'kind', 'mode', 'entry',
                                'seed', 'duration') if k in case}
    spec = case['spec']
    row['ref_type'] = spec.get('type')
    for k, v in spec.items():
        if k != 'type' and isinstance(v, (int, float, bool)):
            row[f'spec_{k}'] = v
    row['spec_json'] = json.dumps(spec, sort_keys=True)
    for k in PERTURBABLE:
        row[f'perturb_{k}'] = float((case.get('perturb') or {}).get(k, 1.0))
    for k, v in (case.get('design') or {}).items():
        row[f'design_{k}'] = v
    return row


def run_case(case: Mapping[str, Any]) -> Dict[str, Any]:
    """
    Run one case offline and return its flat row (see the module docstring).

    A pure function of the case: the same case gives the same row but for ``wall_time`` and
    ``loop_wall_time``.

    :param case: the case (``bike, kind, mode, entry, seed, duration, spec``, optional
        ``perturb``, ``transient``, ``design``)
    """
    return _run_case(case)[0]


class _Samples:
    """A reference whose last ``evaluate_many`` is kept (its samples serve twice)."""

    def __init__(self, traj):
        self.traj = traj
        self.span = traj.span
        self.ts = self.values = None

    def evaluate_many(self, ts):
        self.ts, self.values = ts, self.traj.evaluate_many(ts)
        return self.values


def _run_case(case):
    """Return ``(row, reference)`` of :func:`run_case` (the ENU reference it built)."""
    wall0 = time.perf_counter()
    row = _flat_inputs(case)
    mode = case['mode']
    if mode not in MODES:
        raise ValueError(f'mode must be one of {MODES}, got {mode!r}')
    plant, nominal = plant_params(case)
    # the spec is in ENU numbers (as a scenario's); the loop runs it in SAE axes, as the ROS
    # controller does (moto_dynamics.frames): the same curve, start and noise draws
    enu = build_reference(case['spec'])
    traj = SaeReference(enu)
    samples = _Samples(enu)
    _, v, kappa = path_samples(samples, _POLYLINE_FIRST)
    # the same parameters as the first pass of the cross-track polyline
    # (metrics.reference_polyline): its positions, in SAE axes, are these, Y mirrored
    first = None
    if np.array_equal(samples.ts, np.linspace(0.0, traj.span, _POLYLINE_FIRST + 1)):
        first = np.array(samples.values[:, 0, :], dtype=float)
        first[:, 1] *= -1.0
    row.update(ref_v_min=float(v.min()), ref_v_max=float(v.max()),
               ref_R_min=float(1.0 / kappa.max()) if kappa.max() > 0.0 else math.inf,
               ref_v_at_R_min=float(v[np.argmax(kappa)]),
               ref_lean_max=float(np.arctan(np.max(v * v * kappa) / G)))
    plant_model = case.get('plant', 'lagrangian')
    if plant_model not in PLANTS:
        raise ValueError(f'plant must be one of {PLANTS}, got {plant_model!r}')
    row['plant'] = plant_model
    entry = case.get('entry', 'straight')
    if plant_model == 'multibody':
        if case.get('perturb'):
            raise ValueError('perturb: the multibody plant takes no perturbation')
        entry = 'straight'                 # the multibody plant starts upright and straight
        row['plant_params'] = case['plant_params']
    kw, entry_used = case_loop_kwargs(case, traj, entry, (plant, nominal))
    row['entry_used'] = entry_used
    row['steady_fallback'] = case.get('entry') == 'steady' and entry_used != 'steady'
    T = float(case.get('duration', 30.0))
    if not math.isfinite(enu.period):
        T = min(T, enu.t_end - 0.05)        # an open reference ends
    row['T_run'] = T
    if plant_model == 'multibody':
        log = _multibody_loop(case, kw, T)
    else:
        log = run_closed_loop(T=T, **kw)
    t = log.col('t')
    xy = np.column_stack([log.col('X'), log.col('Y')])
    transient = float(case.get('transient', ERROR_WINDOW_START))
    win = t >= t[0] + transient
    cross = cross_track(traj, xy[win], first=first) if win.any() else np.zeros(0)
    pos = np.hypot(*(xy[win] - np.column_stack([log.col('ref_X'), log.col('ref_Y')])[win]).T)

    def nan_if_none(x):
        return math.nan if x is None else float(x)

    row.update(
        fallen=bool(log.fallen), t_end=float(log.t_end), transient=transient,
        cross_track_max=nan_if_none(finite_max_abs(cross)),
        cross_track_rms=nan_if_none(rms(cross)),
        position_error_max=nan_if_none(finite_max_abs(pos)),
        max_abs_roll=nan_if_none(finite_max_abs(log.col('phi'))),
        max_abs_steer=nan_if_none(finite_max_abs(log.col('steer'))),
        loop_wall_time=float(log.wall), wall_time=time.perf_counter() - wall0)
    return row, enu


#: samples of a reference's path for its ref_* figures (random_refs.path_samples), the
#: same as the first pass of its cross-track polyline (metrics.reference_polyline)
_POLYLINE_FIRST = 1000


def _multibody_loop(case, kw, T):
    """Run the case on its multibody plant (``plant_params``) through the simulator core."""
    from moto_dynamics.simulator import InitialState, make_plant, Simulator
    x0 = kw['x0']
    x, y = frames.position_to_ros(float(x0[S.X]), float(x0[S.Y]))
    start = InitialState(x=x, y=y, yaw=frames.yaw_to_ros(float(x0[S.psi])),
                         v0=float(x0[S.v_rx]))
    sim = Simulator(make_plant('multibody', case['plant_params']), start, noise=kw['noise'],
                    seed=kw['seed'])
    mode = {k: kw[k] for k in ('reference', 'path', 'vf_gains') if k in kw}
    return run_sim_loop(sim, kw['cfg'], T, **mode)


def _error_row(case, exc):
    row = _flat_inputs(case)
    row.update(error=f'{type(exc).__name__}: {exc}', fallen=math.nan)
    return row


def run_sweep(cases: Sequence[Mapping[str, Any]], scheduler: Optional[str] = None,
              n_workers: int = 2, progress: bool = True, as_frame: bool = True):
    """
    Run every case on dask.distributed; return the rows in case order.

    Without ``scheduler`` a ``LocalCluster(n_workers, threads_per_worker=1, processes=True)``
    is started and closed again; with one, ``Client(scheduler)`` joins it (its workers must
    import this package, at the same version: :func:`connect`). A case that raises gives a
    row with its inputs and an ``error`` field instead of stopping the sweep. The longest
    cases are handed out first (:func:`case_cost`); the rows do not depend on the order.

    :param cases: the cases
    :param scheduler: address of a running scheduler (None: a local cluster)
    :param n_workers: worker processes of the local cluster [1]
    :param progress: show a tqdm bar over the finished cases
    :param as_frame: return a ``pandas.DataFrame`` (else a list of dicts)
    """
    cases = list(cases)
    with connect(scheduler, n_workers) as client:
        futures = _submit(client, _run_case_task, [(c,) for c in cases],
                          [case_cost(c) for c in cases])
        rows = _gather(futures, progress, lambda i, exc: _error_row(cases[i], exc))
    return _as_frame(rows) if as_frame else rows


def run_suite(env, n: int, seed: int, scheduler: Optional[str] = None, n_workers: int = 2,
              progress: bool = True, as_frame: bool = True, **suite):
    """
    Draw :func:`~moto_control.references.random_refs.random_suite` on the workers and run it.

    Each task draws one case (:func:`~moto_control.references.random_refs.random_case`
    ``(env, i, seed, **suite)``, the case ``random_suite(env, n, seed, **suite)[i]``) and
    runs it (:func:`run_case`): the draws share the workers too. Returns ``(cases, rows)``,
    both in case order, the rows those of ``run_sweep(random_suite(env, n, seed, **suite))``;
    a draw that fails (no reference inside the envelope) raises, as ``random_suite`` does.

    :param env: the envelope (sent to the workers once)
    :param n: number of cases [1]
    :param seed: suite seed [1]
    :param scheduler: address of a running scheduler (None: a local cluster)
    :param n_workers: worker processes of the local cluster [1]
    :param progress: show a tqdm bar over the finished cases
    :param as_frame: return the rows as a ``pandas.DataFrame`` (else a list of dicts)
    :param suite: ``modes, duration, bike, kinds, margin`` of ``random_suite``
    """
    cases, rows, _ = _run_suite(env, n, seed, scheduler, n_workers, progress, suite)
    return cases, (_as_frame(rows) if as_frame else rows)


def _run_suite(env, n, seed, scheduler, n_workers, progress, suite):
    """Return ``(cases, rows, scenarios)`` of :func:`run_suite` (:func:`scenario_for` each)."""
    from ..references.random_refs import KINDS, random_case
    kinds = suite.get('kinds', KINDS)
    duration = float(suite.get('duration', 30.0))
    cases: List[Optional[Dict[str, Any]]] = [None] * int(n)

    def failed(i, exc):
        if isinstance(exc, _DrawError):
            raise exc.args[0]
        cases[i] = random_case(env, i, seed, **suite)  # drawn again here: the worker died
        return _error_row(cases[i], exc), None

    # the envelope's speed table, made here while the cluster starts, is sent made
    table = None
    if hasattr(env, 'kappa_max_array'):
        table = threading.Thread(target=env.kappa_max_array, args=(np.array([env.v_min]),))
        table.start()
    try:
        with connect(scheduler, n_workers) as client:
            if table is not None:
                table.join()
            [env_f] = client.scatter([env], broadcast=True, hash=False)
            costs = [case_cost({'kind': kinds[i % len(kinds)], 'duration': duration}, True)
                     for i in range(n)]
            futures = _submit(client, _draw_and_run_task,
                              [(env_f, i, seed, suite) for i in range(n)], costs)
            out = _gather(futures, progress, failed)
    finally:
        if table is not None:
            table.join()
    rows, scenarios = [], []
    for i, got in enumerate(out):
        if len(got) == 3:
            cases[i], *got = got
        rows.append(got[0])
        scenarios.append(got[1])
    return cases, rows, scenarios


@contextmanager
def connect(scheduler: Optional[str] = None, n_workers: int = 2):
    """
    Yield a dask ``Client``: of a local cluster, or of the scheduler at ``scheduler``.

    Without ``scheduler``: a ``LocalCluster(n_workers, threads_per_worker=1, processes=True)``
    without a dashboard, closed again on exit. With one (``tcp://host:8786``), a client of
    that scheduler, whose workers (``dask worker tcp://host:8786`` on each machine) must
    import this package at the same version (docs/envelope.md); the cluster stays up.

    :param scheduler: address of a running scheduler (None: a local cluster)
    :param n_workers: worker processes of the local cluster [1]
    """
    from dask.distributed import Client, LocalCluster
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=int(n_workers), threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


#: CPU seconds of a 30 s case of each kind on the Lagrangian plant (pocket bike and Table 1,
#: 2.6 GHz): its run (the open references and the splines evaluate their curves slowest) and
#: its draw (sizing the reference in the envelope, checking it on samples)
_RUN_COST = {'circle': 0.35, 'lissajous': 0.35, 'lissajous_ratio': 0.4, 'lane_change': 0.55,
             'double_lane_change': 0.6, 'slalom': 0.6, 'course': 0.6, 'spline': 0.7,
             'speed_profile': 0.7}
_DRAW_COST = {'circle': 0.0, 'lissajous': 0.15, 'lissajous_ratio': 0.15, 'lane_change': 0.15,
              'double_lane_change': 0.2, 'slalom': 0.15, 'course': 0.2, 'spline': 0.25,
              'speed_profile': 0.25}


def case_cost(case: Mapping[str, Any], drawn_there: bool = False) -> float:
    """
    Return a case's expected CPU time [s] (the sweeps hand out the longest first).

    Its run's, proportional to its duration, ten times as much on the multibody plant (1 kHz,
    its inner loops); plus its draw's with ``drawn_there`` (:func:`run_suite`). Rough figures
    of this machine: only their order matters.

    :param case: the case (``kind``, ``duration``, ``plant``)
    :param drawn_there: the worker draws the case too
    """
    kind = case.get('kind')
    cost = _RUN_COST.get(kind, 0.6) * float(case.get('duration', 30.0)) / 30.0
    cost *= 10.0 if case.get('plant') == 'multibody' else 1.0
    return cost + (_DRAW_COST.get(kind, 0.2) if drawn_there else 0.0)


class _DrawError(Exception):
    """A case's draw failed on a worker (the original exception is ``args[0]``)."""


def _run_case_task(case):
    """Run one case on a worker (a raise is the row's ``error``)."""
    try:
        return run_case(case)
    except Exception as exc:    # noqa: B902 - one failed case must not end the sweep
        return _error_row(case, exc)


def _draw_and_run_task(env, index, seed, suite):
    """
    Draw case ``index`` of the suite on a worker and run it.

    Return ``(case, row, scenario)``: the scenario of :func:`scenario_for`, made from the
    reference the run built (None if it raised: the client makes it, or raises, as before).
    """
    from ..references.random_refs import random_case
    try:
        case = random_case(env, index, seed, **suite)
    except Exception as exc:    # noqa: B902 - re-raised by the client as it is
        raise _DrawError(exc) from exc
    enu = None
    try:
        row, enu = _run_case(case)
    except Exception as exc:    # noqa: B902 - one failed case must not end the sweep
        row = _error_row(case, exc)
    try:
        scenario = scenario_for(case, reference=enu)
    except Exception:           # noqa: B902 - the client makes it again
        scenario = None
    return case, row, scenario


def _submit(client, fn, args, costs):
    """Submit ``fn(*args[i])`` for every i, the highest cost first; return the futures."""
    order = sorted(range(len(args)), key=lambda i: -costs[i])
    futures = [None] * len(args)
    for rank, i in enumerate(order):
        futures[i] = client.submit(fn, *args[i], pure=False, priority=len(order) - rank)
    return futures


def _gather(futures, progress, failed):
    """Return the futures' results in order; a failed one's is ``failed(i, exception)``."""
    from dask.distributed import as_completed
    where = {f.key: i for i, f in enumerate(futures)}
    out: List[Any] = [None] * len(futures)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(futures), desc='cases', unit='case', file=sys.stderr)
    for fut in as_completed(futures):
        i = where[fut.key]
        try:
            out[i] = fut.result()
        except Exception as exc:   # noqa: B902 - one lost case must not end the sweep
            out[i] = failed(i, exc)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return out


def _as_frame(rows):
    import pandas as pd
    return pd.DataFrame(rows)


def summarise(df) -> Dict[str, Dict[str, float]]:
    """
    Return per bike: cases, fraction still up, 95th percentile and max of the cross-track max.

    The error figures are over the cases that stayed up (a fall's error is not a tracking
    error); ``errors`` counts cases that raised.

    :param df: the sweep table
    """
    out = {}
    for bike, g in df.groupby(df['bike'].map(bike_label)):
        ok = g[g['fallen'] == False] if 'fallen' in g else g  # noqa: E712 (NaN: raised)
        err = ok['cross_track_max'].dropna() if 'cross_track_max' in ok else []
        out[str(bike)] = {
            'cases': int(len(g)),
            'fraction_up': float(len(ok) / len(g)) if len(g) else math.nan,
            'errors': int(g['error'].notna().sum()) if 'error' in g else 0,
            'cross_track_p95': float(np.percentile(err, 95)) if len(err) else math.nan,
            'cross_track_max': float(np.max(err)) if len(err) else math.nan,
        }
    return out


def plot_sweep(df, env, out: Path) -> List[Path]:
    """
    Write ``envelope_map.png`` and ``error_hist.png`` of a sweep table into ``out``.

    :param df: the sweep table
    :param env: the envelope (None: no envelope line)
    :param out: output directory
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    paths = []
    fig, ax = plt.subplots(figsize=(7, 5))
    up = df[df['fallen'] == False]  # noqa: E712
    down = df[df['fallen'] == True]  # noqa: E712
    speed = 'ref_v_at_R_min'
    sc = ax.scatter(up[speed], up['ref_R_min'], c=up['cross_track_max'], cmap='viridis',
                    s=30, edgecolors='k', linewidths=0.3)
    fig.colorbar(sc, ax=ax, label='max cross-track error [m]')
    if len(down):
        ax.scatter(down[speed], down['ref_R_min'], marker='x', c='red', s=40, label='fell')
    if env is not None:
        from ..references.random_refs import MARGIN, R_lo
        vs = np.linspace(env.v_min, env.v_max, 100)
        ax.plot(vs, [R_lo(env, v, 1.0) for v in vs], 'k-', label='envelope: smallest R')
        ax.plot(vs, [R_lo(env, v, MARGIN) for v in vs], 'k--',
                label=f'{MARGIN:.0%} of the limits')
    ax.set_yscale('log')
    ax.set_xlabel('reference speed where it is tightest [m/s]')
    ax.set_ylabel('tightest radius of the reference [m]')
    ax.set_title(f'{", ".join(sorted(set(map(bike_label, df["bike"].unique()))))}: '
                 f'{len(df)} cases')
    ax.legend(loc='upper left', fontsize=8)
    fig.tight_layout()
    paths.append(out / 'envelope_map.png')
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 4))
    for mode, g in up.groupby('mode'):
        vals = g['cross_track_max'].dropna()
        if len(vals):
            ax.hist(vals, bins=20, alpha=0.6, label=f'{mode} ({len(vals)})')
    ax.set_xlabel('max cross-track error after the transient [m]')
    ax.set_ylabel('cases')
    ax.set_title(f'cases up: {len(up)} of {len(df)}')
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    paths.append(out / 'error_hist.png')
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    return paths


def _parse(argv):
    ap = argparse.ArgumentParser(prog='python -m moto_control.offline.sweep',
                                 description='Closed-loop sweep of random references.')
    ap.add_argument('--bike', default='pocket_bike',
                    help='parameter set: a name of config/params or a path (~ expanded)')
    ap.add_argument('--n', type=int, default=50, help='number of cases')
    ap.add_argument('--seed', type=int, default=0, help='suite seed')
    ap.add_argument('--out', default='runs/sweep', help='output directory')
    ap.add_argument('--scheduler', default=None, metavar='ADDR',
                    help='a running dask scheduler (tcp://HOST:8786) instead of a local cluster; '
                    'its workers need this package at the same version (docs/envelope.md)')
    ap.add_argument('--workers', type=int, default=2,
                    help='worker processes of the local cluster (not with --scheduler)')
    ap.add_argument('--duration', type=float, default=30.0, help='run length per case [s]')
    ap.add_argument('--modes', nargs='+', default=list(MODES), choices=MODES)
    ap.add_argument('--kinds', nargs='+', default=None, metavar='KIND',
                    help="reference kinds (default the suite's six; random_refs.ALL_KINDS "
                    'adds lissajous_ratio, course, speed_profile)')
    ap.add_argument('--margin', type=float, default=None,
                    help='fraction of each envelope limit a reference may use (0.8; 1: the edge)')
    ap.add_argument('--no-progress', action='store_true', help='no progress bar')
    return ap.parse_args(argv)


def main(argv=None) -> int:
    """Run the CLI (see the module docstring); return the exit status."""
    args = _parse(argv)
    import yaml
    from ..references.random_refs import ALL_KINDS, KINDS, MARGIN
    from moto_control.envelope import load_envelope
    from moto_control.errors import MotoControlError
    from moto_dynamics.errors import MotoDynamicsError
    # a path is made absolute, so that every worker and every written scenario finds it
    bike = args.bike if is_set_name(args.bike) else str(resolve_config_file(args.bike))
    try:
        env = load_envelope(bike)
    except (MotoControlError, MotoDynamicsError) as exc:
        print(f'sweep: --bike {args.bike}: {exc}', file=sys.stderr)
        return 2
    kinds = tuple(args.kinds) if args.kinds else KINDS
    bad = [k for k in kinds if k not in ALL_KINDS]
    if bad:
        print(f'sweep: --kinds: {bad[0]!r} is not one of {", ".join(ALL_KINDS)}', file=sys.stderr)
        return 2
    margin = MARGIN if args.margin is None else args.margin
    if not 0.0 < margin <= 1.0:
        print(f'sweep: --margin: must be in (0, 1], got {margin}', file=sys.stderr)
        return 2
    # the cases are drawn on the workers, each where it runs (run_suite): the same cases as
    # random_suite draws here
    cases, rows, scenarios = _run_suite(
        env, args.n, args.seed, args.scheduler, args.workers, not args.no_progress,
        {'modes': tuple(args.modes), 'duration': args.duration, 'bike': bike, 'kinds': kinds,
         'margin': margin})
    df = _as_frame(rows)
    out = Path(args.out).expanduser()
    out.mkdir(parents=True, exist_ok=True)
    with open(out / 'cases.yaml', 'w') as fh:
        yaml.safe_dump(cases, fh, sort_keys=False)
    (out / 'scenarios').mkdir(exist_ok=True)
    for case, sc in zip(cases, scenarios):
        sc = sc or scenario_for(case)          # made on the worker, from the run's reference
        with open(out / 'scenarios' / f"{sc['name']}.yaml", 'w') as fh:
            yaml.safe_dump(sc, fh, sort_keys=False)
    df.to_csv(out / 'table.csv', index=False)
    summary = summarise(df)
    with open(out / 'summary.json', 'w') as fh:
        json.dump(summary, fh, indent=2)
    plot_sweep(df, env, out)
    print(json.dumps(summary, indent=2))
    print(f'wrote {out}/table.csv, cases.yaml, scenarios/, summary.json, envelope_map.png, '
          'error_hist.png')
    return 0


if __name__ == '__main__':
    # the importable module's main: the tasks it submits are then this package's functions,
    # which a worker imports (a function of __main__ would travel by value)
    from moto_control.offline.sweep import main as _main
    sys.exit(_main())
