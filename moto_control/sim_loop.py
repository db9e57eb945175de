"""
Offline closed loop through the simulator core: any plant, the sim node's path without ROS.

:func:`run_sim_loop` runs :class:`moto_dynamics.simulator.Simulator` (the core that
``sim_node`` wraps: a Lagrangian or a multibody plant, :func:`moto_dynamics.simulator.make_plant`,
its sensors in ROS axes with their noise) against the controller core as ``controller_node``
runs it, in lockstep at the simulator's rate: each period the samples are read in the
controller's SAE axes (:func:`~moto_control.estimator.reading_from_samples`, through
:mod:`moto_dynamics.frames`), estimated, the velocity field (path following) or the time
reference (tracking) gives the reference, :func:`~moto_control.eic.eic_step` the command,
which goes back in ROS signs (``frames.command_from_sae``; a passive front wheel's command
names only ``steering`` and ``rear_wheel``) and is held over the period.

The reference (``reference`` or ``path``) is in the controller's SAE axes (for a scenario's
ENU curve: :class:`~moto_control.references.spec.SaeReference`). The log has the columns
``t, X, Y, phi, steer, v_rx, tau`` (ground truth, SAE: the multibody plant's C2; ``steer``
the estimate) and ``ref_X, ref_Y`` (the reference point, SAE), and the same
``fallen``, ``t_end`` and ``wall`` as :class:`~moto_control.offline.LoopLog`.
"""

import math
import time
from typing import Optional

from moto_dynamics import frames
from moto_dynamics.simulator import ACTUATED_NAMES, COMMAND_NAMES
import numpy as np

from .eic import eic_init, eic_step, EICConfig
from .estimator import estimator_init, estimator_update, EstimatorConfig
from .estimator import reading_from_samples
from .offline import LoopLog
from .velocity_field import VelocityFieldGains, vf_step

__all__ = ['SIM_COLS', 'run_sim_loop']

#: Columns of the log of :func:`run_sim_loop`.
SIM_COLS = ('t', 'X', 'Y', 'phi', 'steer', 'v_rx', 'tau', 'ref_X', 'ref_Y')


def run_sim_loop(sim, cfg: EICConfig, T: float, reference=None, path=None,
                 vf_gains: Optional[VelocityFieldGains] = None,
                 est_cfg: Optional[EstimatorConfig] = None) -> LoopLog:
    """
    Run the controller against a :class:`~moto_dynamics.simulator.Simulator` for ``T`` [s].

    Stops early when the plant falls.

    :param sim: the simulator at its start (plant, initial state, noise and seed set)
    :param cfg: controller configuration (its ``params`` are the controller's model)
    :param T: duration [s]
    :param reference: time-parameterised ``Trajectory`` in SAE axes (tracking mode)
    :param path: path ``Trajectory`` in tau, SAE axes (path following, with ``vf_gains``)
    :param vf_gains: velocity-field gains
    :param est_cfg: estimator configuration (default: from the simulator's noise levels)
    """
    if (reference is None) == (path is None):
        raise ValueError('give exactly one of reference (tracking) or path (path following)')
    vf = vf_gains or VelocityFieldGains()
    dt = float(sim.period)
    if est_cfg is None:
        nz = sim.sensors.noise
        est_cfg = EstimatorConfig(dt=dt, roll=max(nz.roll, 1e-4), yaw=max(nz.yaw, 1e-4),
                                  velocity=max(nz.velocity, 1e-3))
    names = ACTUATED_NAMES if sim.front_passive else COMMAND_NAMES
    n = int(round(T / dt))
    rows = []
    tau = 0.0
    est = st = None
    wall0 = time.perf_counter()
    for k in range(n):
        s = sim.sample()
        gt = s.truth_odom
        X, Y = frames.position_from_ros(gt.x, gt.y)
        z = reading_from_samples(s.imu, s.odom, s.encoders)
        if est is None:
            est = estimator_init(est_cfg, z)
        est, xb = estimator_update(est_cfg, est, z)
        if st is None:
            st = eic_init(cfg, xb)
        if path is not None:
            c, sn = math.cos(xb.psi), math.sin(xb.psi)
            Xd, Yd = c * xb.v_rx - sn * xb.v_ry, sn * xb.v_rx + c * xb.v_ry
            tau_n, ref, _ = vf_step(path, vf, tau, xb.X, xb.Y, dt, Xd, Yd)
        else:
            ref = reference.evaluate(k * dt)
        st, out = eic_step(cfg, st, xb, ref, dt)
        refp = path.evaluate(tau)[0] if path is not None else ref[0]
        rows.append((k * dt, X, Y, frames.roll_from_ros(gt.roll), xb.steer, gt.v_x, tau,
                     refp[0], refp[1]))
        u = frames.command_from_sae((out.steer_rate, out.omega_f, out.omega_r))
        if sim.front_passive:
            cmd = (u[0], u[2])
        else:
            cmd = tuple(u)
        sim.command(names, [float(c_) for c_ in cmd])
        sim.advance()
        if path is not None:
            tau = tau_n
        if sim.fallen:
            break
    wall = time.perf_counter() - wall0
    return LoopLog(SIM_COLS, np.array(rows), bool(sim.fallen), sim.t, np.zeros(0), wall)
