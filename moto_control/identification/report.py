"""
What ``identify`` writes and prints: the parameter set, its table and the validation plot.

:func:`parameter_set` turns a :class:`~moto_control.identification.fit.FitResult` into a
complete parameter-set mapping: every key of the initial set (its angles in the form it wrote
them, its ``_envelope`` block), the estimates in place of the initial values, and the
``_identification`` block: for each unknown ``{value, std, determined, why}`` and, under
``_ride``, the bags, the date, the segment counts and the held-out fit per channel.
"""

from dataclasses import fields
import datetime
import math
from typing import Any, Dict, List, Mapping, Optional, Sequence

from moto_dynamics.params import LagrangianParams

from .fit import CANDIDATES, FitResult, MEASURED

__all__ = ['parameter_set', 'table', 'validation_lines', 'plot_validation', 'WRITTEN']

#: The set's keys an estimate replaces (``L`` is written as ``I_x``).
WRITTEN = tuple(n for n in CANDIDATES if n != 'L') + ('I_x',)
_UNITS = {'L': 'm', 'h': 'm', 'I_x': 'kg m^2', 'l_t': 'm', 'k_gamma': 'N/rad', 'k_phi': 'N/rad',
          'k_lambda': 'N', 'tau_steer': 's', 'tau_wheel': 's'}
_MEANING = {'L': 'roll pendulum length (I_x + m h^2)/(m h)', 'h': 'height of G',
            'I_x': 'roll inertia about G', 'l_t': 'mechanical trail',
            'k_gamma': 'cornering stiffness at F_z0', 'k_phi': 'camber stiffness at F_z0',
            'k_lambda': 'longitudinal slip stiffness at F_z0',
            'tau_steer': 'steering servo time constant',
            'tau_wheel': 'wheel-speed loop time constant'}


def _g(v: float) -> float:
    """Return ``v`` rounded to 6 significant digits (a float YAML writes plainly)."""
    return float(f'{v:.6g}') if math.isfinite(v) else v


def parameter_set(result: FitResult, initial: Mapping[str, Any], name: str,
                  bags: Sequence[str], fixed: Mapping[str, float]) -> Dict[str, Any]:
    """
    Return the identified set as a mapping to write as YAML.

    :param result: the fit
    :param initial: the initial set's file mapping (``read_param_file``)
    :param name: the new set's name
    :param bags: the bags it came from
    :param fixed: the ``--fix`` values
    """
    est = result.estimates
    out: Dict[str, Any] = {'name': name}
    given = initial.get('sources')
    sources = dict(given) if isinstance(given, Mapping) else {}
    sources['identified'] = (
        f'identify {datetime.date.today().isoformat()} from {", ".join(bags)}, starting '
        f'from {initial.get("name", "the initial set")}; see _identification')
    out['sources'] = sources
    for f in fields(LagrangianParams):
        key = f.name
        if key in WRITTEN:
            # the fit put every undetermined value back to the initial (or fixed) one; I_x
            # is what makes the pendulum length the identified one with the h written
            out[key] = _g(float(getattr(result.params, key)))
        elif key in initial:
            out[key] = initial[key]
        else:
            v = getattr(result.params, key)
            out[key] = bool(v) if isinstance(v, bool) else _g(float(v))
    for key, value in initial.items():
        if key.startswith('_') and key != '_identification':
            out[key] = value
    block: Dict[str, Any] = {}
    for key in ('L',) + WRITTEN:
        if key not in est:
            continue
        e = est[key]
        block[key] = {'value': _g(e.value), 'std': _g(e.std), 'determined': bool(e.determined),
                      'why': e.why or ('fixed by --fix' if key in fixed else '')}
    block['_ride'] = {
        'bags': list(bags), 'date': datetime.datetime.now(datetime.timezone.utc)
        .strftime('%Y-%m-%dT%H:%M:%SZ'),
        'measured_and_kept': list(MEASURED),
        'segments_fit': int(result.segments_fit),
        'segments_held_out': int(result.segments_validation),
        'held_out_fit_percent': {k: _g(v) for k, v in result.fit_validation.items()
                                 if math.isfinite(v)},
        'held_out_fit_percent_initial': {k: _g(v) for k, v in
                                         result.fit_validation_initial.items()
                                         if math.isfinite(v)},
        'notes': list(result.notes)}
    out['_identification'] = block
    return out


def table(result: FitResult, fixed: Mapping[str, float]) -> List[str]:
    """Return the printed table: one line per unknown."""
    lines = [f'{"parameter":10s} {"initial":>11s} {"estimate":>11s} {"std":>7s}  '
             f'{"determined":10s} unit       meaning / why']
    for key in ('L',) + WRITTEN:
        e = result.estimates.get(key)
        if e is None:
            continue
        rel = f'{100.0 * e.rel_std:6.1f}%' if math.isfinite(e.rel_std) else '    inf'
        det = 'fixed' if key in fixed else ('yes' if e.determined else 'NO')
        text = _MEANING[key] if e.determined or key in fixed else e.why
        lines.append(f'{key:10s} {e.initial:11.5g} {e.value:11.5g} {rel}  {det:10s} '
                     f'{_UNITS[key]:10s} {text}')
    return lines


def validation_lines(result: FitResult) -> List[str]:
    """Return the held-out fit per channel, identified against initial."""
    if not result.fit_validation:
        return ['held-out fit: no held-out segments']
    lines = [f'held-out fit ({result.segments_validation} segments; 100 % = exact, 0 % = the '
             'mean):']
    for k, v in result.fit_validation.items():
        v0 = result.fit_validation_initial.get(k, math.nan)
        lines.append(f'  {k:11s} {v:6.1f} %   (initial set {v0:6.1f} %)')
    return lines


def plot_validation(ride, seg, y_new, y_old, path, channels=('phi', 'w_x', 'steer', 'f_y',
                                                             'v_rx', 'omega_r'),
                    max_segments: int = 12, title: Optional[str] = None) -> None:
    """
    Draw measured against predicted channels on held-out segments into ``path`` (PNG).

    :param ride: the ride
    :param seg: the held-out segments
    :param y_new: their prediction with the identified set ``(S, n, channels)``
    :param y_old: their prediction with the initial set
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    from .ride import CH
    k = min(len(seg), max_segments)
    fig, axes = plt.subplots(len(channels), 1, figsize=(11, 2.0 * len(channels)), sharex=True)
    for ax, c in zip(np.atleast_1d(axes), channels):
        i = CH[c]
        for j in range(k):
            idx = seg.start[j] + np.arange(seg.length)
            t = ride.t[idx]
            ax.plot(t, ride.y[idx, i], '.', color='0.4', ms=2,
                    label='measured' if j == 0 else None)
            ax.plot(t, y_old[j, :, i], '-', color='tab:red', lw=0.8, alpha=0.7,
                    label='initial set' if j == 0 else None)
            ax.plot(t, y_new[j, :, i], '-', color='tab:blue', lw=1.0,
                    label='identified set' if j == 0 else None)
        ax.set_ylabel(c)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].legend(loc='upper right', fontsize=8)
    np.atleast_1d(axes)[-1].set_xlabel('ride time [s] (held-out segments)')
    fig.suptitle(title or 'identify: held-out segments')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
