"""
Multibody motorcycle parameters (Nehaoua et al. 2013, Tables 1-3; Table 4 and tyres from [20]).

All values are SI and ISO (x forward, y left, z up). Angles are radians; a YAML file may write
an angle as ``{deg: x}``. Geometry is the paper's Table 1: body points relative to the swing-arm
pivot P (``G_r``, ``G_s``, ``R_r``, ``S_l``, ``S_u``) or to the steering-head point B (``G_f``,
``G_l``, ``R_f``) in the body's own frame at zero travel. Inertias are about each body's centre
of mass in its own frame (``R_phi,theta`` for G_r, ``R_phi,theta,eps,delta`` for the front
bodies, ``R_phi,mu`` for the swing arm).

The rear suspension stiffness, damping and preload are given as wheel-referred values (see
docs/multibody.md: with Table 1's shock points, 58.6 kN/m along the shock would sag about 1 rad)
and converted to the shock through the motion ratio at zero travel.
"""

from dataclasses import dataclass, fields
import enum
import math
from pathlib import Path
from typing import Any, Dict, Mapping, Tuple, Union

import numpy as np

from .magic_formula import MF_NAMES
from ..errors import ParameterError
from ..params import NumericParams, param_field, read_param_file
from ..units import deg_to_rad, G_STANDARD

__all__ = ['MultibodyParams', 'MFMCTyre', 'MB', 'load_multibody_params',
           'multibody_params_from_mapping']


_f = param_field


_POS = {'lo': 0.0, 'lo_open': True}
_NONNEG = {'lo': 0.0}


@dataclass(frozen=True)
class MFMCTyre:
    """Frozen MF-MC coefficient set of one tyre (names :data:`MF_NAMES`)."""

    coeffs: Tuple[float, ...]

    def __post_init__(self):
        """Validate count, finiteness and the divisors of the formula."""
        if len(self.coeffs) != len(MF_NAMES):
            raise ParameterError('coeffs', f'expected {len(MF_NAMES)} values')
        vals = tuple(float(v) for v in self.coeffs)
        for name, v in zip(MF_NAMES, vals):
            if not math.isfinite(v):
                raise ParameterError(name, f'must be finite, got {v}')
        object.__setattr__(self, 'coeffs', vals)
        d = self.as_dict()
        for name in ('Fz0', 'pDx1', 'pDy1', 'Cx', 'Cy', 'Cga', 'pKy3'):
            if d[name] <= 0.0:
                raise ParameterError(name, f'must be positive, got {d[name]}')
        if d['R0'] < 0.0:
            raise ParameterError('R0', 'crown radius must be >= 0')

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], key: str, source: str) -> 'MFMCTyre':
        """Build from a mapping with exactly the keys :data:`MF_NAMES`."""
        if not isinstance(data, Mapping):
            raise ParameterError(key, 'must be a mapping of MF-MC coefficients', source)
        extra = [k for k in data if k not in MF_NAMES and not str(k).startswith('_')]
        if extra:
            raise ParameterError(f'{key}.{extra[0]}', 'unknown MF-MC coefficient', source)
        missing = [n for n in MF_NAMES if n not in data]
        if missing:
            raise ParameterError(f'{key}.{missing[0]}', 'missing MF-MC coefficient', source)
        for n in MF_NAMES:
            v = data[n]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParameterError(f'{key}.{n}', f'expected a number, got {type(v).__name__}',
                                     source)
        try:
            return cls(tuple(float(data[n]) for n in MF_NAMES))
        except ParameterError as exc:
            raise ParameterError(f'{key}.{exc.key}', exc.problem, source) from None

    def as_dict(self) -> Dict[str, float]:
        """Return ``{name: value}``."""
        return dict(zip(MF_NAMES, self.coeffs))

    def to_array(self) -> np.ndarray:
        """Pack into a float64 vector (index with :data:`~.magic_formula.MF`)."""
        return np.array(self.coeffs, dtype=np.float64)


@dataclass(frozen=True)
class MultibodyParams(NumericParams):
    """Frozen, validated scalar parameters. Defaults are the paper's motorcycle."""

    # --- geometry, Table 1 [m], ISO ---
    x_Gr: float = _f(0.1289, 'm', 'x_Gr', 'rear body CoM from P, x')
    z_Gr: float = _f(0.1116, 'm', 'z_Gr', 'rear body CoM from P, z')
    x_Gf: float = _f(0.0452, 'm', 'x_Gf', 'upper front body CoM from B, x')
    z_Gf: float = _f(0.1237, 'm', 'z_Gf', 'upper front body CoM from B, z')
    x_Gl: float = _f(0.0679, 'm', 'x_Gl', 'lower front body CoM from B, x')
    z_Gl: float = _f(-0.263, 'm', 'z_Gl', 'lower front body CoM from B, z')
    x_Gs: float = _f(-0.353, 'm', 'x_Gs', 'swing arm CoM from P, x')
    z_Gs: float = _f(-0.0495, 'm', 'z_Gs', 'swing arm CoM from P, z')
    x_Rr: float = _f(-0.549, 'm', 'x_Rr', 'rear wheel centre from P, x')
    z_Rr: float = _f(-0.0638, 'm', 'z_Rr', 'rear wheel centre from P, z')
    x_Rf: float = _f(0.0474, 'm', 'x_Rf', 'front wheel centre from B, x')
    z_Rf: float = _f(-0.3655, 'm', 'z_Rf', 'front wheel centre from B, z')
    x_Sl: float = _f(-0.1047, 'm', 'x_Sl', 'rear shock lower mount from P (swing arm), x')
    z_Sl: float = _f(-0.1826, 'm', 'z_Sl', 'rear shock lower mount from P (swing arm), z')
    x_Su: float = _f(-0.062, 'm', 'x_Su', 'rear shock upper mount from P (rear body), x')
    z_Su: float = _f(0.128, 'm', 'z_Su', 'rear shock upper mount from P (rear body), z')
    h_p: float = _f(0.3608, 'm', 'h_p', 'height of P at z = 0 (Table 1 "h_n")', **_POS)
    l_PB: float = _f(0.6831, 'm', 'l_PB', 'P to steering-head point B (Table 1 "l_PR")',
                     **_POS)
    rho_f: float = _f(0.324, 'm', 'rho_f', 'front wheel radius', **_POS)
    rho_r: float = _f(0.297, 'm', 'rho_r', 'rear wheel radius', **_POS)
    eps: float = _f(-0.4189, 'rad', 'epsilon', 'castor rotation about j_phi (ISO: negative)',
                    -1.2, 1.2)
    # --- masses, Table 2 [kg] ---
    m_Gr: float = _f(165.13, 'kg', 'm_Gr', 'rear body with rider', **_POS)
    m_Gf: float = _f(9.99, 'kg', 'm_Gf', 'upper front body', **_NONNEG)
    m_Gl: float = _f(7.25, 'kg', 'm_Gl', 'lower front body', **_NONNEG)
    m_Gs: float = _f(8.0, 'kg', 'm_Gs', 'swing arm', **_NONNEG)
    m_Rr: float = _f(14.7, 'kg', 'm_Rr', 'rear wheel', **_POS)
    m_Rf: float = _f(11.9, 'kg', 'm_Rf', 'front wheel', **_POS)
    # --- inertias, Table 3 [kg m^2] (read as config/params/nehaoua_2013.yaml says) ---
    I_Gr_xx: float = _f(11.085, 'kg m^2', 'I_Gr,xx', 'rear body', **_NONNEG)
    I_Gr_yy: float = _f(22.013, 'kg m^2', 'I_Gr,yy', 'rear body', **_NONNEG)
    I_Gr_zz: float = _f(14.982, 'kg m^2', 'I_Gr,zz', 'rear body', **_NONNEG)
    I_Gr_xz: float = _f(3.691, 'kg m^2', 'I_Gr,xz', 'rear body product of inertia (ISO)')
    I_Gf_xx: float = _f(1.341, 'kg m^2', 'I_Gf,xx', 'upper front body', **_NONNEG)
    I_Gf_yy: float = _f(1.584, 'kg m^2', 'I_Gf,yy', 'upper front body', **_NONNEG)
    I_Gf_zz: float = _f(0.4125, 'kg m^2', 'I_Gf,zz', 'upper front body about the steer axis',
                        **_NONNEG)
    I_Gs_xx: float = _f(0.02, 'kg m^2', 'I_Gs,xx', 'swing arm', **_NONNEG)
    I_Gs_yy: float = _f(0.259, 'kg m^2', 'I_Gs,yy', 'swing arm', **_NONNEG)
    I_Gs_zz: float = _f(0.259, 'kg m^2', 'I_Gs,zz', 'swing arm', **_NONNEG)
    I_Rr_xx: float = _f(0.383, 'kg m^2', 'I_Rr,xx', 'rear wheel diametral', **_NONNEG)
    I_Rr_yy: float = _f(0.638, 'kg m^2', 'I_Rr,yy', 'rear wheel polar', **_POS)
    I_Rf_xx: float = _f(0.27, 'kg m^2', 'I_Rf,xx', 'front wheel diametral', **_NONNEG)
    I_Rf_yy: float = _f(0.484, 'kg m^2', 'I_Rf,yy', 'front wheel polar', **_POS)
    # --- handlebar and suspensions (Table 4, missing: from [20], Sharp et al. 2004) ---
    C_delta: float = _f(6.944, 'N m s/rad', 'C_delta', 'steering damper', **_NONNEG)
    k_f: float = _f(17000.0, 'N/m', 'k_f', 'front fork spring along the steer axis', **_NONNEG)
    F0_f: float = _f(906.3, 'N', 'F0_f', 'front spring force at lambda_f = 0 (preload)')
    c_f: float = _f(1000.0, 'N s/m', 'c_f', 'front fork damping (estimate)', **_NONNEG)
    k_r: float = _f(58570.0, 'N/m', 'k_r', 'rear suspension rate, wheel-referred', **_NONNEG)
    F0_r: float = _f(1946.22, 'N', 'F0_r', 'rear preload, wheel-referred')
    c_r: float = _f(4000.0, 'N s/m', 'c_r', 'rear damping, wheel-referred (estimate)',
                    **_NONNEG)
    # --- tyre vertical and transient properties ---
    k_zf: float = _f(130000.0, 'N/m', 'k_zf', 'front tyre radial stiffness', **_POS)
    k_zr: float = _f(140000.0, 'N/m', 'k_zr', 'rear tyre radial stiffness', **_POS)
    c_zf: float = _f(800.0, 'N s/m', 'c_zf', 'front tyre radial damping', **_NONNEG)
    c_zr: float = _f(800.0, 'N s/m', 'c_zr', 'rear tyre radial damping', **_NONNEG)
    sigma_xf: float = _f(0.1, 'm', 'sigma_xf', 'front longitudinal relaxation length', **_POS)
    sigma_xr: float = _f(0.1, 'm', 'sigma_xr', 'rear longitudinal relaxation length', **_POS)
    sigma_yf: float = _f(0.2, 'm', 'sigma_yf', 'front lateral relaxation length', **_POS)
    sigma_yr: float = _f(0.2, 'm', 'sigma_yr', 'rear lateral relaxation length', **_POS)
    v_low: float = _f(0.5, 'm/s', 'v_low', 'speed floor of the slip denominators', **_POS)
    friction: float = _f(1.0, '1', '-', '1: Magic Formula forces on; 0: frictionless ground',
                         0.0, 1.0)
    # --- brakes, gravity, integration ---
    omega_brake: float = _f(1.0, 'rad/s', 'omega_b', 'relative spin at which the brake '
                            'torque reaches its full value (tanh)', **_POS)
    g: float = _f(G_STANDARD, 'm/s^2', 'g', 'gravity', **_NONNEG)
    dt: float = _f(0.001, 's', '-', 'fixed integration step (RK4)', 0.0, 0.01, lo_open=True)
    roll_limit: float = _f(1.2217304763960306, 'rad', '-', '|roll| beyond which the bike has '
                           'fallen (70 deg)', 0.0, 1.5, lo_open=True)

    def _check(self) -> None:
        """Check that the rear body's inertia is positive definite."""
        if self.I_Gr_xz ** 2 >= self.I_Gr_xx * self.I_Gr_zz:
            raise ParameterError('I_Gr_xz', 'rear body inertia is not positive definite')


#: Indices of the packed parameter vector, e.g. ``p[MB.m_Gr]``.
MB = enum.IntEnum('MB', [(f.name, i) for i, f in enumerate(fields(MultibodyParams))])


def _convert(key: str, value: Any, source: str) -> Any:
    if isinstance(value, Mapping):
        if set(value) == {'deg'}:
            v = value['deg']
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParameterError(key, f'deg must be a number, got {type(v).__name__}', source)
            return deg_to_rad(float(v))
        raise ParameterError(key, f'unknown unit mapping {dict(value)}; only {{deg: x}}', source)
    return value


def multibody_params_from_mapping(data: Mapping[str, Any], source: str = '<dict>'
                                  ) -> Tuple[MultibodyParams, MFMCTyre, MFMCTyre]:
    """Build ``(params, front_tyre, rear_tyre)``; bad keys and values name ``source``."""
    names = {f.name for f in fields(MultibodyParams)}
    kwargs = {}
    for key in ('front_tyre', 'rear_tyre'):
        if key not in data:
            raise ParameterError(key, 'missing tyre coefficient block', source)
    for key, value in data.items():
        if key.startswith('_') or key in ('name', 'source', 'sources', 'model', 'front_tyre',
                                          'rear_tyre'):
            continue
        if key not in names:
            raise ParameterError(key, 'unknown key', source)
        kwargs[key] = _convert(key, value, source)
    try:
        params = MultibodyParams(**kwargs)
    except ParameterError as exc:
        raise ParameterError(exc.key, exc.problem, source) from None
    front = MFMCTyre.from_mapping(data['front_tyre'], 'front_tyre', source)
    rear = MFMCTyre.from_mapping(data['rear_tyre'], 'rear_tyre', source)
    return params, front, rear


def load_multibody_params(name_or_path: Union[str, Path] = 'nehaoua_2013'
                          ) -> Tuple[MultibodyParams, MFMCTyre, MFMCTyre]:
    """Load ``(params, front_tyre, rear_tyre)`` by name (``config/params/<name>.yaml``)."""
    path, data = read_param_file(name_or_path)
    return multibody_params_from_mapping(data.get('multibody', data), str(path))
