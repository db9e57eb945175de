"""
Closed-loop case set-up: the arguments of :func:`~moto_control.offline.loop.run_closed_loop`.

The set-ups the sweep and the benches share, written once:

- a sweep case (a plain dict, :func:`~moto_control.references.random_refs.random_suite`):
  :func:`plant_params` (the bike, perturbed), :func:`controller_for` (the node's default
  tuning), :func:`start_state` (the entry) and :func:`case_loop_kwargs`, the loop's
  arguments of the case as :func:`moto_control.offline.sweep.run_case` runs it;
- the paper's path-following run (Yi and Zhang, Sec. 5.4: eq. 68 on the Table 1 bike from
  (0, 40) at 0.1 m/s, the paper's sensor noise): :func:`paper_path_following`;
- a simulator's sensor noise from its ``noise_*`` parameters: :func:`noise_from_parameters`.
"""

import dataclasses
import math
from typing import Any, Dict, Mapping, Optional

from moto_dynamics.lagrangian.model import initial_state, S
from moto_dynamics.params import load_params, resolve_config_file
from moto_dynamics.sensors import NoiseConfig
import numpy as np

from ..eic import EICConfig
from ..references import eq68
from ..velocity_field import VelocityFieldGains

__all__ = ['PERTURBABLE', 'PAPER_BIKE', 'PAPER_START', 'plant_params', 'controller_for',
           'start_state', 'case_loop_kwargs', 'paper_path_following', 'noise_from_parameters']

#: Plant parameters a case may scale by a factor (``perturb``).
PERTURBABLE = ('m', 'k_gamma', 'k_phi', 'k_lambda', 'h', 'I_x')
#: The paper's bike (Table 1) and the start of its path-following runs (Sec. 5.4): upright at
#: (X, Y) = (0, 40) m, 0.1 m/s.
PAPER_BIKE = 'table1_racing'
PAPER_START = {'v0': 0.1, 'X': 0.0, 'Y': 40.0}


def plant_params(case: Mapping[str, Any]):
    """
    Return ``(plant, nominal)`` parameters: the case's bike with ``perturb``, the controller's.

    ``nominal``, the controller's model, is the case's ``controller_bike`` (a set name or
    path: e.g. an identified set riding the true bike) or else the ``bike`` itself.

    :param case: the case
    """
    bike = _load_params(case['bike'])
    nominal = _load_params(case['controller_bike']) if case.get('controller_bike') else bike
    factors = dict(case.get('perturb') or {})
    bad = set(factors) - set(PERTURBABLE)
    if bad:
        raise ValueError(f'perturb: unknown parameter(s) {sorted(bad)}; allowed {PERTURBABLE}')
    plant = dataclasses.replace(bike, **{k: getattr(bike, k) * float(f)
                                         for k, f in factors.items()})
    return plant, nominal


#: parameter sets read so far, by (file, modification time, size): a sweep's worker reads
#: its bike's file once, not once a case
_PARAMS_READ: Dict[tuple, Any] = {}


def _load_params(name_or_path):
    """Return ``load_params(name_or_path)``, read once while the file is unchanged."""
    path = resolve_config_file(name_or_path)
    try:
        st = path.stat()
    except OSError:
        return load_params(name_or_path)       # its error names the file
    key = (str(path), st.st_mtime_ns, st.st_size)
    params = _PARAMS_READ.get(key)
    if params is None:
        if len(_PARAMS_READ) >= 64:
            _PARAMS_READ.clear()
        params = _PARAMS_READ[key] = load_params(name_or_path)
    return params


def controller_for(params, case: Mapping[str, Any]):
    """
    Return ``(EICConfig, VelocityFieldGains)`` for a case (one place to swap the tuning).

    The node's defaults: the EIC derived from the bike's nominal model
    (``EICConfig.preset('bike')``) and the velocity field with its jerk feedforward on
    (``controller_node``'s ``jerk_feedforward`` default, 1). A case's ``controller`` mapping
    may name ``eic_preset`` and :class:`EICConfig` or :class:`VelocityFieldGains` fields.

    :param params: the controller's model (nominal parameters)
    :param case: the case
    """
    design = dict(case.get('controller') or {})
    preset = design.pop('eic_preset', 'bike')
    vf_names = {f.name for f in dataclasses.fields(VelocityFieldGains)}
    vf_kw = {'jerk_feedforward': 1.0}
    vf_kw.update({k: v for k, v in design.items() if k in vf_names})
    eic_kw = {k: v for k, v in design.items() if k not in vf_names}
    return EICConfig.preset(preset, params=params, **eic_kw), VelocityFieldGains(**vf_kw)


def _steady_state_fn():
    try:
        from moto_dynamics.lagrangian.steady_turn import steady_state
    except ImportError:
        return None
    return steady_state


def start_state(params, traj, entry: str):
    """
    Return ``(x0, entry_used)``: the plant state at the reference's start.

    ``'straight'``: upright, rolling freely at the start speed, heading along the reference.
    ``'steady'``: ``steady_state(params, v, kappa)`` of ``moto_dynamics.lagrangian.steady_turn``
    with
    the signed curvature of the start point (> 0 turning from +X to +Y), moved to the start
    point and turned so that the rear contact's velocity is along the reference; without
    that module (or on a straight start) the straight start, ``entry_used`` saying so.

    :param params: plant parameters
    :param traj: the reference
    :param entry: ``'straight'`` or ``'steady'``
    """
    if entry not in ('straight', 'steady'):
        raise ValueError(f"entry must be 'straight' or 'steady', got {entry!r}")
    D = traj.evaluate(0.0)
    v0 = float(math.hypot(D[1, 0], D[1, 1]))
    course = float(math.atan2(D[1, 1], D[1, 0]))
    kappa = float((D[1, 0] * D[2, 1] - D[1, 1] * D[2, 0]) / v0 ** 3)
    steady = _steady_state_fn() if entry == 'steady' else None
    if steady is None or abs(kappa) < 1e-9:
        return initial_state(params, v0=v0, X=float(D[0, 0]), Y=float(D[0, 1]),
                             psi=course), 'straight'
    x0 = np.array(steady(params, v0, kappa), dtype=float)
    x0[S.X], x0[S.Y] = D[0, 0], D[0, 1]
    x0[S.psi] = course - math.atan2(x0[S.v_ry], x0[S.v_rx])
    return x0, 'steady'


def case_loop_kwargs(case: Mapping[str, Any], traj, entry: Optional[str] = None,
                     params=None):
    """
    Return ``(kwargs, entry_used)``: the :func:`run_closed_loop` arguments of a sweep case.

    The plant (:func:`plant_params`), the controller (:func:`controller_for` on the nominal
    model), the start on ``traj`` (:func:`start_state`), the paper's sensor noise and the
    case's seed, and the mode's reference (``reference``, or ``path`` and ``vf_gains``);
    not the duration ``T``.

    :param case: the case
    :param traj: its reference as the loop runs it (SAE axes)
    :param entry: the entry (default the case's, ``'straight'`` when it names none)
    :param params: ``(plant, nominal)`` when already loaded (default :func:`plant_params`)
    """
    plant, nominal = params if params is not None else plant_params(case)
    x0, entry_used = start_state(plant, traj, entry or case.get('entry', 'straight'))
    cfg, vf = controller_for(nominal, case)
    kw = {'plant_params': plant, 'cfg': cfg, 'x0': x0, 'noise': NoiseConfig(),
          'seed': int(case['seed'])}
    kw.update({'reference': traj} if case['mode'] == 'tracking'
              else {'path': traj, 'vf_gains': vf})
    return kw, entry_used


def paper_path_following(T: float, vf_gains: Optional[VelocityFieldGains] = None,
                         plant=None, preset: str = 'paper', path=None,
                         start: Optional[Mapping[str, float]] = None,
                         **loop) -> Dict[str, Any]:
    """
    Return the :func:`run_closed_loop` arguments of the paper's path-following run.

    Eq. (68) path following (Yi and Zhang, Sec. 5.4) on the Table 1 bike: the controller's model
    the nominal set with EIC preset ``preset``, upright from :data:`PAPER_START`, the
    paper's sensor noise; the velocity field ``vf_gains`` (default: its defaults).

    :param T: duration [s]
    :param vf_gains: velocity-field gains
    :param plant: the plant's parameters (default the nominal set: no model error)
    :param preset: :data:`~moto_control.eic.EIC_PRESETS` name of the controller
    :param path: the path (default :func:`~moto_control.references.eq68`)
    :param start: ``initial_state`` keywords of the start (default :data:`PAPER_START`)
    :param loop: further :func:`run_closed_loop` arguments (``noise``, ``seed``,
        ``record_every``, ...; default noise the paper's, seed 0)
    """
    model = _load_params(PAPER_BIKE)         # read once while the file is unchanged
    plant = model if plant is None else plant
    kw = {'plant_params': plant, 'cfg': EICConfig.preset(preset, params=model),
          'x0': initial_state(model, **(PAPER_START if start is None else start)), 'T': T,
          'path': eq68() if path is None else path,
          'vf_gains': VelocityFieldGains() if vf_gains is None else vf_gains,
          'noise': NoiseConfig(), 'seed': 0}
    kw.update(loop)
    return kw


def noise_from_parameters(sim: Mapping[str, Any]) -> NoiseConfig:
    """Return the sensor noise of a simulator's parameters (its ``noise_<field>`` values)."""
    return NoiseConfig(**{f.name: sim[f'noise_{f.name}'] for f in dataclasses.fields(NoiseConfig)})
