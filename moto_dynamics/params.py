"""
Parameters of the Lagrangian riderless-motorcycle plant (seed 002, Table 1, Sec. 3, 5.1).

All values are SI. Angles are radians; a YAML file may write an angle as ``{deg: 26.1}``.
Each field's metadata carries its unit, the paper's symbol and a lower/upper bound, so the
loader can name the offending key and file.

The tyre stiffnesses are given at the nominal load ``F_z0`` and scale linearly with the
normal load (load-dependent stiffness, Sec. 3.2, "the dependence of the stiffness coefficients
with the normal load").
"""

from dataclasses import dataclass, field, fields
import enum
import math
from pathlib import Path
from typing import Any, Dict, Mapping, Tuple, Union

import numpy as np

from .errors import ParameterError
from .units import deg_to_rad, G_STANDARD

__all__ = ['LagrangianParams', 'load_params', 'params_from_mapping', 'config_dir', 'P',
           'NumericParams', 'param_field', 'flag_field', 'read_param_file']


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
    # --- drive layout (issue 8) ---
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
    """Build parameters from a mapping; unknown keys and bad values name ``source``."""
    names = {f.name for f in fields(LagrangianParams)}
    kwargs = {}
    for key, value in data.items():
        if key.startswith('_') or key in ('name', 'source', 'sources', 'model'):
            continue
        if key not in names:
            raise ParameterError(key, 'unknown key', source)
        kwargs[key] = _convert(key, value, source)
    try:
        return LagrangianParams(**kwargs)
    except ParameterError as exc:
        raise ParameterError(exc.key, exc.problem, source) from None


def read_param_file(name_or_path: Union[str, Path]) -> Tuple[Path, Mapping[str, Any]]:
    """
    Return ``(path, mapping)`` of a parameter file by name (``config/params/<name>.yaml``) or path.

    :raises ParameterError: the file is missing, not YAML, or not a mapping (names the file)
    """
    import yaml
    path = Path(name_or_path)
    if not path.suffix:
        path = config_dir() / 'params' / f'{name_or_path}.yaml'
    if not path.is_file():
        raise ParameterError('<file>', 'parameter file not found', str(path))
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ParameterError('<file>', f'not valid YAML: {exc}', str(path)) from None
    if not isinstance(data, Mapping):
        raise ParameterError('<file>', 'top level must be a mapping', str(path))
    return path, data


def load_params(name_or_path: Union[str, Path] = 'table1_racing') -> LagrangianParams:
    """Load a parameter set by name (``config/params/<name>.yaml``) or by path."""
    path, data = read_param_file(name_or_path)
    return params_from_mapping(data.get('lagrangian', data), str(path))
