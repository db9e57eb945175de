"""
Scenario files: what the demo runs (docs/scenarios.md). No ROS imports.

A scenario is a YAML mapping; every key is checked and an unknown or bad one is an error that
names the field and the file::

    name: figure8_path_following          # optional; default: the file's stem
    description: "..."                    # optional
    plant:
      model: lagrangian                   # lagrangian | multibody (Nehaoua et al., 11 DoF)
      params: table1_racing               # a set in config/params/ or a path, relative to
                                          # this file, ~ expanded (default: sim_node's,
                                          # pocket_bike; multibody: nehaoua_2013)
    controller:
      mode: path_following                # path_following | tracking
      params: table1_racing               # the controller's model (default: the plant's;
                                          # required with a multibody plant)
      gains: {beta1: 0.0025, beta2: 100.0}   # any controller_node gain, path_v_max,
                                             # jerk_feedforward, or eic_preset (a name)
    reference: {type: eq68}               # moto_control.references.spec, odom (ENU) numbers
    start: {x: 0.0, y: 40.0, yaw: 0.0, v: 0.1, roll: 0.0}   # or: start: from_reference
    duration: 60.0                        # sim time [s]
    noise: {velocity: 0.02, acceleration: 0.005, roll: {deg: 0.3}, yaw: {deg: 0.6}}
    seed: 0

Numbers are checked against the ranges the nodes check (:mod:`~moto_sim_node.runtime.parameters`,
the
one table both nodes declare their parameters from): ``start`` against ``x0`` ... ``roll0``
(also when taken from the reference), ``noise`` against ``noise_*`` of both nodes, ``seed``,
and ``controller.gains`` against the controller's; the error names the field.

``start: from_reference`` (or omitted ``x``/``y``/``yaw``/``v``) starts on the reference at
t = 0 with its heading and speed, as a tracking run needs. A whole ``start: from_reference``
(or no ``start``) on a reference that curves at t = 0 (``|kappa| > 1e-6 1/m``) starts in the
plant's own steady turn of that curvature and speed
(:func:`moto_dynamics.lagrangian.steady_turn.start_state`: roll, steer, side slip and wheel
speeds, C2's
velocity along the tangent, so ``yaw0`` is the course minus the side-slip angle); ``sim_node``
gets it as ``curvature0`` and solves the same turn on its plant. With the multibody plant, or
when some start field is given, the start is upright (``roll``, default 0). Noise keys are those of
:class:`moto_dynamics.sensors.NoiseConfig`; omitted ones are the paper's Sec. 5.4 levels
(0 for channels the paper does not perturb).

:func:`load_scenario` returns a :class:`Scenario` whose ``sim_parameters`` and
``controller_parameters`` are the ROS parameter overrides of ``sim_node`` and
``controller_node``.
"""

from dataclasses import dataclass, fields
import math
from pathlib import Path
from typing import Any, Dict, Mapping, Union

from moto_control.eic import EIC_PRESETS
from moto_control.envelope import check_envelope, load_envelope
from moto_control.errors import MotoControlError
from moto_control.references import build_reference, check_reference, ReferenceLimits
from moto_control.velocity_field import JERK_SOURCES
from moto_dynamics import frames
from moto_dynamics.errors import MotoDynamicsError
from moto_dynamics.lagrangian.model import S
from moto_dynamics.lagrangian.steady_turn import KAPPA_MIN, path_curvature, start_state
from moto_dynamics.multibody.params import load_multibody_params
from moto_dynamics.params import is_set_name, load_params, resolve_config_file, shipped_names
from moto_dynamics.sensors import NoiseConfig

from ..runtime.parameters import DEFAULT_PARAMS, parameter_range, range_problem

__all__ = ['Scenario', 'ScenarioError', 'load_scenario', 'scenario_path', 'list_scenarios',
           'params_in_scenario']

_TOP = {'name', 'description', 'plant', 'controller', 'reference', 'start', 'duration',
        'noise', 'seed'}
_GAINS = {'b1', 'b2', 'b3', 'a1', 'a2', 'beta', 'beta1', 'beta2', 'field_gain',
          'length_scale', 'path_v_max', 'jerk_feedforward', 'jerk_source', 'eic_preset',
          'lock_fraction',
          'v_blend_width', 'v_lat_lo', 'v_lat_hi', 'slip_margin', 'int_boost', 'v_int_lo',
          'v_int_hi', 'steer_filter_tau', 'v_filter_lo', 'v_filter_hi',
          'steer_filter_tau_fast', 'v_tau_lo', 'roll_rate_max', 'envelope_check',
          'excitation', 'excitation_speed_step', 'excitation_f_min', 'excitation_f_max',
          'excitation_start', 'excitation_duration', 'model_check', 'model_check_warn'}


class ScenarioError(ValueError):
    """A scenario file is invalid; the message names the file and the field."""


@dataclass(frozen=True)
class Scenario:
    """A validated scenario."""

    name: str
    path: Path
    description: str
    model: str
    plant_params: str
    mode: str
    duration: float
    seed: int
    sim_parameters: Dict[str, Any]
    controller_parameters: Dict[str, Any]


def scenario_path(name_or_path: Union[str, Path]) -> Path:
    """
    Return the file of ``--scenario NAME|PATH``.

    A name (no suffix, no slash) is a shipped scenario of config/scenarios; anything else is a
    path, ``~`` expanded (:func:`moto_dynamics.params.resolve_config_file`).
    """
    return resolve_config_file(name_or_path, 'scenarios')


def list_scenarios() -> list:
    """Return the names of the shipped scenarios."""
    return shipped_names('scenarios')


def params_in_scenario(value: Any, scenario: Path) -> str:
    """
    Return a scenario's parameter set as the nodes' ``params_file`` takes it.

    A name stays a name (a shipped set); a path is made absolute: ``~`` expanded and a
    relative path taken from the scenario file's directory, not the working directory.

    :param value: the ``plant.params`` or ``controller.params`` entry
    :param scenario: the scenario file
    """
    text = str(value)
    return text if is_set_name(text) else str(resolve_config_file(text, 'params',
                                                                  scenario.parent))


def _num(src: str, where: str, value: Any, lo: float = -math.inf, hi: float = math.inf,
         angle: bool = False) -> float:
    if angle and isinstance(value, Mapping) and set(value) == {'deg'}:
        value = value['deg']
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f'{src}: {where}: expected a number of degrees, got {value!r}')
        value = math.radians(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f'{src}: {where}: expected a number, got {value!r}')
    value = float(value)
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ScenarioError(f'{src}: {where}: {value} is outside [{lo}, {hi}]')
    return value


def _ranged(src: str, where: str, value: Any, node: str, name: str, angle: bool = False) -> float:
    """Return the number at ``where``, checked against the range of ``node``'s ``name``."""
    value = _num(src, where, value, angle=angle)
    _check_range(src, where, value, node, name)
    return value


def _check_range(src: str, where: str, value: float, node: str, name: str) -> None:
    """Refuse ``value`` outside the range the node checks (moto_sim_node.runtime.parameters)."""
    problem = range_problem(node, name, value)
    if problem:
        raise ScenarioError(f'{src}: {where}: {problem}')


def _mapping(src: str, where: str, value: Any, allowed: set) -> Mapping:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ScenarioError(f'{src}: {where}: expected a mapping, got {value!r}')
    unknown = set(value) - allowed
    if unknown:
        raise ScenarioError(f'{src}: {where}: unknown field(s) {sorted(unknown)}; allowed: '
                            f'{sorted(allowed)}')
    return value


def _steady_start(src: str, params, D) -> tuple:
    """
    Return ``(yaw0, curvature0)`` (``odom``) of the start on a reference with ENU derivatives D.

    A straight start keeps the course as yaw and curvature 0; on a curve, the plant's steady
    turn of :func:`moto_dynamics.lagrangian.steady_turn.start_state`: its yaw (the course minus the
    side-slip angle) and the curvature for ``sim_node``'s ``curvature0``.
    """
    d = frames.planar_derivatives_from_ros(D[:3])
    v, course, kappa = path_curvature(d)
    if v <= 0.0 or abs(kappa) <= KAPPA_MIN:
        return math.atan2(D[1, 1], D[1, 0]), 0.0
    try:
        x = start_state(params, d)
    except MotoDynamicsError as exc:
        raise ScenarioError(f'{src}: start: from_reference: the reference turns at t = 0 '
                            f'but the plant cannot hold that steady turn: {exc}') from None
    return frames.yaw_to_ros(x[S.psi]), frames.curvature_to_ros(kappa)


def load_scenario(name_or_path: Union[str, Path]) -> Scenario:
    """
    Load and validate a scenario by name (config/scenarios/NAME.yaml) or path.

    :raises ScenarioError: missing file, bad YAML, or a bad field (named)
    """
    import yaml
    path = scenario_path(name_or_path)
    src = str(path)
    if not path.is_file():
        raise ScenarioError(f'{src}: no such scenario file (shipped: {list_scenarios()})')
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError(f'{src}: not valid YAML: {exc}') from None
    data = _mapping(src, 'top level', data, _TOP)
    plant = _mapping(src, 'plant', data.get('plant'), {'model', 'params'})
    model = plant.get('model', 'lagrangian')
    if model not in ('lagrangian', 'multibody'):
        raise ScenarioError(f"{src}: plant.model: must be 'lagrangian' or 'multibody', "
                            f'got {model!r}')
    plant_params = params_in_scenario(plant.get('params', DEFAULT_PARAMS[model]), path)
    try:
        if model == 'multibody':
            pp = load_multibody_params(plant_params)[0]
        else:
            pp = load_params(plant_params)
    except MotoDynamicsError as exc:
        raise ScenarioError(f'{src}: plant.params: {exc}') from None
    ctl = _mapping(src, 'controller', data.get('controller'), {'mode', 'params', 'gains'})
    mode = ctl.get('mode', 'path_following')
    if mode not in ('path_following', 'tracking'):
        raise ScenarioError(f"{src}: controller.mode: must be 'path_following' or "
                            f"'tracking', got {mode!r}")
    if model == 'multibody' and 'params' not in ctl:
        raise ScenarioError(f'{src}: controller.params: required with plant.model multibody '
                            '(the controller needs a Lagrangian design-model set, e.g. '
                            'nehaoua_2013_eic)')
    ctl_params = params_in_scenario(ctl.get('params', plant_params), path)
    try:
        load_params(ctl_params)
    except MotoDynamicsError as exc:
        raise ScenarioError(f'{src}: controller.params: {exc}') from None
    gains = _mapping(src, 'controller.gains', ctl.get('gains'), _GAINS)
    if 'reference' not in data:
        raise ScenarioError(f'{src}: reference: missing')
    try:
        traj = build_reference(data['reference'])
    except MotoControlError as exc:
        raise ScenarioError(f'{src}: {exc}') from None
    start = data.get('start', 'from_reference')
    D = traj.evaluate(0.0)
    auto = {'x': float(D[0, 0]), 'y': float(D[0, 1]), 'yaw': math.atan2(D[1, 1], D[1, 0]),
            'v': float(math.hypot(D[1, 0], D[1, 1])), 'roll': 0.0}
    curvature0 = 0.0
    if start == 'from_reference' or start == {}:
        start = {}
        if model == 'lagrangian':
            auto['yaw'], curvature0 = _steady_start(src, pp, D)
    start = _mapping(src, 'start', start, set(auto))
    st = {k: _num(src, f'start.{k}', start[k], angle=k in ('yaw', 'roll')) if k in start
          else auto[k] for k in auto}
    for k in auto:      # the ranges sim_node checks: x0, y0, yaw0, v0, roll0
        _check_range(src, f'start.{k}' + ('' if k in start else ' (from the reference)'),
                     st[k], 'sim_node', f'{k}0')
    if abs(st['roll']) >= pp.roll_limit:
        raise ScenarioError(f'{src}: start.roll: beyond the roll limit {pp.roll_limit} rad')
    duration = _num(src, 'duration', data.get('duration', 60.0), 0.01, 1e6)
    if not math.isfinite(traj.period) and duration > traj.span + 1e-9:
        raise ScenarioError(f'{src}: duration: {duration:g} s runs past the end of the '
                            f'reference at {traj.span:.2f} s (it is not periodic: the controller '
                            'has nothing to follow after it)')
    seed = data.get('seed', 0)
    seed_lo, seed_hi = parameter_range('sim_node', 'seed')
    if isinstance(seed, bool) or not isinstance(seed, int) or not seed_lo <= seed <= seed_hi:
        raise ScenarioError(f'{src}: seed: expected an integer in [{seed_lo}, {seed_hi}], '
                            f'got {seed!r}')
    noise_fields = {f.name for f in fields(NoiseConfig)}
    noise_in = _mapping(src, 'noise', data.get('noise'), noise_fields)
    noise = {k: _ranged(src, f'noise.{k}', v, 'sim_node', f'noise_{k}', angle=True)
             for k, v in noise_in.items()}
    defaults = NoiseConfig()
    full_noise = {f.name: noise.get(f.name, getattr(defaults, f.name))
                  for f in fields(NoiseConfig)}
    sim = {'model': model, 'params_file': plant_params, 'mode': 'lockstep', 'seed': seed,
           'x0': st['x'], 'y0': st['y'], 'yaw0': st['yaw'], 'v0': st['v'], 'roll0': st['roll'],
           'curvature0': curvature0}
    sim.update({f'noise_{k}': v for k, v in full_noise.items()})
    # a simulated run arms itself and rides from its start speed (the EIC starts the bike
    # from any speed); on the bike the operator arms and the engage speed applies
    controller = {'mode': mode, 'params_file': ctl_params, 'reference_file': str(path.resolve()),
                  'use_sim_time': True, 'auto_arm': True, 'engage_speed': 0.0}
    for k, v in gains.items():
        if k == 'eic_preset':             # the one named (not numeric) entry
            if not isinstance(v, str) or v not in EIC_PRESETS:
                raise ScenarioError(f'{src}: controller.gains.eic_preset: expected one of '
                                    f'{sorted(EIC_PRESETS)}, got {v!r}')
            controller[k] = v
        elif k == 'jerk_source':
            if v not in JERK_SOURCES:
                raise ScenarioError(f'{src}: controller.gains.jerk_source: expected one of '
                                    f'{list(JERK_SOURCES)}, got {v!r}')
            controller[k] = v
        elif k in ('envelope_check', 'model_check'):
            if not isinstance(v, bool):
                raise ScenarioError(f'{src}: controller.gains.{k}: expected true or '
                                    f'false, got {v!r}')
            controller[k] = v
        else:
            controller[k] = _ranged(src, f'controller.gains.{k}', v, 'controller_node', k)
    # the controller node's own start-up check (C^4, speed, roll, steer), so that the demo
    # refuses before it starts anything rather than after the controller exits
    try:
        check_reference(traj, ReferenceLimits.from_params(load_params(ctl_params)),
                        mode='path' if mode == 'path_following' else 'tracking')
    except MotoControlError as exc:
        raise ScenarioError(f'{src}: reference: refused by controller_node: {exc}') from None
    if controller.get('envelope_check', True):
        try:
            check_envelope(traj, load_envelope(ctl_params),
                           'path' if mode == 'path_following' else 'tracking',
                           v_path_max=controller.get('path_v_max') or math.inf)
        except MotoControlError as exc:
            raise ScenarioError(f'{src}: reference: {exc} (see python -m moto_control.envelope '
                                f'{ctl_params}; controller.gains.envelope_check: false runs it '
                                'anyway)') from None
    for k in ('roll', 'yaw', 'velocity'):   # the estimator's design noise: the sim's levels
        name = f'noise_{k}'
        floor = parameter_range('controller_node', name)[0]
        controller[name] = max(full_noise[k], floor)
        _check_range(src, f"noise.{k} (as the controller's {name})", controller[name],
                     'controller_node', name)
    name = data.get('name', path.stem)
    return Scenario(str(name), path, str(data.get('description', '')), model, plant_params,
                    mode, duration, seed, sim, controller)
