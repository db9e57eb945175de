"""
Linear stability of the sampled closed loop (plant + EIC), upright on a straight line.

The loop's one-period map ``z_k -> z_{k+1}`` (the Lagrangian plant's state, the EIC's states;
the controller reads the true state, period 10 ms, the command held over the period) is
differentiated by central differences around straight running at ``v`` (after 2 s of
settling), in a frame moving with the reference, and the eigenvalue of largest modulus is
printed, with its s-plane equivalent ``log(z) / dt``. Eigenvalues within 2e-4 of 1 (the
neutral position and heading along the line) are left out. Modulus above 1: the loop is
unstable there (docs/errata.md, "Low speed, the cause found and fixed").

Caveat: the map has kinks (clamps, e.g. the front wheel's free-rolling bound, which the
straight-line equilibrium sits on for a driven front); an eigenvalue found across a kink is
not a property of the smooth loop.

Run: ``python tools/loop_stability.py BIKE [--set FIELD=VALUE ...] [--speeds 1.5 2 3]``
(speeds in units of the bike's v*; ``--set`` overrides EICConfig fields of the bike preset).
"""

import argparse
import math
import sys

from moto_control.eic import eic_init, EICConfig, EICState, v_star
from moto_control.eic.compiled import eic_step_jit
from moto_control.offline import true_bike_state
from moto_dynamics.errors import ParameterError
from moto_dynamics.lagrangian.model import initial_state, LagrangianPlant, S
from moto_dynamics.params import load_params
import numpy as np

DT = 0.01
_NX = len(S)


def _ref(v):
    return np.array([[0.0, 0.0], [v, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])


def _map(params, cfg, z, v):
    """Return the state one period on, X measured from the reference point."""
    x = z[:_NX].copy()
    st = EICState(*z[_NX:_NX + 3], 0.0, *z[_NX + 3:])
    plant = LagrangianPlant(params, x)
    st2, out = eic_step_jit(cfg, st, true_bike_state(x), _ref(v), DT)
    om_f = out.omega_f if math.isfinite(out.omega_f) else params.omega_max
    plant.step((out.steer_rate, om_f, out.omega_r), DT)
    xn = plant.x.copy()
    xn[S.X] -= v * DT
    return np.concatenate([xn, [st2.A_X, st2.A_Y, st2.phi_e, st2.omega_sigma, st2.sr_f1,
                                st2.sr_f2]])


def dominant_mode(params, cfg, v):
    """Return ``(|z|, s)`` of the dominant non-neutral eigenvalue at speed ``v`` [m/s]."""
    x0 = initial_state(params, v0=v)
    st = eic_init(cfg, true_bike_state(x0))
    z = np.concatenate([x0, [st.A_X, st.A_Y, st.phi_e, st.omega_sigma, st.sr_f1, st.sr_f2]])
    for _ in range(200):
        z = _map(params, cfg, z, v)
        z[S.Y] = 0.0
    J = np.empty((len(z), len(z)))
    for i in range(len(z)):
        h = 1e-6 * max(1.0, abs(z[i]))
        zp, zm = z.copy(), z.copy()
        zp[i] += h
        zm[i] -= h
        J[:, i] = (_map(params, cfg, zp, v) - _map(params, cfg, zm, v)) / (2.0 * h)
    ev = np.linalg.eigvals(J)
    ev = ev[np.abs(ev - 1.0) > 2e-4]
    e = ev[np.argmax(np.abs(ev))]
    return float(abs(e)), complex(np.log(e) / DT)


def main(argv=None):
    """Print the dominant mode per speed."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0].strip())
    ap.add_argument('bike')
    ap.add_argument('--set', nargs='*', default=[], metavar='FIELD=VALUE')
    ap.add_argument('--speeds', nargs='*', type=float, default=[1.5, 2.0, 3.0, 4.0, 6.0])
    a = ap.parse_args(argv)
    try:
        params = load_params(a.bike)
    except ParameterError as exc:
        print(f'loop_stability: error: {exc}', file=sys.stderr)
        return 2
    over = {k: float(v) for k, v in (s.split('=', 1) for s in a.set)}
    cfg = EICConfig.preset('bike', params=params, **over)
    vs = v_star(params.to_array().tolist())
    for f in a.speeds:
        r, s = dominant_mode(params, cfg, f * vs)
        print(f'{a.bike} {over or ""} {f:.2f} v* ({f * vs:.2f} m/s): |z| {r:.4f}, '
              f's {s.real:+.2f} {abs(s.imag):.1f}j /s', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
