"""
A recorded ride as the identification sees it: commands and measurements on one time grid.

Everything is in the plant's SAE axes (x forward, y right, z down; converted from the bag's
ROS axes by :mod:`moto_dynamics.frames` only). The grid is the controller's period ``T``:
sample ``k`` is the state at ``t_k`` and the command ``u_k`` is held over ``[t_k, t_k + T)``,
as the simulator applies it (a command carries the stamp of the sample set it answers).

Measurement channels (:data:`CHANNELS`), each NaN where the ride has no sample:

===========  =========  ====================================================
phi          rad        roll, from the IMU orientation
w_x          rad/s      IMU angular velocity, SAE body x (= phi_dot)
w_y          rad/s      IMU angular velocity, SAE body y (= psi_dot sin phi)
w_z          rad/s      IMU angular velocity, SAE body z (= psi_dot cos phi)
f_x          m/s^2      IMU specific force, SAE body x
f_y          m/s^2      IMU specific force, SAE body y
f_z          m/s^2      IMU specific force, SAE body z
steer        rad        steer angle (encoder), SAE (positive right)
steer_rate   rad/s      steer rate (encoder)
omega_f      rad/s      front wheel spin rate (encoder)
omega_r      rad/s      rear wheel spin rate (encoder)
v_rx         m/s        forward speed of C2 (odometry twist)
v_ry         m/s        lateral sliding of C2, positive right (odometry twist)
===========  =========  ====================================================

:func:`ride_from_streams` builds a :class:`Ride` from time-stamped streams (the bag reader
of ``identify`` gives them); :func:`segments` cuts it into the short pieces the output-error
fit simulates (the roll mode is unstable: a long open-loop simulation diverges from any
ride, a short one from a measured start does not).
"""

from dataclasses import dataclass
import math
from typing import Dict, Optional, Sequence

from moto_dynamics import frames
import numpy as np

from ..errors import MotoControlError

__all__ = ['CHANNELS', 'CH', 'command_channels', 'concat_rides', 'DEFAULT_SIGMA',
           'IdentificationError',
           'imu_channels', 'joint_channels', 'measured_states', 'odom_channels', 'Ride',
           'ride_from_streams', 'Segments', 'segments']

CHANNELS = ('phi', 'w_x', 'w_y', 'w_z', 'f_x', 'f_y', 'f_z', 'steer', 'steer_rate', 'omega_f',
            'omega_r', 'v_rx', 'v_ry')
#: Channel indices, e.g. ``y[:, CH['phi']]``.
CH = {name: i for i, name in enumerate(CHANNELS)}
#: Least standard deviation of each channel's residual: the sensor noise or, where a sensor is
#: nearly exact, what the model can be expected to reproduce (SI units of each channel).
DEFAULT_SIGMA = {'phi': 0.003, 'w_x': 0.01, 'w_y': 0.01, 'w_z': 0.01, 'f_x': 0.05,
                 'f_y': 0.05, 'f_z': 0.05, 'steer': 0.0005, 'steer_rate': 0.01,
                 'omega_f': 0.02, 'omega_r': 0.02, 'v_rx': 0.02, 'v_ry': 0.02}


class IdentificationError(MotoControlError):
    """The ride cannot identify the bike (missing data, too little excitation)."""


@dataclass(frozen=True)
class Ride:
    """
    Commands and measurements on a uniform grid (SAE, SI).

    :ivar t: grid times [s], ``t[k] = t[0] + k period``
    :ivar u: ``(N, 3)`` command held over ``[t_k, t_k + period)``: steer rate [rad/s], front and
        rear wheel-speed commands [rad/s] (the plant's input order)
    :ivar y: ``(N, len(CHANNELS))`` measurements at ``t_k`` (NaN: none)
    :ivar valid: ``(N,)`` True where a command was received for the period
    :ivar period: grid period [s]
    :ivar sigma: ``(len(CHANNELS),)`` residual standard deviation of each channel
    :ivar source: where the ride came from (bag paths)
    """

    t: np.ndarray
    u: np.ndarray
    y: np.ndarray
    valid: np.ndarray
    period: float
    sigma: np.ndarray
    source: str = ''

    def __post_init__(self):
        """Check the shapes."""
        n = len(self.t)
        if self.u.shape != (n, 3) or self.y.shape != (n, len(CHANNELS)) or \
                self.valid.shape != (n,) or self.sigma.shape != (len(CHANNELS),):
            raise ValueError('Ride: t (N,), u (N, 3), y (N, channels), valid (N,), sigma '
                             '(channels,) expected')

    @property
    def duration(self) -> float:
        """Length of the ride [s]."""
        return float(len(self.t) * self.period)

    def channel(self, name: str) -> np.ndarray:
        """Return the measurements of channel ``name`` (a view)."""
        return self.y[:, CH[name]]

    def subset(self, mask: np.ndarray) -> 'Ride':
        """Return the ride with the commands of the periods outside ``mask`` marked invalid."""
        return Ride(self.t, self.u, self.y, self.valid & np.asarray(mask, dtype=bool),
                    self.period, self.sigma, self.source)


def imu_channels(orientation, angular_velocity, linear_acceleration) -> Dict[str, float]:
    """Return the SAE channels of one ``sensor_msgs/Imu`` (quaternion x, y, z, w; ROS axes)."""
    roll, _yaw = frames.quaternion_to_roll_yaw(orientation)
    w = frames.vector_from_ros(angular_velocity)
    f = frames.vector_from_ros(linear_acceleration)
    return {'phi': frames.roll_from_ros(roll), 'w_x': float(w[0]), 'w_y': float(w[1]),
            'w_z': float(w[2]), 'f_x': float(f[0]), 'f_y': float(f[1]), 'f_z': float(f[2])}


def odom_channels(v_x: float, v_y: float) -> Dict[str, float]:
    """Return the SAE channels of one ``nav_msgs/Odometry`` twist (``base_footprint``)."""
    return {'v_rx': float(v_x), 'v_ry': frames.lateral_from_ros(v_y)}


def joint_channels(steer: float, steer_rate: float, front_rate: float,
                   rear_rate: float) -> Dict[str, float]:
    """Return the SAE channels of one ``/joint_states`` sample (NaN for a missing joint)."""
    return {'steer': frames.steer_from_ros(steer), 'steer_rate': frames.steer_from_ros(steer_rate),
            'omega_f': float(front_rate), 'omega_r': float(rear_rate)}


def command_channels(steer_rate: float, front: float, rear: float) -> np.ndarray:
    """Return the plant input (SAE) of one ``/moto/command`` (a passive front: ``front`` 0)."""
    return frames.command_to_sae(steer_rate, front, rear)


def _on_grid(grid: np.ndarray, stamps: np.ndarray, values: np.ndarray, tol: float):
    """Return ``values`` at the grid points that have a sample within ``tol`` (else NaN)."""
    out = np.full((len(grid),) + values.shape[1:], np.nan)
    if len(stamps) == 0:
        return out
    order = np.argsort(stamps, kind='stable')
    stamps = stamps[order]
    values = values[order]
    i = np.clip(np.searchsorted(stamps, grid), 1, len(stamps) - 1) if len(stamps) > 1 else \
        np.zeros(len(grid), dtype=int)
    if len(stamps) > 1:
        left = i - 1
        nearer_left = np.abs(grid - stamps[left]) <= np.abs(stamps[i] - grid)
        i = np.where(nearer_left, left, i)
    ok = np.abs(stamps[i] - grid) <= tol
    out[ok] = values[i[ok]]
    return out


def ride_from_streams(command: Dict[str, np.ndarray], imu: Optional[Dict[str, np.ndarray]],
                      odom: Optional[Dict[str, np.ndarray]],
                      joints: Optional[Dict[str, np.ndarray]],
                      sigma: Optional[Dict[str, float]] = None, source: str = '') -> Ride:
    """
    Put time-stamped streams (SAE) on the command grid.

    Each stream is a mapping of arrays with a ``t`` [s] entry (sorted or not):

    - ``command``: ``u`` ``(n, 3)`` (steer rate, front and rear wheel-speed commands, SAE);
    - ``imu``: any of ``phi``, ``w_x``, ``w_y``, ``w_z``, ``f_x``, ``f_y``, ``f_z``;
    - ``odom``: ``v_rx``, ``v_ry``;
    - ``joints``: ``steer``, ``steer_rate``, ``omega_f``, ``omega_r``.

    The grid period is the median spacing of the commands; a command holds until the next
    one, and a period without a command within 1.5 periods is marked invalid (a gap).

    :raises IdentificationError: no commands, or no roll, roll rate or steer measurement
    """
    tc = np.asarray(command.get('t', []), dtype=float)
    if len(tc) < 10:
        raise IdentificationError('the ride has no commands (moto/command): record it with the '
                                  'controller running')
    order = np.argsort(tc, kind='stable')
    tc = tc[order]
    uc = np.asarray(command['u'], dtype=float)[order]
    period = float(np.median(np.diff(tc)))
    if not period > 0.0:
        raise IdentificationError('the commands have no time spacing (stamps all equal)')
    n = int(round((tc[-1] - tc[0]) / period)) + 1
    grid = tc[0] + period * np.arange(n)
    # the command held at each grid point: the latest one stamped up to half a period later
    j = np.searchsorted(tc, grid + 0.5 * period, side='right') - 1
    u = uc[np.clip(j, 0, len(tc) - 1)]
    valid = (j >= 0) & (grid - tc[np.clip(j, 0, len(tc) - 1)] <= 1.5 * period)
    y = np.full((n, len(CHANNELS)), np.nan)
    tol = 0.5 * period
    for stream in (imu, odom, joints):
        if not stream:
            continue
        ts = np.asarray(stream['t'], dtype=float)
        for name, values in stream.items():
            if name == 't':
                continue
            if name not in CH:
                raise ValueError(f'unknown channel {name!r}')
            y[:, CH[name]] = _on_grid(grid, ts, np.asarray(values, dtype=float), tol)
    for need in ('phi', 'w_x', 'steer'):
        if not np.any(np.isfinite(y[:, CH[need]])):
            raise IdentificationError(f'the ride has no {need} measurement: the bag needs '
                                      'imu/data and joint_states')
    s = dict(DEFAULT_SIGMA)
    for name, value in (sigma or {}).items():
        s[name] = max(float(value), DEFAULT_SIGMA[name])
    return Ride(grid - grid[0], u, y, valid, period,
                np.array([s[c] for c in CHANNELS]), source)


def concat_rides(rides: Sequence[Ride]) -> Ride:
    """
    Return one ride of several (several bags), with a gap between them.

    The rides must share the period; the gap (one period with no command) keeps every
    segment inside one ride. The noise levels are the largest of the rides'.

    :raises IdentificationError: the periods differ
    """
    if len(rides) == 1:
        return rides[0]
    period = rides[0].period
    for r in rides[1:]:
        if abs(r.period - period) > 1e-6 * period:
            raise IdentificationError(f'the rides have different periods ({period} s and '
                                      f'{r.period} s): identify them separately')
    gap_u = np.zeros((1, 3))
    gap_y = np.full((1, len(CHANNELS)), np.nan)
    us, ys, vs = [], [], []
    for i, r in enumerate(rides):
        if i:
            us.append(gap_u)
            ys.append(gap_y)
            vs.append(np.zeros(1, dtype=bool))
        us.append(r.u)
        ys.append(r.y)
        vs.append(r.valid)
    u = np.concatenate(us)
    return Ride(period * np.arange(len(u)), u, np.concatenate(ys), np.concatenate(vs), period,
                np.max([r.sigma for r in rides], axis=0),
                ', '.join(r.source for r in rides if r.source))


@dataclass(frozen=True)
class Segments:
    """
    Short pieces of a ride, each simulated from its own measured start.

    :ivar start: ``(S,)`` grid index of each segment's first sample
    :ivar length: samples per segment
    :ivar warm_up: periods of warm-up before each start
    :ivar xm: ``(N, 15)`` the measured state at every grid point (SAE,
        :data:`moto_dynamics.lagrangian.model.S` order; the unmeasured states a first guess)
    """

    start: np.ndarray
    length: int
    warm_up: int
    xm: np.ndarray

    def __len__(self) -> int:
        """Return the number of segments."""
        return len(self.start)

    @property
    def x0(self) -> np.ndarray:
        """Return the measured start states ``(S, 15)``."""
        return self.xm[self.start]

    def take(self, index) -> 'Segments':
        """Return the segments at ``index`` (an index array or a mask)."""
        return Segments(self.start[index], self.length, self.warm_up, self.xm)


def _smooth_line(v: np.ndarray, half: int) -> np.ndarray:
    """Return a centred moving straight-line fit of ``v`` (NaN-aware; NaN where too few)."""
    n = len(v)
    ok = np.isfinite(v)
    x = np.arange(n, dtype=float)
    w = ok.astype(float)
    vz = np.where(ok, v, 0.0)
    k = np.ones(2 * half + 1)

    def box(a):
        return np.convolve(a, k, mode='same')

    S0, S1, S2 = box(w), box(w * x), box(w * x * x)
    T0, T1 = box(w * vz), box(w * vz * x)
    den = S0 * S2 - S1 * S1
    with np.errstate(invalid='ignore', divide='ignore'):
        slope = (S0 * T1 - S1 * T0) / den
        icpt = (T0 - slope * S1) / S0
        out = icpt + slope * x
    out[(S0 < 3) | ~np.isfinite(out)] = np.nan
    return out


def measured_states(ride: Ride, r: float, roll_window_s: float = 0.5) -> np.ndarray:
    """
    Return the measured state ``(N, 15)`` of every grid point (SAE).

    Roll: the IMU roll with its noise removed by the roll rate: the integrated gyro plus a
    moving mean of (roll - integrated gyro) over ``roll_window_s`` (the gyro is far less noisy
    than the attitude, and a slow gyro bias stays inside the window). Speeds: a moving line
    fit of the odometry over 0.1 s (the wheel rate times ``r`` without odometry). Steer, steer
    rate and wheel rates: the encoders (the command where the steer rate is missing).
    Sliding: the odometry's; the side slips and the lagged acceleration 0 (they settle in the
    warm-up of :func:`~moto_control.identification.simulate.simulate_segments`).
    """
    y = ride.y
    n = len(ride.t)
    phi, wx = y[:, CH['phi']], y[:, CH['w_x']]
    wx0 = np.where(np.isfinite(wx), wx, 0.0)
    integ = np.concatenate([[0.0], np.cumsum(0.5 * (wx0[1:] + wx0[:-1]) * ride.period)])
    half = max(1, int(round(0.5 * roll_window_s / ride.period)))
    d = phi - integ
    ok = np.isfinite(d)
    k = np.ones(2 * half + 1)
    num = np.convolve(np.where(ok, d, 0.0), k, mode='same')
    cnt = np.convolve(ok.astype(float), k, mode='same')
    with np.errstate(invalid='ignore', divide='ignore'):
        phi_s = integ + num / cnt
    h5 = max(1, int(round(0.05 / ride.period)))
    v = _smooth_line(y[:, CH['v_rx']], h5)
    om_r = y[:, CH['omega_r']]
    v = np.where(np.isfinite(v), v, om_r * r)
    vy = _smooth_line(y[:, CH['v_ry']], h5)
    xm = np.zeros((n, 15))
    xm[:, 3] = phi_s
    xm[:, 4] = wx
    xm[:, 5] = v
    xm[:, 6] = np.where(np.isfinite(vy), vy, 0.0)
    xm[:, 7] = y[:, CH['steer']]
    sr = y[:, CH['steer_rate']]
    xm[:, 8] = np.where(np.isfinite(sr), sr, ride.u[:, 0])
    om_f = y[:, CH['omega_f']]
    xm[:, 9] = np.where(np.isfinite(om_f), om_f, v / r)
    xm[:, 10] = np.where(np.isfinite(om_r), om_r, v / r)
    xm[:, 14] = xm[:, 7]
    return xm


def segments(ride: Ride, length_s: float = 0.5, v_min: float = 1.0,
             phi_max: float = math.radians(40.0), r: float = 0.3, warm_up_s: float = 0.4,
             starts: Optional[Sequence[int]] = None) -> Segments:
    """
    Cut ``ride`` into segments of ``length_s``, each after a warm-up of ``warm_up_s``.

    A segment is kept when every period of it and of its warm-up has a command and a finite
    measured state (:func:`measured_states`), every sample has a roll measurement, its speed
    stays above ``v_min`` and its roll within ``phi_max``.

    :param ride: the ride
    :param length_s: segment length [s]
    :param v_min: least speed [m/s]
    :param phi_max: largest roll [rad]
    :param r: wheel radius [m] (a missing wheel rate is taken as rolling)
    :param warm_up_s: warm-up before each segment [s]
    :param starts: explicit start indices (default: back to back)
    """
    n = max(2, int(round(length_s / ride.period)))
    nb = max(0, int(round(warm_up_s / ride.period)))
    xm = measured_states(ride, r)
    finite = np.isfinite(xm).all(axis=1) & ride.valid & np.isfinite(ride.channel('phi'))
    bad = np.concatenate([[0], np.cumsum(~finite)])      # bad[i] = count of bad in [0, i)
    keep = []
    cand = range(nb, len(ride.t) - n, n) if starts is None else starts
    for s in cand:
        if s < nb or s + n > len(ride.t) or bad[s + n] - bad[s - nb] > 0:
            continue
        v = xm[s:s + n, 5]
        if not v.min() > v_min or np.abs(xm[s:s + n, 3]).max() > phi_max:
            continue
        keep.append(s)
    return Segments(np.array(keep, dtype=np.int64), n, nb, np.ascontiguousarray(xm))
