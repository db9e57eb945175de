"""
Nehaoua et al. (2013), Sec. 5: rider runs on the multibody plant, speed (Figs. 6-7), turns (13-14).

Usage (from the repository root)::

    .venv/bin/python tools/nehaoua_runs.py --out runs/nehaoua     # all runs, about 10 s

Prints the figures quoted in docs/multibody.md and writes ``speed_profile.png`` (Fig. 6),
``speed_torque.png`` (Fig. 7), ``braking_rider.png`` (Figs. 8-11, the brake runs with the
backstepping rider holding the roll), ``cornering.png`` (Figs. 13-14) and
``countersteer_zoom.png``.
Controllers: :mod:`moto_control.nehaoua` with its default gains.
"""

import argparse
from pathlib import Path
import sys

from moto_control import nehaoua as nh
from moto_dynamics.multibody import analysis as ma
from moto_dynamics.multibody import model as mb
import numpy as np

S = mb.S


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _at(run, t):
    return int(np.argmin(np.abs(run['t'] - t)))


def speed_profile(model, lateral, out: Path) -> None:
    """Run Figs. 6-7 (5 -> 23 m/s), print the tracking error, plot."""
    plt = _plt()
    prof = nh.SpeedProfile()
    gains = nh.SpeedGains()
    sm = nh.SpeedModel.from_params(model.params)
    r = nh.speed_profile_run(model, profile=prof, lateral=lateral)
    t, x, u, o = r['t'], r['x'], r['u'], r['out']
    err = x[:, S.v_x] - r['v_ref']
    prm = model.params
    print(f'# Figs. 6-7: speed profile {prof.v0:g} -> {prof.v1:g} m/s (quintic step '
          f'{prof.t0:g}-{prof.t1:g} s), k_x = {gains.k_x:g} N s/m, m_eq = {sm.m_eq:.2f} kg; '
          f'status {r["status"]}')
    print(f'  speed error: max |e| {np.abs(err).max() * 1e3:.2f} mm/s, rms '
          f'{np.sqrt(np.mean(err ** 2)) * 1e3:.2f} mm/s, at {t[-1]:g} s {err[-1] * 1e3:.4f} mm/s')
    acc = r['dx'][:, S.v_x]
    k = int(np.argmax(u[:, 1]))
    print(f'  peak drive torque {u[k, 1]:.1f} N m at {t[k]:.2f} s (m_eq a rho_r '
          f'{sm.m_eq * acc[k] * prm.rho_r:.1f}), peak acceleration {acc.max():.3f} m/s^2')
    print(f'  rear slip peak {x[:, S.kappa_r].max():.4f}; loads front/rear start '
          f'{o[0, mb.OUT.Fz_f]:.1f}/{o[0, mb.OUT.Fz_r]:.1f} N, at peak accel. '
          f'{o[k, mb.OUT.Fz_f]:.1f}/{o[k, mb.OUT.Fz_r]:.1f} N')
    print(f'  roll held: |phi| max {np.abs(x[:, S.phi]).max():.4f} rad from 0.01 rad, '
          f'|tau_r| max {np.abs(u[:, 0]).max():.2f} N m')
    fig, axs = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    axs[0, 0].plot(t, r['v_ref'], 'k--', label='v_x,ref')
    axs[0, 0].plot(t, x[:, S.v_x], label='v_x')
    ax2 = axs[0, 0].twinx()
    ax2.plot(t, err * 1e3, 'C3', lw=0.8)
    ax2.set_ylabel('e [mm/s]', color='C3')
    axs[0, 0].set_ylabel('speed [m/s]')
    axs[0, 0].legend(fontsize=7, loc='center right')
    axs[0, 0].set_title('(a) speed tracking', fontsize=9)
    axs[0, 1].plot(t, prm.rho_f * x[:, S.zeta_f_dot] - x[:, S.v_x], label='rho_f zeta_f_dot - v_x')
    axs[0, 1].plot(t, prm.rho_r * x[:, S.zeta_r_dot] - x[:, S.v_x], label='rho_r zeta_r_dot - v_x')
    axs[0, 1].set_ylabel('wheel surface speed - v_x [m/s]')
    axs[0, 1].legend(fontsize=7)
    axs[0, 1].set_title('(b) contact-point speeds (slip)', fontsize=9)
    for idx, lab, sc in ((S.z, 'z [mm]', 1e3), (S.lam_f, 'lam_f [mm]', 1e3),
                         (S.theta, 'theta [mrad]', 1e3), (S.mu, 'mu [mrad]', 1e3)):
        axs[1, 0].plot(t, (x[:, idx] - x[0, idx]) * sc, label=lab + ' (from trim)')
    axs[1, 0].legend(fontsize=7)
    axs[1, 0].set_title('(c) in-plane states', fontsize=9)
    axs[1, 1].plot(t, o[:, mb.OUT.Fz_f], label='F_zf')
    axs[1, 1].plot(t, o[:, mb.OUT.Fz_r], label='F_zr')
    axs[1, 1].set_ylabel('normal load [N]')
    axs[1, 1].legend(fontsize=7)
    axs[1, 1].set_title('(d) tyre loads', fontsize=9)
    for a in axs[1]:
        a.set_xlabel('t [s]')
    for a in axs.flat:
        a.grid(alpha=0.3)
    fig.suptitle('Fig. 6: Lyapunov speed control (59) on the multibody plant', fontsize=10)
    fig.tight_layout()
    fig.savefig(out / 'speed_profile.png', dpi=80)
    plt.close(fig)
    fig, axs = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    axs[0].plot(t, acc, label='v_x_dot (plant)')
    axs[0].plot(t, [prof(tt)[1] for tt in t], 'k--', label='v_x,ref_dot')
    axs[0].set_ylabel('acceleration [m/s^2]')
    axs[0].legend(fontsize=7)
    axs[1].plot(t, u[:, 1])
    axs[1].set_ylabel('tau_D [N m]')
    axs[1].set_xlabel('t [s]')
    for a in axs:
        a.grid(alpha=0.3)
    fig.suptitle('Fig. 7: longitudinal acceleration and drive torque (59)', fontsize=10)
    fig.tight_layout()
    fig.savefig(out / 'speed_torque.png', dpi=80)
    plt.close(fig)


def braking(model, lateral, out: Path) -> None:
    """Run the Sec. 5.1 brake scenarios with the backstepping rider (phi_ref = 0), plot."""
    plt = _plt()
    roll = nh.RollController(lateral)

    def rider(x):
        return roll(nh.lateral_state(x), x[S.v_x], 0.0, 0.0, 0.0)

    print('# Figs. 8-11: brake scenarios from 20 m/s (trapezoid 4-7 s, 0.2 s ramps), roll held '
          'at 0 by (63) from a 0.01 rad start lean; drive torque at trim (0)')
    fig, axs = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    for i, (name, (tf, tr)) in enumerate(ma.BRAKE_SCENARIOS.items()):
        r = ma.braking_run(model, tf, tr, roll0=0.01, stabiliser=rider)
        run = r['run']
        t, x = run['t'], run['x']
        print(f'  {name}: tau_f {tf:g}, tau_r {tr:g} N m, status {r["status"]}: decel. '
              f'{r["decel_g"]:.3f} g, v {r["v_4"]:.2f} -> {r["v_7"]:.2f} m/s (4 -> 7 s), loads '
              f'{r["Fz_f"]:.1f}/{r["Fz_r"]:.1f} N (min rear {r["Fz_r_min"]:.1f}), eq. (60) '
              f'rigid {r["rigid"][0]:.1f}/{r["rigid"][1]:.1f}; |phi| max {r["phi_max"]:.4f}, '
              f'at 9 s {abs(x[-1, S.phi]):.1e} rad; |tau_r| max '
              f'{np.abs(run["u"][:, 0]).max():.1f} N m')
        c = f'C{i}'
        axs[0, 0].plot(t, [ma.brake_profile(tt, tf) for tt in t], c, label=f'{name} front')
        axs[0, 0].plot(t, [ma.brake_profile(tt, tr) for tt in t], c, ls=':',
                       label=f'{name} rear')
        axs[0, 1].plot(t, x[:, S.v_x], c, label=name)
        axs[1, 0].plot(t, run['out'][:, mb.OUT.Fz_f], c, label=f'{name} F_zf')
        axs[1, 0].plot(t, run['out'][:, mb.OUT.Fz_r], c, ls=':', label=f'{name} F_zr')
        axs[1, 1].plot(t, x[:, S.phi], c, label=f'{name} phi')
    axs[0, 0].set_ylabel('brake torque [N m]')
    axs[0, 0].set_title('Fig. 8: brake profiles (as printed, negative brakes)', fontsize=9)
    axs[0, 1].set_ylabel('v_x [m/s]')
    axs[1, 0].set_ylabel('normal load [N]')
    axs[1, 1].set_ylabel('roll [rad]')
    for a in axs.flat:
        a.legend(fontsize=6)
        a.grid(alpha=0.3)
    for a in axs[1]:
        a.set_xlabel('t [s]')
    fig.suptitle('Figs. 8-11: braking with the backstepping rider holding the roll', fontsize=10)
    fig.tight_layout()
    fig.savefig(out / 'braking_rider.png', dpi=80)
    plt.close(fig)


def _road(run, v):
    """Return the road centre line (x, y) from the curvature, driven at ``v`` from the origin."""
    t = run['t']
    heading = np.concatenate([[0.0], np.cumsum(0.5 * (run['kappa'][1:] + run['kappa'][:-1])
                                               * v * np.diff(t))])
    dx = v * np.cos(heading)
    dy = v * np.sin(heading)
    xs = np.concatenate([[0.0], np.cumsum(0.5 * (dx[1:] + dx[:-1]) * np.diff(t))])
    ys = np.concatenate([[0.0], np.cumsum(0.5 * (dy[1:] + dy[:-1]) * np.diff(t))])
    return xs, ys


def cornering(model, lateral, out: Path, v: float = 15.0) -> None:
    """Run Figs. 13-14 (left turn at ``v``), print counter-steer and roll tracking, plot."""
    plt = _plt()
    curv = nh.CurvatureProfile()
    gains = nh.RollGains()
    r = nh.cornering_run(model, v=v, curvature=curv, lateral=lateral)
    t, x, u = r['t'], r['x'], r['u']
    tau = u[:, 0]
    phi_ref = nh.steady_turn_roll(v, curv.kappa0, model.params.g)
    print(f'# Figs. 13-14: left turn kappa {curv.kappa0:g} 1/m (R {1 / curv.kappa0:g} m) at '
          f'{v:g} m/s, in {curv.t0:g}-{curv.t1:g} s, out {curv.t2:g}-{curv.t3:g} s; '
          f'k_phi {gains.k_phi:g}, k_z {gains.k_z:g} 1/s; status {r["status"]}')
    turn_in = (t > curv.t0) & (t < curv.t0 + 0.5)
    kd = np.flatnonzero(turn_in)[np.argmin(x[turn_in, S.delta])]
    kp = np.flatnonzero(turn_in)[np.argmin(x[turn_in, S.psi_dot])]
    cross = t[(t > t[kp]) & (x[:, S.psi_dot] > 0.0)][0]
    print(f'  counter-steer: tau_r < 0 (bar right) from the turn-in; steer right to '
          f'{x[kd, S.delta] * 1e3:.3f} mrad at {t[kd]:.2f} s, yaw rate right to '
          f'{x[kp, S.psi_dot]:.4f} rad/s at {t[kp]:.2f} s; yaw turns left at {cross:.2f} s')
    st = (t > 5.0) & (t < 7.0)
    phi = x[st, S.phi].mean()
    print(f'  steady (5-7 s): phi {phi:.4f} rad against phi_ref {phi_ref:.4f} '
          f'(error {phi - phi_ref:+.4f} rad, {(phi - phi_ref) / phi_ref:+.1%}), delta '
          f'{x[st, S.delta].mean() * 1e3:+.3f} mrad, tau_r {tau[st].mean():+.3f} N m, '
          f'psi_dot {x[st, S.psi_dot].mean():+.4f} rad/s')
    kap = (x[st, S.psi_dot] / x[st, S.v_x]).mean()
    print(f'  path curvature psi_dot/v {kap:.5f} 1/m against the road {curv.kappa0:g} '
          f'({kap / curv.kappa0 - 1:+.1%}); tan(-phi) {np.tan(-phi):.4f} vs v psi_dot/g '
          f'{(x[st, S.v_x] * x[st, S.psi_dot]).mean() / model.params.g:.4f}')
    err = x[:, S.phi] - r['phi_ref']
    xr, yr = _road(r, v)
    dev = np.hypot(x[-1, S.x] - xr[-1], x[-1, S.y] - yr[-1])
    print(f'  roll error max |e| {np.abs(err).max():.4f} rad; |tau_r| max {np.abs(tau).max():.2f} '
          f'N m; |v_x - v| max {np.abs(x[:, S.v_x] - v).max() * 1e3:.1f} mm/s; end point '
          f'{dev:.2f} m from the road centre line (roll tracking alone does not follow a path)')
    fig, axs = plt.subplots(3, 2, figsize=(10, 9))
    axs[0, 0].plot(t, r['kappa'], 'k--', label='road kappa')
    axs[0, 0].plot(t, x[:, S.psi_dot] / x[:, S.v_x], label='psi_dot / v_x')
    axs[0, 0].set_ylabel('curvature [1/m]')
    axs[0, 0].legend(fontsize=7)
    axs[0, 0].set_title('Fig. 13: road curvature', fontsize=9)
    axs[0, 1].plot(t, r['phi_ref'], 'k--', label='phi_ref')
    axs[0, 1].plot(t, x[:, S.phi], label='phi')
    axs[0, 1].set_ylabel('roll [rad]')
    axs[0, 1].legend(fontsize=7)
    axs[0, 1].set_title('(a) roll tracking', fontsize=9)
    axs[1, 0].plot(yr, xr, 'k--', label='road')
    axs[1, 0].plot(x[:, S.y], x[:, S.x], label='bike')
    axs[1, 0].set_xlabel('y [m] (left)')
    axs[1, 0].set_ylabel('x [m]')
    axs[1, 0].invert_xaxis()
    axs[1, 0].set_aspect('equal', adjustable='datalim')
    axs[1, 0].legend(fontsize=7)
    axs[1, 0].set_title('(b) trajectory', fontsize=9)
    axs[1, 1].plot(t, x[:, S.delta] * 1e3, label='delta')
    axs[1, 1].set_ylabel('steer [mrad]')
    axs[1, 1].set_title('(c) steer angle (> 0 left)', fontsize=9)
    axs[2, 0].plot(t, tau)
    axs[2, 0].set_ylabel('tau_r [N m]')
    axs[2, 0].set_title('(d) rider torque (> 0 bar left)', fontsize=9)
    axs[2, 1].plot(t, x[:, S.psi_dot])
    axs[2, 1].set_ylabel('psi_dot [rad/s]')
    axs[2, 1].set_title('yaw rate (> 0 left)', fontsize=9)
    for a in (axs[0, 0], axs[0, 1], axs[1, 1], axs[2, 0], axs[2, 1]):
        a.set_xlabel('t [s]')
    for a in axs.flat:
        a.grid(alpha=0.3)
    fig.suptitle('Fig. 14: backstepping roll tracking (63) on the multibody plant', fontsize=10)
    fig.tight_layout()
    fig.savefig(out / 'cornering.png', dpi=80)
    plt.close(fig)
    z = (t >= curv.t0 - 0.1) & (t <= curv.t0 + 1.2)
    fig, axs = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
    for a, val, lab in ((axs[0], tau[z], 'tau_r [N m]'), (axs[1], x[z, S.delta] * 1e3,
                                                          'delta [mrad]'),
                        (axs[2], x[z, S.psi_dot], 'psi_dot [rad/s]'),
                        (axs[3], x[z, S.phi], 'phi [rad]')):
        a.plot(t[z], val)
        a.axhline(0.0, color='k', lw=0.6)
        a.set_ylabel(lab)
        a.grid(alpha=0.3)
    axs[3].plot(t[z], r['phi_ref'][z], 'k--', lw=0.8)
    axs[3].set_xlabel('t [s]')
    fig.suptitle('Counter-steer at the turn-in (left turn): bar and steer go right first',
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out / 'countersteer_zoom.png', dpi=80)
    plt.close(fig)


def main(argv=None) -> int:
    """Parse arguments and run."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--out', type=Path, default=Path('runs/nehaoua'))
    ap.add_argument('--speed', action='store_true', help='speed-profile run only')
    ap.add_argument('--braking', action='store_true', help='braking runs only')
    ap.add_argument('--cornering', action='store_true', help='cornering run only')
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    model = ma.MultibodyModel.load()
    lateral = nh.LateralModel.from_plant(model)
    b3 = lateral.at(15.0)[1][2]
    print(f'# model (61): plant linearised about trim at {lateral.speeds[0]:g}-'
          f'{lateral.speeds[-1]:g} m/s, tyre lags residualised; B_3 = {b3:.5f} rad/s^2/(N m)')
    every = not (args.speed or args.braking or args.cornering)
    if every or args.speed:
        speed_profile(model, lateral, args.out)
    if every or args.braking:
        braking(model, lateral, args.out)
    if every or args.cornering:
        cornering(model, lateral, args.out)
    print(f'# figures in {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
