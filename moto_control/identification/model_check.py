"""
Online model check: whether the bike responds as the controller's parameter set predicts.

:class:`ModelCheck` keeps the last seconds of what the controller measured and commanded
(SAE channels of :mod:`moto_control.identification.ride`, the commands it sent) and, when
asked, predicts short stretches of the ride with the plant of its parameter set, from the
measured state, with the commands it sent (:func:`moto_control.identification.simulate.predict`,
the output-error machinery of ``identify``). It compares the predicted roll rate and yaw rate
(the IMU's body rates) with the measured ones over ``horizon`` seconds and reports the
*response mismatch*: the RMS prediction error relative to the RMS of the response itself (how
far the rates moved over the horizon), in percent, over the stretches of the last ``window``
seconds. A set that describes the bike leaves about the gyro's noise (1 % with the paper's
sensors); a bike whose pendulum length, trail or tyres differ by tens of percent shows 10 %
and more. The controller says so in its diagnostics.
"""

from collections import deque
from dataclasses import dataclass
import math
from typing import Deque, Dict, Optional, Tuple

import numpy as np

from .ride import CH, CHANNELS, DEFAULT_SIGMA, Ride, segments
from .simulate import predict

__all__ = ['ModelCheck', 'ModelCheckConfig', 'Mismatch']


@dataclass(frozen=True)
class ModelCheckConfig:
    """What the check compares and how much of the ride it keeps (SI)."""

    horizon: float = 0.3       #: prediction horizon of each stretch [s]
    warm_up: float = 0.4       #: warm-up before each stretch [s]
    window: float = 20.0       #: the stretches compared, the last ``window`` seconds [s]
    v_min: float = 1.0         #: least speed of a stretch [m/s]
    warn: float = 10.0         #: mismatch that is a WARN [%]
    min_stretches: int = 10    #: stretches needed before the check says anything [1]


@dataclass(frozen=True)
class Mismatch:
    """The check's answer."""

    percent: float             #: response mismatch, roll and yaw rate together [%]
    roll_rate: float           #: roll rate alone [%]
    yaw_rate: float            #: yaw rate alone [%]
    stretches: int             #: stretches compared [1]
    warn: bool                 #: at or above the WARN level


class ModelCheck:
    """Ring buffer of the ride and the periodic comparison (one per controller)."""

    def __init__(self, cfg: ModelCheckConfig, period: float, r: float):
        """Keep ``window + warm_up + horizon`` seconds at the control ``period`` [s]."""
        self.cfg = cfg
        self.period = float(period)
        self.r = float(r)
        n = int(math.ceil((cfg.window + cfg.warm_up + cfg.horizon) / period)) + 2
        self._rows: Deque[Tuple[float, np.ndarray, np.ndarray]] = deque(maxlen=n)
        self._err: Deque[Tuple[float, float, float, float, float]] = deque()
        self._checked_to = -math.inf

    def warm_up(self, p: np.ndarray) -> None:
        """
        Compile the plant's simulation once (numba), before the first check needs it.

        A first compilation takes seconds: done inside the control loop it would stall it
        (a lockstep sim re-publishes, a bike on its drivers falls). Loading the compiled code
        from numba's cache afterwards takes a fraction of a second.
        """
        from moto_dynamics.params import P
        from .simulate import simulate_segments
        xm = np.zeros((4, 15))
        xm[:, 5] = 1.0
        xm[:, 9] = xm[:, 10] = 1.0 / self.r
        Y = np.empty((1, 2, len(CHANNELS)))
        spp = max(1, int(round(self.period / float(p[P.dt]))))
        simulate_segments(p, xm, np.full(4, np.nan), np.array([1], dtype=np.int64), 2, 1,
                          np.zeros((4, 3)), spp, float(p[P.dt]), Y)

    def add(self, t: float, channels: Dict[str, float], u: np.ndarray) -> None:
        """Record one control period: the measured channels (SAE) and the command sent."""
        y = np.full(len(CHANNELS), np.nan)
        for k, v in channels.items():
            y[CH[k]] = v
        if self._rows and t <= self._rows[-1][0]:
            self._rows.clear()              # time went back: a new ride
            self._err.clear()
            self._checked_to = -math.inf
        self._rows.append((float(t), y, np.asarray(u, dtype=float).copy()))

    def _ride(self) -> Optional[Ride]:
        # what the new stretches need: their warm-up and the roll smoothing before it
        t_from = self._checked_to - self.cfg.warm_up - 1.0
        rows = [r for r in self._rows if r[0] >= t_from]
        if len(rows) < 3:
            return None
        t = np.array([r[0] for r in rows])
        k = np.round((t - t[0]) / self.period).astype(int)
        n = int(k[-1]) + 1
        y = np.full((n, len(CHANNELS)), np.nan)
        u = np.zeros((n, 3))
        valid = np.zeros(n, dtype=bool)
        y[k] = np.array([r[1] for r in rows])
        u[k] = np.array([r[2] for r in rows])
        valid[k] = True
        sigma = np.array([DEFAULT_SIGMA[c] for c in CHANNELS])
        return Ride(t[0] + self.period * np.arange(n), u, y, valid, self.period, sigma)

    def check(self, p: np.ndarray) -> Optional[Mismatch]:
        """
        Compare the new stretches of the ride with the plant of ``p``; return the mismatch.

        None until :attr:`ModelCheckConfig.min_stretches` stretches were compared.

        :param p: the controller's plant vector (``LagrangianParams.to_array()``)
        """
        cfg = self.cfg
        ride = self._ride()
        if ride is None:
            return self._summary()
        n = max(2, int(round(cfg.horizon / self.period)))
        nb = int(round(cfg.warm_up / self.period))
        starts = [s for s in range(nb, len(ride.t) - n, n)
                  if ride.t[s] > self._checked_to]
        if starts:
            seg = segments(ride, length_s=cfg.horizon, v_min=cfg.v_min, r=self.r,
                           warm_up_s=cfg.warm_up, starts=starts)
            if len(seg):
                y_hat = predict(p, ride, seg, threads=1)
                idx = seg.start[:, None] + np.arange(n)[None, :]
                y = ride.y[idx]
                for j in range(len(seg)):
                    e, ref = [], []
                    for c in ('w_x', 'w_z'):
                        m, h = y[j, :, CH[c]], y_hat[j, :, CH[c]]
                        if not (np.isfinite(m).all() and np.isfinite(h).all()):
                            break
                        e.append(float(np.sum((h - m) ** 2)))
                        ref.append(float(np.sum((m - m[0]) ** 2)))
                    else:
                        self._err.append((float(ride.t[seg.start[j]]), e[0], ref[0], e[1],
                                          ref[1]))
            self._checked_to = float(ride.t[starts[-1]])
        t_now = float(ride.t[-1])
        while self._err and self._err[0][0] < t_now - cfg.window:
            self._err.popleft()
        return self._summary()

    def _summary(self) -> Optional[Mismatch]:
        cfg = self.cfg
        if len(self._err) < cfg.min_stretches:
            return None
        a = np.array(self._err)
        roll = 100.0 * math.sqrt(a[:, 1].sum() / max(a[:, 2].sum(), 1e-12))
        yaw = 100.0 * math.sqrt(a[:, 3].sum() / max(a[:, 4].sum(), 1e-12))
        both = 100.0 * math.sqrt((a[:, 1].sum() + a[:, 3].sum())
                                 / max(a[:, 2].sum() + a[:, 4].sum(), 1e-12))
        return Mismatch(both, roll, yaw, len(a), both >= cfg.warn)
