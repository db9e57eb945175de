"""
Parameters of the Lagrangian riderless-motorcycle plant (Yi and Zhang, Table 1, Sec. 3, 5.1).

All values are SI. Angles are radians; a YAML file may write an angle as ``{deg: 26.1}``.
Each field's metadata carries its unit, the paper's symbol and a lower/upper bound, so the
loader can name the offending key and file.

The tyre stiffnesses are given at the nominal load ``F_z0`` and scale linearly with the
normal load (load-dependent stiffness, Sec. 3.2, "the dependence of the stiffness coefficients
with the normal load"). A file may give them per unit load instead (``k_lambda_per_N``,
``k_gamma_per_N``, ``k_phi_per_N``, :data:`PER_LOAD_KEYS`): :func:`stiffness_at_load` turns
them into the stiffnesses at ``F_z0``, by default the static rear-wheel load of
:func:`static_wheel_loads`.

Files: :func:`resolve_config_file` is the one place a name or path is resolved (a name without
a suffix or a slash is a shipped file of ``config/<kind>/``; anything else is a path, ``~``
expanded, a relative one taken from ``base`` when given). :func:`load_params` completes a
partial file from the pocket bike (:data:`COMPLETION_SET`) with one warning naming every key
taken from it, and refuses a file that lacks one of :data:`MEASURED_KEYS`.
"""

from dataclasses import dataclass, field, fields
import enum
import functools
import logging
import math
from pathlib import Path
from typing import Any, Dict, Mapping, Optional, Tuple, Union

import numpy as np

from .errors import ParameterError
from .units import deg_to_rad, G_STANDARD

__all__ = ['LagrangianParams', 'MODELS', 'load_params', 'params_from_mapping',
           'params_from_file_data',
           'config_dir', 'P', 'NumericParams', 'param_field', 'flag_field', 'read_param_file',
           'resolve_config_file', 'is_set_name', 'static_wheel_loads', 'stiffness_at_load',
           'shipped_names', 'COMPLETION_SET', 'MEASURED_KEYS', 'PER_LOAD_KEYS']

#: The plant models a parameter set drives (:func:`moto_dynamics.simulator.make_plant`).
MODELS = ('lagrangian', 'multibody')

_log = logging.getLogger(__name__)


def param_field(default: float, unit: str, symbol: str, doc: str, lo: float = -math.inf,
                hi: float = math.inf, lo_open: bool = False) -> Any:
    """
    Return a dataclass field carrying unit, paper symbol, meaning and allowed range.

    :param default: default value [unit]
    :param unit: SI unit, e.g. ``'kg m^2'``
    :param symbol: the paper's symbol (``'-'`` when it has none)
    :param doc: meaning of the parameter
    :param lo: lower bound [unit]
    :param hi: upper bound [unit]
    :param lo_open: True when ``lo`` itself is not allowed
    """
    return field(default=default, metadata={
        'unit': unit, 'symbol': symbol, 'doc': doc, 'lo': lo, 'hi': hi, 'lo_open': lo_open})


def flag_field(default: bool, doc: str) -> Any:
    """
    Return a dataclass field holding a yes/no property (``true`` or ``false`` in YAML).

    It is stored as a Python bool and packed as 1.0 or 0.0 by :meth:`NumericParams.to_array`.

    :param default: default value
    :param doc: meaning of the flag
    """
    return field(default=bool(default), metadata={
        'unit': '1', 'symbol': '-', 'doc': doc, 'lo': 0.0, 'hi': 1.0, 'lo_open': False,
        'flag': True})


_f = param_field


class NumericParams:
    """
    Mixin for frozen dataclasses of :func:`param_field` fields: validation, packing, description.

    ``__post_init__`` checks every field (a number, finite, inside its range; the error names
    the field), stores it as a float, then calls :meth:`_check` for cross-field rules. A
    :func:`flag_field` must be a bool (``true``/``false``) and stays one.
    """

    def __post_init__(self):
        """Validate every field, then the cross-field rules."""
        for f in fields(self):
            v = getattr(self, f.name)
            if f.metadata.get('flag'):
                if not isinstance(v, (bool, np.bool_)):
                    raise ParameterError(f.name, f'expected true or false, got {v!r}')
                object.__setattr__(self, f.name, bool(v))
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise ParameterError(f.name, f'expected a number, got {type(v).__name__}')
            v = float(v)
            object.__setattr__(self, f.name, v)
            md = f.metadata
            if not math.isfinite(v):
                raise ParameterError(f.name, f'must be finite, got {v}')
            if v < md['lo'] or (md['lo_open'] and v == md['lo']) or v > md['hi']:
                lo = '(' if md['lo_open'] else '['
                raise ParameterError(
                    f.name, f'{v} [{md["unit"]}] is outside {lo}{md["lo"]}, {md["hi"]}]')
        self._check()

    def _check(self) -> None:
        """Check cross-field rules (none by default)."""

    def to_array(self) -> np.ndarray:
        """Pack into a float64 vector in field order."""
        return np.array([float(getattr(self, f.name)) for f in fields(self)], dtype=np.float64)

    @classmethod
    def describe(cls) -> Dict[str, Dict[str, Any]]:
        """Return unit, symbol and meaning of every field."""
        return {f.name: dict(f.metadata) for f in fields(cls)}


@dataclass(frozen=True)
class LagrangianParams(NumericParams):
    """Frozen, validated parameters. Defaults are the Table 1 racing motorcycle."""

    # --- geometry and mass (Table 1) ---
    m: float = _f(274.2, 'kg', 'm', 'mass of rear frame with wheels', 0.0, lo_open=True)
    b: float = _f(0.81, 'm', 'b', 'horizontal distance C2 -> G', 0.0, lo_open=True)
    l: float = _f(1.37, 'm', 'l', 'wheelbase C1C2', 0.0, lo_open=True)  # noqa: E741
    l_t: float = _f(0.15, 'm', 'l_t', 'mechanical trail', 0.0)
    h: float = _f(0.62, 'm', 'h', 'height of G', 0.0, lo_open=True)
    xi: float = _f(0.45553093477052004, 'rad', 'xi', 'caster angle (26.1 deg)', 0.0, 1.2)
    r: float = _f(0.3, 'm', 'r', 'wheel radius', 0.0, lo_open=True)
    J_s: float = _f(0.6, 'kg m^2', 'J_s', 'steering assembly inertia about its axis '
                    '(not in Table 1; estimate)', 0.0, lo_open=True)
    I_x: float = _f(20.0, 'kg m^2', 'I_x', 'roll inertia of the rear frame about G '
                    '(added: the point-mass M of eq. 22 is singular upright)', 0.0, lo_open=True)
    C_d: float = _f(0.2, 'N s^2/m^2', 'C_d', 'aerodynamic drag coefficient, F = C_d v^2', 0.0)
    g: float = _f(G_STANDARD, 'm/s^2', 'g', 'gravity', 0.0, lo_open=True)
    # --- tyres (Table 1 with swapped columns, Sec. 5.1 shape) ---
    F_z0: float = _f(1600.0, 'N', 'F_z0', 'nominal load of the stiffness values',
                     0.0, lo_open=True)
    k_lambda: float = _f(41504.0, 'N', 'k_lambda', 'longitudinal slip stiffness at F_z0',
                         0.0, lo_open=True)
    k_gamma: float = _f(23968.0, 'N/rad', 'k_gamma', 'cornering stiffness at F_z0',
                        0.0, lo_open=True)
    k_phi: float = _f(1227.0, 'N/rad', 'k_phi', 'camber stiffness at F_z0', 0.0)
    lam_sm: float = _f(0.1, '1', 'lambda_sm0', 'slip ratio at peak force', 0.0, lo_open=True)
    lam_smax: float = _f(0.3, '1', 'lambda_max', 'slip ratio where the tail reaches alpha F_m',
                         0.0, lo_open=True)
    alpha_s: float = _f(0.8, '1', 'alpha_x', 'tail fraction of peak, longitudinal', 0.0, 1.0)
    lam_gm: float = _f(0.10510424, '1', 'lambda_gamma_m0', 'tan of peak slip angle (6 deg)',
                       0.0, lo_open=True)
    lam_gmax: float = _f(0.31531272, '1', 'x_max', 'side-slip ratio where the tail ends',
                         0.0, lo_open=True)
    alpha_g: float = _f(0.9, '1', 'alpha_y', 'tail fraction of peak, lateral', 0.0, 1.0)
    coupled: float = _f(1.0, '1', '-', '1: coupled model (62)-(63); 0: independent (30)-(31)',
                        0.0, 1.0)
    a_1: float = _f(-5.0 / 3.0, '1', 'a_1', 'coupling, eq. (62)')
    a_2: float = _f(-2.0, '1', 'a_2', 'coupling, eq. (63)')
    a_3: float = _f(10.0, '1', 'a_3', 'coupling, eq. (63)', 0.0)
    sigma_g: float = _f(0.2, 'm', 'sigma_gamma', 'lateral relaxation length', 0.0, lo_open=True)
    v_reg: float = _f(0.5, 'm/s', 'v_reg', 'slip regularisation speed (low-speed blend)',
                      0.0, lo_open=True)
    tau_lt: float = _f(0.05, 's', 'tau_lt', 'time constant of the load-transfer acceleration',
                       0.0, lo_open=True)
    # --- actuators ---
    steer_max: float = _f(0.6108652381980153, 'rad', 'phi_max', 'steer angle limit (35 deg)',
                          0.0, 1.5, lo_open=True)
    steer_rate_max: float = _f(3.0, 'rad/s', '-', 'steering servo rate limit', 0.0, lo_open=True)
    tau_steer: float = _f(0.02, 's', '-', 'steering servo rate time constant', 0.0, lo_open=True)
    steer_dynamic: float = _f(0.0, '1', '-', '1: full steering dynamics (16) with M_s (13) '
                              'driven by a servo torque; 0: kinematic (17)', 0.0, 1.0)
    K_servo_p: float = _f(2000.0, 'N m/rad', '-', 'servo torque per steer-angle error '
                          '(angle reference = integrated rate command)', 0.0)
    K_servo: float = _f(200.0, 'N m s/rad', '-', 'servo torque per steer-rate error',
                        0.0, lo_open=True)
    tau_s_max: float = _f(60.0, 'N m', '-', 'servo torque limit', 0.0, lo_open=True)
    tau_wheel: float = _f(0.05, 's', '-', 'wheel-speed loop time constant', 0.0, lo_open=True)
    wheel_acc_max: float = _f(200.0, 'rad/s^2', '-', 'wheel spin acceleration limit (torque '
                              'limit over wheel inertia)', 0.0, lo_open=True)
    omega_max: float = _f(250.0, 'rad/s', '-', 'wheel-speed command limit', 0.0, lo_open=True)
    # --- integration ---
    dt: float = _f(0.001, 's', '-', 'fixed integration step (RK4)', 0.0, 0.05, lo_open=True)
    roll_limit: float = _f(1.2217304763960306, 'rad', '-',
                           '|roll| beyond which the bike has fallen (70 deg)',
                           0.0, 1.5, lo_open=True)
    # --- IMU mounting point in the rear frame, from C2 (x forward, z up) ---
    imu_x: float = _f(0.5, 'm', '-', 'IMU position forward of C2')
    imu_z: float = _f(0.5, 'm', '-', 'IMU height above C2 in the rear frame')
    # --- drive layout ---
    front_passive: bool = flag_field(False, 'front wheel passive: no brake, no motor; it '
                                     'rolls freely and any front command is ignored (the '
                                     'Rutgers pocket bike: rear-wheel drive)')

    def _check(self) -> None:
        """Check the cross-field rules."""
        if self.b >= self.l:
            raise ParameterError('b', f'b = {self.b} m must be less than the wheelbase l')
        if self.lam_smax <= self.lam_sm:
            raise ParameterError('lam_smax', 'must exceed lam_sm')
        if self.lam_gmax <= self.lam_gm:
            raise ParameterError('lam_gmax', 'must exceed lam_gm')


#: Indices of the packed parameter vector, e.g. ``p[P.m]`` (an IntEnum, so numba folds them).
P = enum.IntEnum('P', [(f.name, i) for i, f in enumerate(fields(LagrangianParams))])


def config_dir() -> Path:
    """Return the installed ``config/`` directory (source tree or ament share)."""
    here = Path(__file__).resolve().parent.parent / 'config'
    if here.is_dir():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('moto_sim_node')) / 'config'
    except Exception:  # pragma: no cover - only without an ament index
        return here


def _convert(key: str, value: Any, source: str) -> Any:
    if isinstance(value, Mapping):
        if set(value) == {'deg'}:
            v = value['deg']
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParameterError(key, f'deg must be a number, got {type(v).__name__}', source)
            return deg_to_rad(float(v))
        raise ParameterError(key, f'unknown unit mapping {dict(value)}; only {{deg: x}}', source)
    return value


def params_from_mapping(data: Mapping[str, Any], source: str = '<dict>') -> LagrangianParams:
    """
    Build parameters from a mapping; unknown keys and bad values name ``source``.

    A key left out takes the field's default (the Table 1 racing bike): for building sets in
    code. A file goes through :func:`params_from_file_data` instead (completion from the pocket
    bike, the per-unit-load stiffnesses).
    """
    names = {f.name for f in fields(LagrangianParams)}
    kwargs = {}
    for key, value in data.items():
        if key.startswith('_') or key in _IGNORED:
            continue
        if key not in names:
            raise ParameterError(key, 'unknown key', source)
        kwargs[key] = _convert(key, value, source)
    try:
        return LagrangianParams(**kwargs)
    except ParameterError as exc:
        raise ParameterError(exc.key, exc.problem, source) from None


#: Top-level keys of a parameter file that are not parameters (keys starting with ``_`` neither).
_IGNORED = ('name', 'source', 'sources', 'model')


def is_set_name(name_or_path: Union[str, Path]) -> bool:
    """Return True when ``name_or_path`` names a shipped file: no suffix, no slash, no ``~``."""
    text = str(name_or_path)
    return bool(text) and not any(c in text for c in '/\\') and not text.startswith('~') \
        and not Path(text).suffix and text not in ('.', '..')


def resolve_config_file(name_or_path: Union[str, Path], kind: str = 'params',
                        base: Optional[Union[str, Path]] = None) -> Path:
    """
    Return the file of a parameter set (or scenario) name or path; the one resolver of files.

    A name without a suffix or a slash (``pocket_bike``) is the shipped file
    ``config/<kind>/<name>.yaml``; anything else is a path: ``~`` is expanded, and a relative
    path is taken from the directory ``base`` (e.g. the scenario file's directory) when given,
    else from the working directory; the path returned is absolute. The file need not exist.

    :param name_or_path: a shipped name or a path
    :param kind: the ``config/`` subdirectory of the shipped files (``params``, ``scenarios``)
    :param base: directory a relative path is relative to; None: the working directory
    """
    if is_set_name(name_or_path):
        return config_dir() / kind / f'{name_or_path}.yaml'
    path = Path(str(name_or_path)).expanduser()
    if base is not None and not path.is_absolute():
        path = Path(str(base)).expanduser() / path
    return path.absolute()


def shipped_names(kind: str = 'params') -> list:
    """Return the names of the shipped files of ``config/<kind>/``."""
    return sorted(f.stem for f in (config_dir() / kind).glob('*.yaml'))


def read_param_file(name_or_path: Union[str, Path], base: Optional[Union[str, Path]] = None
                    ) -> Tuple[Path, Mapping[str, Any]]:
    """
    Return ``(path, mapping)`` of a parameter file by name or path (:func:`resolve_config_file`).

    :param base: directory a relative path is relative to (None: the working directory)
    :raises ParameterError: the file is missing, not YAML, or not a mapping (one line naming
        the path tried)
    """
    import yaml
    path = resolve_config_file(name_or_path, 'params', base)
    if not path.is_file():
        hint = f" (no shipped set {str(name_or_path)!r}; shipped: {', '.join(shipped_names())})" \
            if is_set_name(name_or_path) else ''
        raise ParameterError('<file>', f'parameter file not found{hint}', str(path))
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError('<file>', f'cannot read: {exc}', str(path)) from None
    except yaml.YAMLError as exc:
        one_line = ' '.join(str(exc).split())
        raise ParameterError('<file>', f'not valid YAML: {one_line}', str(path)) from None
    if not isinstance(data, Mapping):
        raise ParameterError('<file>', 'top level must be a mapping', str(path))
    return path, data


# --- partial sets and per-unit-load tyre stiffnesses ---

#: The shipped set a partial file is completed from: the pocket bike, the product's bike.
COMPLETION_SET = 'pocket_bike'
#: The keys a file must give (refused without them): the bike's mass and geometry, which only
#: a measurement of the bike knows and which every other estimate scales with.
MEASURED_KEYS = ('m', 'l', 'b', 'h', 'r')
#: The stiffnesses at ``F_z0`` and the keys of the same stiffness per unit normal load
#: (``k_lambda`` [N] -> ``k_lambda_per_N`` [1]; ``k_gamma``, ``k_phi`` [N/rad] -> [1/rad]).
PER_LOAD_KEYS = {'k_lambda': 'k_lambda_per_N', 'k_gamma': 'k_gamma_per_N',
                 'k_phi': 'k_phi_per_N'}
#: Fields with one value for every bike: a file may leave them out without a warning.
_CONSTANTS = ('g',)
#: (file, keys) already warned about: one warning per file and process, however often loaded.
_WARNED: set = set()


def static_wheel_loads(m: float, b: float, l: float, g: float = G_STANDARD  # noqa: E741
                       ) -> Tuple[float, float]:
    """
    Return the static ``(front, rear)`` wheel loads [N] of the bike at rest on level ground.

    ``F_front = m g b / l`` and ``F_rear = m g (l - b) / l`` (``b``: rear contact to the centre
    of mass, horizontal; ``l``: wheelbase).

    :param m: mass [kg]
    :param b: horizontal distance from the rear contact C2 to the centre of mass G [m]
    :param l: wheelbase [m]
    :param g: gravity [m/s^2]
    """
    return m * g * b / l, m * g * (l - b) / l


def stiffness_at_load(per_load: float, F_z: float) -> float:  # noqa: N803
    """
    Return the stiffness at the normal load ``F_z`` of a stiffness given per unit load.

    The plant's stiffnesses are linear in the load (``k(F_z) = k(F_z0) F_z / F_z0``), so a
    per-unit-load value ``k / F_z`` is the same at every load: ``k(F_z) = per_load F_z``.

    :param per_load: stiffness per unit load (``k_lambda_per_N`` [1], ``k_gamma_per_N``,
        ``k_phi_per_N`` [1/rad])
    :param F_z: normal load [N]
    """
    return per_load * F_z


def _number(key: str, value: Any, source: str) -> float:
    """Return ``value`` as a finite float, or refuse it naming ``key`` and ``source``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise ParameterError(key, f'expected a finite number, got {value!r}', source)
    return float(value)


@functools.lru_cache(maxsize=None)
def _completion_values() -> Tuple[Tuple[str, Any], ...]:
    """Return the completion set's parameters (a complete set: every field given)."""
    path, data = read_param_file(COMPLETION_SET)
    return tuple(params_from_mapping(data.get('lagrangian', data), str(path)).__dict__.items())


def _complete(data: Mapping[str, Any], source: str) -> Tuple[Dict[str, Any], list, list]:
    """
    Return ``(mapping, taken, notes)``: the file's mapping completed from the pocket bike.

    Per-unit-load stiffnesses are turned into stiffnesses at ``F_z0``; a missing stiffness is
    the pocket bike's per unit load at this file's ``F_z0``. ``taken`` lists the keys taken
    from the pocket bike, ``notes`` what else was derived.
    """
    d = {k: v for k, v in data.items() if not str(k).startswith('_') and k not in _IGNORED}
    absolute = [k for k in PER_LOAD_KEYS if k in d]
    per_keys = [k for k, pk in PER_LOAD_KEYS.items() if pk in d]
    if absolute and per_keys:
        raise ParameterError(
            PER_LOAD_KEYS[per_keys[0]],
            'give the tyre stiffnesses in one form, at F_z0 (k_lambda, k_gamma, k_phi) or per '
            'unit load (k_lambda_per_N, k_gamma_per_N, k_phi_per_N), not both; this file gives '
            + ', '.join(absolute + [PER_LOAD_KEYS[k] for k in per_keys]), source)
    if absolute and 'F_z0' not in d:
        raise ParameterError(
            'F_z0', f'missing: {", ".join(absolute)} is a stiffness at the nominal load F_z0 '
            '[N]; give F_z0 too, or the stiffnesses per unit load (k_gamma_per_N, ...)', source)
    pocket = dict(_completion_values())
    taken, notes = [], []
    for f in fields(LagrangianParams):
        if f.name not in d and f.name not in PER_LOAD_KEYS and f.name != 'F_z0':
            d[f.name] = pocket[f.name]
            if f.name not in _CONSTANTS:
                taken.append(f.name)
    per = {}
    for k in PER_LOAD_KEYS:
        pk = PER_LOAD_KEYS[k]
        if pk in d:
            value = _number(pk, _convert(pk, d.pop(pk), source), source)
            if value < 0.0 or (value == 0.0 and k != 'k_phi'):
                bound = '>= 0' if k == 'k_phi' else '> 0'
                raise ParameterError(pk, f'{value} must be {bound}', source)
            per[k] = value
        elif k not in d:
            per[k] = pocket[k] / pocket['F_z0']
            taken.append(f'{k} (per unit load)')
    if 'F_z0' not in d:
        mblg = [_convert(k, d[k], source) for k in ('m', 'b', 'l', 'g')]
        load = static_wheel_loads(*mblg)[1] if _finite_positive(*mblg) else math.nan
        # a bad m, b, l or g is refused by the field checks, naming it (F_z0 is a stand-in)
        d['F_z0'] = load if load > 0.0 else pocket['F_z0']
        notes.append(f'F_z0 = the static rear load, {d["F_z0"]:.1f} N')
    fz0 = _convert('F_z0', d['F_z0'], source)
    for k, value in per.items():
        # a bad F_z0 is refused by its field check; the stiffness is a stand-in until then
        d[k] = stiffness_at_load(value, fz0) if _finite_positive(fz0) else pocket[k]
    return d, taken, notes


def _finite_positive(*values: Any) -> bool:
    """Return True when every value is a finite positive number (not a bool)."""
    return all(not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)
               and v > 0.0 for v in values)


def params_from_file_data(data: Mapping[str, Any], source: str) -> LagrangianParams:
    """
    Build the parameters of a file's mapping (its ``lagrangian:`` block if it has one).

    Bad values and unknown keys are refused naming the key and ``source``. A file without one
    of :data:`MEASURED_KEYS` is refused naming every missing one; any other key left out is
    taken from the pocket bike (:data:`COMPLETION_SET`), with one warning (logger
    ``moto_dynamics.params``) listing them all. The tyre stiffnesses may be given at ``F_z0``
    or per unit load (:data:`PER_LOAD_KEYS`), not both; per unit load without ``F_z0``, the
    stiffnesses are those at the static rear load (:func:`static_wheel_loads`).

    :param data: the file's top-level mapping
    :param source: the file, named in errors and the warning
    """
    data = data.get('lagrangian', data)
    if not isinstance(data, Mapping):
        raise ParameterError('lagrangian', 'must be a mapping of parameters', source)
    names = {f.name for f in fields(LagrangianParams)} | set(PER_LOAD_KEYS.values())
    for key in data:
        if not str(key).startswith('_') and key not in _IGNORED and key not in names:
            raise ParameterError(str(key), 'unknown key', source)
    completed, taken, notes = _complete(data, source)
    params = params_from_mapping(completed, source)
    missing = [k for k in MEASURED_KEYS if k not in data]
    if missing:
        raise ParameterError('<missing>', f'missing {", ".join(missing)}: a set must give the '
                             f'mass and geometry of its bike ({", ".join(MEASURED_KEYS)}); '
                             f'measure them (docs/your_bike.md)', source)
    if taken and (source, tuple(taken)) not in _WARNED:
        _WARNED.add((source, tuple(taken)))
        extra = f'; {"; ".join(notes)}' if notes else ''
        _log.warning('%s: incomplete parameter set: %d key(s) taken from the pocket bike '
                     '(config/params/%s.yaml): %s%s', source, len(taken), COMPLETION_SET,
                     ', '.join(taken), extra)
    return params


def load_params(name_or_path: Union[str, Path] = 'table1_racing',
                base: Optional[Union[str, Path]] = None) -> LagrangianParams:
    """
    Load a parameter set by name (``config/params/<name>.yaml``) or by path.

    See :func:`resolve_config_file` (names and paths) and :func:`params_from_file_data`
    (partial sets, per-unit-load stiffnesses).

    :param base: directory a relative path is relative to (None: the working directory)
    """
    path, data = read_param_file(name_or_path, base)
    return params_from_file_data(data, str(path))
