"""
The Lagrangian plant run over a ride's segments with the recorded commands (output error).

Each segment starts from its measured state (:func:`moto_control.identification.ride.segments`)
after a short warm-up that settles the states no sensor measures, and the plant
(:mod:`moto_dynamics.lagrangian.model`, RK4 at the set's ``dt``) integrates the commands of the
ride, held over each period exactly as the simulator holds them. At each grid
point the predicted measurements of :data:`~moto_control.identification.ride.CHANNELS` are
taken from the state and the plant's outputs, the way :mod:`moto_dynamics.sensors` builds its
samples (kept in SAE: the ride is converted once, the predictions never). A segment that falls
or stops being finite predicts NaN from there on.

:func:`simulate_segments` releases the GIL: :func:`predict` runs chunks of segments on threads.
"""

from concurrent.futures import ThreadPoolExecutor
import math
import os

from moto_dynamics._jit import njit
from moto_dynamics.lagrangian.model import evaluate, point_acceleration, rk4_integrate
from moto_dynamics.params import P
import numpy as np

from .ride import CH, CHANNELS, Ride, Segments

__all__ = ['measure', 'predict', 'simulate_segments', 'THREADS']

_NX = 15
_NO = 27
_NY = len(CHANNELS)
#: Threads of :func:`predict` (the machine's cores, at most 8).
THREADS = max(1, min(8, os.cpu_count() or 1))


@njit
def measure(x, out, p, y):
    """Fill ``y`` with the channels' noise-free values at state ``x`` (SAE; outputs ``out``)."""
    phi = x[3]
    c = math.cos(phi)
    s = math.sin(phi)
    psi_dot = out[3]
    y[0] = phi
    y[1] = x[4]
    y[2] = psi_dot * s
    y[3] = psi_dot * c
    a = point_acceleration(x, out, p[P.imu_x], p[P.imu_z])
    f1 = a[1]
    f2 = a[2] - p[P.g]
    y[4] = a[0]
    y[5] = c * f1 + s * f2
    y[6] = -s * f1 + c * f2
    y[7] = x[7]
    y[8] = x[8]
    y[9] = x[9]
    y[10] = x[10]
    y[11] = x[5]
    y[12] = x[6]


@njit
def _steady_slips(x, p):
    """Set the relaxed side slips of ``x`` to their steady values at its velocities."""
    r = p[P.r]
    cxi = math.cos(p[P.xi])
    sxi = math.sin(p[P.xi])
    phi = x[3]
    v_rx = x[5]
    v_ry = x[6]
    sigma = math.tan(x[7]) * cxi / math.cos(phi)
    cg = 1.0 / math.sqrt(1.0 + sigma * sigma)
    v_fy = v_ry + sigma * v_rx - r * x[8] * sxi * math.cos(phi)
    v_fxw = cg * (v_rx + sigma * v_fy)
    v_fyw = cg * (-sigma * v_rx + v_fy)
    x[11] = -v_fyw / max(abs(v_fxw), p[P.v_reg])
    x[12] = -v_ry / max(abs(v_rx), p[P.v_reg])


#: State indices a warm-up holds at their measured values (roll, roll rate, steer angle and
#: rate, wheel rates); the others (forward speed and sliding, whose odometry is noisy and
#: which the stiff tyres tie to the wheel rates and the steering; side slips; lagged
#: acceleration) settle to the plant's own values.
_FORCED = np.array([3, 4, 7, 8, 9, 10])


@njit
def _force(x, xm):
    for i in _FORCED:
        x[i] = xm[i]


@njit
def _match_lateral(x, p, f_y):
    """
    Shift the sliding of ``x`` so the predicted lateral specific force is the measured one.

    The side slips move with the sliding (their steady response); the shift is at most
    0.1 m/s. ``f_y`` is SAE body; NaN leaves ``x`` as it is.
    """
    if not math.isfinite(f_y):
        return
    dx = np.empty(_NX)
    out = np.empty(_NO)
    y = np.empty(_NY)
    u = np.zeros(3)
    v_r = max(abs(x[5]), p[P.v_reg])
    xt = x.copy()
    delta = 0.0
    h = 1e-4
    for _ in range(6):
        xt[6] = x[6] + delta
        xt[11] = x[11] - delta / v_r
        xt[12] = x[12] - delta / v_r
        evaluate(xt, u, p, dx, out)
        measure(xt, out, p, y)
        e = y[5] - f_y
        if abs(e) < 1e-4:
            break
        xt[6] += h
        xt[11] -= h / v_r
        xt[12] -= h / v_r
        evaluate(xt, u, p, dx, out)
        measure(xt, out, p, y)
        d = (y[5] - f_y - e) / h
        if d == 0.0 or not math.isfinite(d):
            break
        delta = min(max(delta - e / d, -0.1), 0.1)
    x[6] += delta
    x[11] -= delta / v_r
    x[12] -= delta / v_r


@njit(nogil=True)
def simulate_segments(p, XM, FY, starts, n, nb, U, spp, dt, Y):
    """
    Simulate every segment and fill ``Y[j, k]`` with the predicted channels.

    A segment starting at grid index ``s`` begins ``nb`` periods earlier with a warm-up: the
    measured states (:data:`_FORCED`) are held at their measurements at every period while
    the others (speeds, relaxed side slips, lagged acceleration) evolve
    under the recorded commands, so they reach the values the plant with these parameters
    gives them. At ``s`` the measured states are set once more, and the plant runs free.

    :param p: plant parameter vector (``LagrangianParams.to_array()``)
    :param XM: ``(N, 15)`` measured state at every grid point (SAE; hidden states an initial
        guess)
    :param FY: ``(N,)`` measured lateral specific force (SAE body; NaN: none), matched at each
        start by the sliding (:func:`_match_lateral`)
    :param starts: ``(S,)`` grid index of each segment's first predicted sample (``>= nb``)
    :param n: samples per segment
    :param nb: warm-up periods
    :param U: ``(N, 3)`` commands of the ride (SAE)
    :param spp: plant steps per period
    :param dt: plant step [s]
    :param Y: ``(S, n, channels)`` output, NaN after a fall
    """
    dx = np.empty(_NX)
    out = np.empty(_NO)
    for j in range(starts.shape[0]):
        s = starts[j]
        x = XM[s - nb].copy()
        x[0] = 0.0
        x[1] = 0.0
        x[2] = 0.0
        x[14] = x[7]
        _steady_slips(x, p)
        alive = True
        for i in range(nb):
            _force(x, XM[s - nb + i])
            x, done, status = rk4_integrate(x, U[s - nb + i], p, dt, spp)
            if status != 0:
                alive = False
                break
        if alive:
            _force(x, XM[s])
            _match_lateral(x, p, FY[s])
        for k in range(n):
            if not alive:
                for c in range(_NY):
                    Y[j, k, c] = np.nan
                continue
            u = U[s + k]
            evaluate(x, u, p, dx, out)
            measure(x, out, p, Y[j, k])
            x, done, status = rk4_integrate(x, u, p, dt, spp)
            if status != 0:
                alive = False


def predict(p: np.ndarray, ride: Ride, seg: Segments, threads: int = 0) -> np.ndarray:
    """
    Return the predicted channels ``(S, length, channels)`` of every segment.

    :param p: plant parameter vector
    :param ride: the ride (commands)
    :param seg: the segments
    :param threads: threads (0: :data:`THREADS`)
    """
    dt = float(p[P.dt])
    spp = int(round(ride.period / dt))
    if spp < 1 or abs(spp * dt - ride.period) > 1e-6 * ride.period:
        raise ValueError(f'the ride period {ride.period} s is not a whole number of plant '
                         f'steps of {dt} s')
    Y = np.empty((len(seg), seg.length, _NY))
    threads = threads or THREADS
    if len(seg) == 0:
        return Y
    chunks = np.array_split(np.arange(len(seg)), min(threads, len(seg)))
    U = np.ascontiguousarray(ride.u)
    FY = np.ascontiguousarray(ride.y[:, CH['f_y']])

    def run(idx):
        Yc = np.empty((len(idx), seg.length, _NY))
        simulate_segments(p, seg.xm, FY, seg.start[idx], seg.length, seg.warm_up, U, spp, dt,
                          Yc)
        return idx, Yc

    if len(chunks) == 1:
        idx, Yc = run(chunks[0])
        Y[idx] = Yc
        return Y
    with ThreadPoolExecutor(len(chunks)) as pool:
        for idx, Yc in pool.map(run, chunks):
            Y[idx] = Yc
    return Y
