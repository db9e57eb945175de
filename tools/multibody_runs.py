"""
Nehaoua et al. (2013), Sec. 5 experiments on the multibody plant: braking, counter-steer, Fig. 12.

Usage (from the repository root)::

    .venv/bin/python tools/multibody_runs.py --out runs/multibody            # all, about 15 s
    .venv/bin/python tools/multibody_runs.py --stability --out docs/         # docs figure only

Prints the figures quoted in docs/multibody.md and docs/stability.md and writes PNGs:
``braking_<scenario>.png``, ``countersteer.png``, ``stability_multibody.png``.
"""

import argparse
from pathlib import Path
import sys

from moto_dynamics.multibody import analysis as ma
from moto_dynamics.multibody import model as mb
from moto_dynamics.stability import linear as ls
import numpy as np

S = mb.S


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def braking(model, out: Path) -> None:
    """Run the three Sec. 5.1 scenarios, print the loads against eq. (60), plot."""
    plt = _plt()
    stab = ma.RollStabiliser()
    print('# Sec. 5.1 braking from 20 m/s, brake trapezoid 4-7 s (0.2 s ramps); '
          f'roll stabiliser tau_r = -{stab.k_p} phi - {stab.k_d} phi_dot, start lean 0.01 rad')
    for name, (tf, tr) in ma.BRAKE_SCENARIOS.items():
        r = ma.braking_run(model, tf, tr, roll0=0.01, stabiliser=stab)
        sf, sr = r['static']
        print(f'{name}: tau_f {tf:g} N m, tau_r {tr:g} N m, status {r["status"]}')
        print(f'  deceleration {r["decel"]:.3f} m/s^2 = {r["decel_g"]:.3f} g (5-6.8 s), '
              f'v(4 s) {r["v_4"]:.2f} -> v(7 s) {r["v_7"]:.2f} m/s, F_B {r["F_B"]:.1f} N')
        print(f'  slips kappa_f {r["front_slip"]:+.4f}, kappa_r {r["rear_slip"]:+.4f}; '
              f'|phi| max {r["phi_max"]:.4f} rad')
        print(f'  loads [N]   static {sf:.1f} / {sr:.1f}; simulated {r["Fz_f"]:.1f} / '
              f'{r["Fz_r"]:.1f}; min rear {r["Fz_r_min"]:.1f}')
        print(f'  eq. (60)    rigid {r["rigid"][0]:.1f} / {r["rigid"][1]:.1f}; deflected '
              f'geometry {r["deflected"][0]:.1f} / {r["deflected"][1]:.1f}; + wheel spin '
              f'inertia {r["spin"]:+.1f}')
        rigid = r['rigid'][0] - sf
        print(f'  transfer    simulated {r["Fz_f"] - sf:.1f} N, rigid (60) {rigid:.1f} N '
              f'({(r["Fz_f"] - sf) / rigid - 1.0:+.1%})')
        print(f'  in-plane    dz {r["dz"] * 1e3:+.1f} mm, dtheta {r["dtheta"] * 1e3:+.1f} mrad, '
              f'dmu {r["dmu"] * 1e3:+.1f} mrad, dlam_f {r["dlam_f"] * 1e3:+.1f} mm')
        run = r['run']
        t = run['t']
        fig, axs = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
        axs[0, 0].plot(t, run['x'][:, S.v_x])
        axs[0, 0].set_ylabel('v_x [m/s]')
        axs[0, 1].plot(t, -run['dx'][:, S.v_x] / model.params.g)
        axs[0, 1].set_ylabel('deceleration [g]')
        axs[1, 0].plot(t, run['out'][:, mb.OUT.Fz_f], label='F_zf')
        axs[1, 0].plot(t, run['out'][:, mb.OUT.Fz_r], label='F_zr')
        axs[1, 0].axhline(r['rigid'][0], color='C0', ls=':', lw=0.8, label='eq. (60) rigid')
        axs[1, 0].axhline(r['rigid'][1], color='C1', ls=':', lw=0.8)
        axs[1, 0].set_ylabel('normal load [N]')
        axs[1, 0].legend(fontsize=7)
        for k, lab in ((S.z, 'z [m]'), (S.theta, 'theta [rad]'), (S.mu, 'mu [rad]'),
                       (S.lam_f, 'lam_f [m]')):
            axs[1, 1].plot(t, run['x'][:, k], label=lab)
        axs[1, 1].legend(fontsize=7)
        for a in axs[1]:
            a.set_xlabel('t [s]')
        for a in axs.flat:
            a.grid(alpha=0.3)
        fig.suptitle(f'braking {name}: tau_f {tf:g}, tau_r {tr:g} N m', fontsize=10)
        fig.tight_layout()
        fig.savefig(out / f'braking_{name}.png', dpi=80)
        plt.close(fig)


def countersteer(model, out: Path, v: float = 15.0, tau: float = 2.0) -> None:
    """Run the steer-torque step, print the signs, plot."""
    plt = _plt()
    r = ma.countersteer_run(model, v, tau)
    print(f'# counter-steer: tau_r step {tau:+g} N m at 0.5 s, {v:g} m/s, no rider control')
    print(f'  steer 0.1 s after the step {r["delta_first"]:+.5f} rad (with the torque)')
    print(f'  after 6 s: phi {r["phi_end"]:+.4f} rad (lean right > 0), delta '
          f'{r["delta_end"]:+.5f} rad (steer left > 0), psi_dot {r["psi_dot_end"]:+.4f} rad/s')
    print(f'  steady turn: tan(phi) {r["tan_phi"]:+.4f}, v psi_dot / g '
          f'{r["v_psi_dot_g"]:+.4f}')
    run = r['run']
    fig, ax = plt.subplots(figsize=(7, 4))
    for k, lab in ((S.phi, 'phi [rad]'), (S.delta, 'delta [rad]'), (S.psi_dot, 'psi_dot [rad/s]')):
        ax.plot(run['t'], run['x'][:, k], label=lab)
    ax.plot(run['t'], run['u'][:, 0] / 100.0, 'k:', label='tau_r / 100 [N m]')
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_xlabel('t [s]')
    ax.set_title(f'counter-steer: tau_r {tau:+g} N m at {v:g} m/s (ISO: y left, z up)',
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out / 'countersteer.png', dpi=80)
    plt.close(fig)


def stability(model, out: Path, v_max: float = 30.0) -> None:
    """Sweep the lateral eigenvalues (Fig. 12), print the crossings, plot."""
    speeds = np.linspace(0.0, v_max, int(round(v_max / 0.1)) + 1)
    sweep, changes, labels = ma.fig12(model, speeds)
    print(ls._describe(sweep, changes))
    for c in changes:
        name = labels.get(c.branch, 'unnamed')
        print(f'  -> {name}: {"unstable" if c.direction > 0 else "stable"} above '
              f'{c.speed:.4f} m/s ({c.frequency / (2 * np.pi):.2f} Hz)')
    for k in [int(np.argmin(np.abs(speeds - s))) for s in (5.0, 10.0, 20.0, 30.0)
              if s <= v_max]:
        txt = ', '.join(f'{name} {sweep.eigenvalues[k, j].real:+.3f}'
                        f'{abs(sweep.eigenvalues[k, j].imag):+.2f}j'
                        for j, name in labels.items()
                        if sweep.eigenvalues[k, j].imag >= 0)
        print(f'  v = {speeds[k]:g} m/s: {txt}')
    shown = {j: lab for j, lab in labels.items() if sweep.eigenvalues[-1, j].imag >= 0}
    ls.plot_sweep(sweep, out / 'stability_multibody.png', changes=changes, ylim=(-25.0, 10.0),
                  imag='separate', labels=shown,
                  title='Multibody plant (Nehaoua et al. 2013): lateral eigenvalues vs speed '
                        '(Fig. 12)')


def main(argv=None) -> int:
    """Parse arguments and run the chosen experiments (all by default)."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--out', default='runs/multibody', help='directory for the PNGs')
    ap.add_argument('--braking', action='store_true')
    ap.add_argument('--countersteer', action='store_true')
    ap.add_argument('--stability', action='store_true')
    ap.add_argument('--v-max', type=float, default=30.0, help='top speed of the sweep [m/s]')
    args = ap.parse_args(argv)
    every = not (args.braking or args.countersteer or args.stability)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model = ma.MultibodyModel.load()
    if every or args.braking:
        braking(model, out)
    if every or args.countersteer:
        countersteer(model, out)
    if every or args.stability:
        stability(model, out, args.v_max)
    return 0


if __name__ == '__main__':
    sys.exit(main())
