"""
The multibody plant behind the simulator's plant interface (no ROS).

:class:`MultibodySimPlant` is what :class:`moto_dynamics.simulator.Simulator` runs when
``sim_node`` has ``model:=multibody``. It wraps
:class:`moto_dynamics.multibody.model.MultibodyPlant`
(11 DoF, Nehaoua et al. 2013; ISO axes) with

- the inner loops of :mod:`moto_dynamics.multibody.actuators` between ``/moto/command`` and the
  plant's torques, run once per plant step (1 kHz, zero-order hold);
- the sensor quantities of the contract (``docs/interface.md``) in ROS axes, converted
  through :mod:`moto_dynamics.frames` (ISO and REP 103 axes coincide; the functions are the
  identity, see there);
- its own ground-truth state (:data:`GROUND_TRUTH_NAMES`), with suspension travels, normal
  loads and wheel lift.

Sensor definitions on the multibody bike:

- ``base_footprint``: origin at the rear contact point C2 (the rear tyre's geometric contact
  point, eqs. 50-52), yaw ``psi`` of the rear body (the plant's vehicle frame R_v).
  ``/odom`` twist: the velocity of C2 in those axes (``v_rx``, ``v_ry``) and ``psi_dot``.
- ``imu_link`` (and ``base_link``): fixed to the rear body (with the rider), mounted level at
  the static sag: its axes are the rear body's turned by ``-theta_0`` about ``j_phi``, where
  ``theta_0`` = 0.011 rad is the rear body's pitch at rest, so a bike upright at rest reads
  ``(0, 0, +g)`` and a pure-yaw orientation. The IMU point is ``imu_x``, ``imu_z`` from the
  swing-arm pivot P in the rear body frame; the defaults put it 0.5 m ahead of C2 and 0.5 m
  above the ground at rest, as the Lagrangian parameter sets do.
  Orientation: ``Rz(psi) Rx(phi) Ry(theta - theta_0)``, published as a quaternion (its ZYX
  roll differs from ``phi`` by second-order terms in the pitch). Angular velocity: the rear
  body's, in ``imu_link``. Specific force ``R^T (a_Q - g)`` at the IMU point ``Q``, with the
  acceleration of ``Q`` from the plant's accelerations and the residual terms of eq. (8)
  (the same central difference of the Jacobians as :func:`moto_dynamics.multibody.model.evaluate`).
- ``/joint_states``: steer ``delta`` and its rate; wheel spins relative to their carriers (the
  encoders): front ``zeta_f`` (relative to the fork), rear ``zeta_r - mu`` (relative to the
  swing arm).

After a fall (``|phi|`` beyond the roll limit) or a non-finite state, the plant stops; the
samples show the bike lying still (every velocity, slip and acceleration zero, no tyre
forces).
"""

from dataclasses import dataclass, field, fields
import math
from typing import Mapping, Optional

import numpy as np

from . import model as mb
from .actuators import ActuatorParams, InnerLoops
from .analysis import MultibodyModel, trim_straight
from .params import load_multibody_params, MFMCTyre, MultibodyParams
from .. import frames
from ..errors import ParameterError
from ..params import read_param_file
from ..sensors import EncoderSample, ImuSample, OdomSample
from ..units import deg_to_rad

__all__ = ['MultibodySimConfig', 'PlantLimits', 'MultibodySimPlant', 'GROUND_TRUTH_NAMES',
           'load_multibody_sim_plant', 'sim_config_from_file']

S = mb.S
OUT = mb.OUT
_NQ = 11


@dataclass(frozen=True)
class PlantLimits:
    """The limits the simulator core reads (command clamps, failsafe, fall, step)."""

    steer_rate_max: float   #: [rad/s]
    omega_max: float        #: [rad/s]
    r: float                #: rear wheel radius, for the failsafe ramp [m]
    roll_limit: float       #: [rad]
    dt: float               #: plant step [s]
    front_passive: bool = False  #: no front brake: front commands are ignored


@dataclass(frozen=True)
class MultibodySimConfig:
    """Inner loops and sensor mounting of the multibody bike (documented estimates)."""

    actuators: ActuatorParams = field(default_factory=ActuatorParams)
    #: IMU point from the swing-arm pivot P, rear body frame, x forward [m]
    #: (-0.549 + 0.5: 0.5 m ahead of the rear axle line)
    imu_x: float = -0.049
    #: IMU point from P, rear body frame, z up [m] (0.5 m above the ground: h_p = 0.3608)
    imu_z: float = 0.1392
    #: a tyre is flagged saturated when ``hypot(F_x, F_y)`` exceeds this share of its peak
    #: friction ``min(pDx1, pDy1) F_z`` [1]
    saturation_share: float = 0.9


# (name [unit], meaning) of the multibody ground truth, REP 103 signs; then fallen, status.
_GT = (
    ('x [m]', 'C2 east'), ('y [m]', 'C2 north'), ('yaw [rad]', 'psi'),
    ('roll [rad]', 'phi, about the yawed x axis'), ('pitch [rad]', 'theta, rear body'),
    ('roll_rate [rad/s]', ''), ('pitch_rate [rad/s]', ''), ('yaw_rate [rad/s]', ''),
    ('v_rx [m/s]', 'C2 velocity along base_footprint x'),
    ('v_ry [m/s]', 'C2 velocity along base_footprint y (left)'),
    ('steer [rad]', ''), ('steer_rate [rad/s]', ''),
    ('front_wheel_speed [rad/s]', 'relative to the fork'),
    ('rear_wheel_speed [rad/s]', 'relative to the swing arm'),
    ('z [m]', 'P along k_phi'), ('swing_arm_angle [rad]', 'mu'),
    ('suspension_travel_front [m]', 'lam_f, + compression'),
    ('suspension_travel_rear [m]', 'shock compression from zero travel, + compression'),
    ('shock_force_rear [N]', 'along the shock, + extends'),
    ('slip_ratio_front [1]', '-kappa_f: + braking'), ('slip_ratio_rear [1]', '-kappa_r'),
    ('slip_angle_front [rad]', 'relaxed, ISO/MF: + contact sliding right'),
    ('slip_angle_rear [rad]', ''),
    ('camber_front [rad]', '+ right side down'), ('camber_rear [rad]', ''),
    ('normal_load_front [N]', ''), ('normal_load_rear [N]', ''),
    ('wheel_lift_front [1]', '1 when F_z = 0'), ('wheel_lift_rear [1]', ''),
    ('tyre_force_front_x [N]', 'on the bike, tyre frame'), ('tyre_force_front_y [N]', ''),
    ('tyre_force_rear_x [N]', ''), ('tyre_force_rear_y [N]', ''),
    ('aligning_moment_front [N m]', ''), ('aligning_moment_rear [N m]', ''),
    ('tyre_saturated_front [1]', ''), ('tyre_saturated_rear [1]', ''),
    ('steer_torque [N m]', 'servo, + left'), ('drive_torque [N m]', 'rear'),
    ('brake_torque_front [N m]', 'magnitude'), ('brake_torque_rear [N m]', 'magnitude'),
    ('servo_steer_ref [rad]', 'integrated rate command'),
)
#: Names of :meth:`MultibodySimPlant.ground_truth`, ``"<quantity> [<unit>]"``.
GROUND_TRUTH_NAMES = tuple(n for n, _ in _GT) + ('fallen [1]', 'plant_status [1]')
_GI = {n.split(' [')[0]: i for i, n in enumerate(GROUND_TRUTH_NAMES)}


def _ry(a: float) -> np.ndarray:
    """Return the rotation about y by ``a`` [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    """Return the rotation about z by ``a`` [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class MultibodySimPlant:
    """The multibody plant with inner loops and the contract's sensor quantities."""

    def __init__(self, params: MultibodyParams, front: MFMCTyre, rear: MFMCTyre,
                 config: MultibodySimConfig = MultibodySimConfig()):
        """
        Pack the plant; the state is set by :meth:`reset`.

        :param params: plant parameters (ISO)
        :param front: front-tyre MF-MC coefficients
        :param rear: rear-tyre MF-MC coefficients
        :param config: inner loops and sensor mounting
        """
        if abs(config.actuators.dt - params.dt) > 1e-12:
            raise ValueError(f'inner-loop period {config.actuators.dt} s must be the plant '
                             f'step {params.dt} s')
        p, cf, cr = mb.pack(params, front, rear)
        self.model = MultibodyModel(params, front, rear, p, cf, cr)
        self.config = config
        self.truth_names = GROUND_TRUTH_NAMES
        ap = config.actuators
        self.params = PlantLimits(steer_rate_max=ap.steer_rate_max, omega_max=ap.omega_max,
                                  r=params.rho_r, roll_limit=params.roll_limit, dt=params.dt,
                                  front_passive=ap.front_passive)
        self.plant = mb.MultibodyPlant(params, front, rear)
        self.loops = InnerLoops(ap)
        self._trim = {}
        self.theta0 = float(self._trimmed(0.0)[0][S.theta])
        self._r_mount = _ry(-self.theta0)
        peak = [min(t.as_dict()['pDx1'], t.as_dict()['pDy1']) for t in (front, rear)]
        self._peak = np.array(peak) * params.friction
        self._u = np.zeros(4)
        self._lying = None
        self._cache = None

    # ------------------------------------------------------------------ state
    def _trimmed(self, v0: float):
        """Return the straight-running trim ``(x, u)`` at ``v0`` (cached)."""
        key = float(v0)
        if key not in self._trim:
            self._trim[key] = trim_straight(self.model, key)
        return self._trim[key]

    def _kin(self, q) -> tuple:
        """Return ``(jv, jw, rot, pos, ctc)`` of the configuration ``q = x[3:9]``."""
        jv = np.zeros((6, 3, _NQ))
        jw = np.zeros((6, 3, _NQ))
        rot = np.zeros((6, 3, 3))
        pos = np.zeros((6, 3))
        ctc = np.zeros((2, 5, 3))
        sus = np.zeros(3)
        mb.kinematics(q[0], q[1], q[2], q[3], q[4], q[5], self.model.p, jv, jw, rot, pos, ctc,
                      sus)
        return jv, jw, rot, pos, ctc

    def reset(self, initial, t: float = 0.0) -> None:
        """
        Put the bike at ``initial`` (:class:`moto_dynamics.simulator.InitialState`, ENU).

        The in-plane states are the straight-running trim at ``initial.v0`` (static sag, free
        rolling); roll and yaw are set, and the vehicle origin is placed so that C2 is at
        ``(initial.x, initial.y)``. A steady-turn start (``initial.curvature`` != 0) is not
        available for this plant (ValueError).
        """
        if getattr(initial, 'curvature', 0.0) != 0.0:
            raise ValueError('a steady-turn start (curvature != 0) needs the lagrangian '
                             'model; the multibody plant starts upright and straight')
        x, u = self._trimmed(initial.v0)
        x = x.copy()
        x[S.phi] = frames.angle_iso_to_ros(initial.roll)    # ROS -> ISO: the same number
        x[S.psi] = frames.angle_iso_to_ros(initial.yaw)
        r_vc = self._kin(x[3:9])[4][1, 4]
        c2 = _rz(x[S.psi]) @ r_vc
        x[S.x] = float(initial.x) - c2[0]
        x[S.y] = float(initial.y) - c2[1]
        self.plant.reset(x, t=t)
        self.loops.reset(delta0=x[S.delta], drive0=u[1])
        self._u = np.array(u, dtype=float)
        self._lying = None
        self._cache = None

    @property
    def status(self) -> int:
        """Return 0 running, 1 fallen, 2 stopped on a non-finite state."""
        return int(self.plant.status)

    @property
    def fallen(self) -> bool:
        """Return True once the bike has fallen or its state went non-finite."""
        return self.plant.status != 0

    def wheel_rates(self) -> tuple:
        """Return the encoder spin rates ``(front, rear)`` [rad/s]."""
        x = self.state()
        return float(x[S.zeta_f_dot]), float(x[S.zeta_r_dot] - x[S.mu_dot])

    def step(self, u_ros, duration: float) -> None:
        """Run the inner loops and the plant for ``duration`` [s] with the command held."""
        if self.fallen:
            return
        cmd = frames.command_to_iso(*u_ros)
        n = max(1, int(round(duration / self.model.params.dt)))
        dt = self.model.params.dt
        for _ in range(n):
            x = self.plant.x
            tau = self.loops.torques(cmd, x[S.delta], x[S.delta_dot], x[S.zeta_f_dot],
                                     x[S.zeta_r_dot] - x[S.mu_dot])
            self._u = np.array(tau)
            if self.plant.step(self._u, dt):
                self._make_lying()
                break
        self._cache = None

    def _make_lying(self) -> None:
        """Freeze the fallen bike at rest: zero velocities, slips, accelerations, forces."""
        x = self.plant.x.copy()
        x[11:] = 0.0
        self._lying = x

    def state(self) -> np.ndarray:
        """Return the ISO plant state vector; after a fall, the lying one."""
        return self._lying if self._lying is not None else self.plant.x

    # ------------------------------------------------------------------ quantities
    def _quantities(self) -> dict:
        """Return the sensor and truth quantities of the current state (cached per step)."""
        if self._cache is not None:
            return self._cache
        x = self.state()
        prm = self.model.params
        dx = np.empty(mb.NX)
        out = np.empty(len(mb.OUTPUT_NAMES))
        mb.evaluate(x, self._u, self.model.p, self.model.cf, self.model.cr, dx, out)
        lying = self._lying is not None
        if lying:
            dx[:] = 0.0
            for k in (OUT.Fx_f, OUT.Fx_r, OUT.Fy_f, OUT.Fy_r, OUT.Mz_f, OUT.Mz_r):
                out[k] = 0.0
        vt = x[11:22]
        acc = dx[11:22]
        q = x[3:9]
        qd = vt[3:9]
        h = 1e-6 / max(1.0, float(np.max(np.abs(qd))))
        jv, jw, rot, pos, ctc = self._kin(q)
        jvp, jwp, _, _, ctcp = self._kin(q + h * qd)
        jvm, jwm, _, _, ctcm = self._kin(q - h * qd)
        e_z = np.array([0.0, 0.0, 1.0])
        psid = vt[2]
        # rear body (0): velocity, angular velocity and accelerations in R_v axes (eq. 8)
        v0 = jv[0] @ vt
        w0 = jw[0] @ vt
        a0 = jv[0] @ acc + (jvp[0] @ vt - jvm[0] @ vt) / (2.0 * h) + psid * np.cross(e_z, v0)
        al0 = jw[0] @ acc + (jwp[0] @ vt - jwm[0] @ vt) / (2.0 * h) + psid * np.cross(e_z, w0)
        r = rot[0] @ np.array([self.config.imu_x - prm.x_Gr, 0.0, self.config.imu_z - prm.z_Gr])
        a_q = a0 + np.cross(al0, r) + np.cross(w0, np.cross(w0, r))
        r_vi = rot[0] @ self._r_mount          # imu_link axes in R_v
        f_imu = r_vi.T @ (a_q + np.array([0.0, 0.0, prm.g]))
        w_imu = r_vi.T @ w0
        r_world = _rz(x[S.psi]) @ r_vi
        # rear contact point C2 and its velocity in base_footprint (= R_v) axes
        r_vc = ctc[1, 4]
        v_c = (np.array([vt[0], vt[1], 0.0]) + psid * np.cross(e_z, r_vc)
               + (ctcp[1, 4] - ctcm[1, 4]) / (2.0 * h))
        c2 = _rz(x[S.psi]) @ r_vc
        self._cache = {'x': x, 'dx': dx, 'out': out, 'f_imu': f_imu, 'w_imu': w_imu,
                       'r_world': r_world, 'c2': (x[S.x] + c2[0], x[S.y] + c2[1]),
                       'v_c': v_c}
        return self._cache

    def imu_truth(self) -> ImuSample:
        """Return the noise-free IMU sample (ROS axes, zero covariances)."""
        d = self._quantities()
        r_ros = frames.rotation_iso_to_ros(d['r_world'])
        roll, pitch, yaw = frames.roll_pitch_yaw_from_matrix(r_ros)
        yaw = self._unwrapped_yaw(yaw)
        zero = (0.0,) * 9
        return ImuSample(
            roll=roll, yaw=yaw,
            orientation=frames.quaternion_from_roll_pitch_yaw(roll, pitch, yaw),
            angular_velocity=frames.vector_iso_to_ros(d['w_imu']),
            linear_acceleration=frames.vector_iso_to_ros(d['f_imu']),
            orientation_covariance=zero, angular_velocity_covariance=zero,
            linear_acceleration_covariance=zero, pitch=pitch)

    def _unwrapped_yaw(self, yaw: float) -> float:
        """Return ``yaw`` moved by whole turns to the state's (unwrapped) ``psi``."""
        psi = frames.angle_iso_to_ros(self.state()[S.psi])
        return yaw + 2.0 * math.pi * round((psi - yaw) / (2.0 * math.pi))

    def odom_truth(self, full_attitude: bool = False) -> OdomSample:
        """Return the noise-free odometry of C2 (zero covariances); see the module doc."""
        d = self._quantities()
        x = d['x']
        if full_attitude:
            roll, pitch, yaw = frames.roll_pitch_yaw_from_matrix(
                frames.rotation_iso_to_ros(d['r_world']))
            yaw = self._unwrapped_yaw(yaw)
            quat = frames.quaternion_from_roll_pitch_yaw(roll, pitch, yaw)
            roll_rate = frames.angle_iso_to_ros(x[S.phi_dot])
        else:
            roll, yaw = 0.0, frames.angle_iso_to_ros(x[S.psi])
            quat = frames.quaternion_from_yaw(yaw)
            roll_rate = 0.0
        v_c = frames.vector_iso_to_ros(d['v_c'])
        zero = (0.0,) * 36
        return OdomSample(
            x=float(d['c2'][0]), y=float(d['c2'][1]), yaw=yaw, roll=roll, orientation=quat,
            v_x=float(v_c[0]), v_y=float(v_c[1]),
            yaw_rate=frames.angle_iso_to_ros(x[S.psi_dot]), roll_rate=roll_rate,
            pose_covariance=zero, twist_covariance=zero)

    def encoder_truth(self) -> EncoderSample:
        """Return the noise-free encoders: steer, and wheel spins relative to their carriers."""
        x = self.state()
        return EncoderSample(
            steer=frames.angle_iso_to_ros(x[S.delta]),
            steer_rate=frames.angle_iso_to_ros(x[S.delta_dot]),
            front_angle=float(x[S.zeta_f]), rear_angle=float(x[S.zeta_r] - x[S.mu]),
            front_rate=float(x[S.zeta_f_dot]), rear_rate=float(x[S.zeta_r_dot] - x[S.mu_dot]))

    def saturation(self) -> tuple:
        """Return ``(front, rear)``: the tyre uses more than the saturation share of its peak."""
        out = self._quantities()['out']
        res = []
        for w in range(2):
            fz = out[OUT.Fz_f + w]
            use = math.hypot(out[OUT.Fx_f + w], out[OUT.Fy_f + w])
            res.append(bool(fz > 0.0 and use > self.config.saturation_share * self._peak[w] * fz))
        return tuple(res)

    def ground_truth(self) -> np.ndarray:
        """Return the values of :data:`GROUND_TRUTH_NAMES` (REP 103 signs)."""
        d = self._quantities()
        x, out = d['x'], d['out']
        odom = self.odom_truth(full_attitude=True)
        enc = self.encoder_truth()
        sat = self.saturation()
        iso = frames.angle_iso_to_ros
        u = self._u if self._lying is None else np.zeros(4)
        vals = {
            'x': odom.x, 'y': odom.y, 'yaw': iso(x[S.psi]), 'roll': iso(x[S.phi]),
            'pitch': iso(x[S.theta]), 'roll_rate': iso(x[S.phi_dot]),
            'pitch_rate': iso(x[S.theta_dot]), 'yaw_rate': iso(x[S.psi_dot]),
            'v_rx': odom.v_x, 'v_ry': odom.v_y, 'steer': enc.steer, 'steer_rate': enc.steer_rate,
            'front_wheel_speed': enc.front_rate, 'rear_wheel_speed': enc.rear_rate,
            'z': x[S.z], 'swing_arm_angle': iso(x[S.mu]),
            'suspension_travel_front': x[S.lam_f], 'suspension_travel_rear': out[OUT.lam_r],
            'shock_force_rear': out[OUT.F_shock],
            'slip_ratio_front': -x[S.kappa_f], 'slip_ratio_rear': -x[S.kappa_r],
            'slip_angle_front': out[OUT.alpha_f], 'slip_angle_rear': out[OUT.alpha_r],
            'camber_front': iso(out[OUT.gamma_f]), 'camber_rear': iso(out[OUT.gamma_r]),
            'normal_load_front': out[OUT.Fz_f], 'normal_load_rear': out[OUT.Fz_r],
            'wheel_lift_front': float(out[OUT.Fz_f] <= 0.0),
            'wheel_lift_rear': float(out[OUT.Fz_r] <= 0.0),
            'tyre_force_front_x': out[OUT.Fx_f], 'tyre_force_front_y': out[OUT.Fy_f],
            'tyre_force_rear_x': out[OUT.Fx_r], 'tyre_force_rear_y': out[OUT.Fy_r],
            'aligning_moment_front': out[OUT.Mz_f], 'aligning_moment_rear': out[OUT.Mz_r],
            'tyre_saturated_front': float(sat[0]), 'tyre_saturated_rear': float(sat[1]),
            'steer_torque': u[0], 'drive_torque': u[1], 'brake_torque_front': u[2],
            'brake_torque_rear': u[3], 'servo_steer_ref': iso(self.loops.servo.delta_ref),
            'fallen': float(self.fallen), 'plant_status': float(self.status),
        }
        v = np.empty(len(GROUND_TRUTH_NAMES))
        for name, i in _GI.items():
            v[i] = float(vals[name])
        return v

    def diagnostics(self) -> dict:
        """Return the diagnostic values: suspension travels, normal loads and wheel lift."""
        g = self.ground_truth()
        keys = ('suspension_travel_front', 'suspension_travel_rear', 'normal_load_front',
                'normal_load_rear', 'wheel_lift_front', 'wheel_lift_rear')
        return {GROUND_TRUTH_NAMES[_GI[k]]: float(g[_GI[k]]) for k in keys}


def sim_config_from_file(name_or_path: str) -> MultibodySimConfig:
    """
    Return the inner loops and IMU mount of a parameter file's optional ``_sim`` block.

    ``_sim: {actuators: {<ActuatorParams field>: value or {deg: x}}, imu_x: m, imu_z: m}``
    (``actuators.front_passive: true``: no front brake, the front wheel rolls freely);
    without the block, the defaults (sized for the full-size Nehaoua bike).

    :raises ParameterError: an unknown key or a bad value, naming it and the file
    """
    path, data = read_param_file(name_or_path)
    block = data.get('_sim') or {}
    unknown = set(block) - {'notes', 'actuators', 'imu_x', 'imu_z'}
    if unknown:
        raise ParameterError(f'_sim.{sorted(unknown)[0]}', 'unknown key', str(path))
    act = {}
    names = {f.name for f in fields(ActuatorParams)}
    for k, v in (block.get('actuators') or {}).items():
        if k not in names:
            raise ParameterError(f'_sim.actuators.{k}', 'unknown key', str(path))
        if isinstance(v, Mapping) and set(v) == {'deg'}:
            v = deg_to_rad(float(v['deg']))
        act[k] = v
    kw = {k: block[k] for k in ('imu_x', 'imu_z') if k in block}
    try:
        return MultibodySimConfig(actuators=ActuatorParams(**act), **kw)
    except (TypeError, ValueError) as exc:
        raise ParameterError('_sim', str(exc), str(path)) from None


def load_multibody_sim_plant(name_or_path: str = 'nehaoua_2013',
                             config: Optional[MultibodySimConfig] = None
                             ) -> MultibodySimPlant:
    """
    Load a multibody parameter set (``config/params/<name>.yaml``) as a simulator plant.

    :param config: inner loops and IMU mount; default: the file's ``_sim`` block
    """
    params, front, rear = load_multibody_params(name_or_path)
    if config is None:
        config = sim_config_from_file(name_or_path)
    return MultibodySimPlant(params, front, rear, config)
