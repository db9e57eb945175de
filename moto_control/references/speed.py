"""
Speed profiles ``v(s)`` along a path in arc length (:class:`SpeedProfile`).

:class:`ConstantSpeed`, :class:`SinusoidalSpeed` and :class:`CurvatureSpeed` (plateaus
``v_i = sqrt(a_lat_max / |kappa|_max)`` over each turn, joined to ``v_max`` by smoothstep
ramps of v^2 long enough for ``a_long_max``; :func:`curvature_speed` builds it). A C^3
speed profile gives a C^4 trajectory (:mod:`~moto_control.references.path_trajectory`).
"""

import abc
import bisect
from dataclasses import dataclass
from functools import cached_property
import math
from typing import Tuple

import numpy as np

from .base import smoothstep7
from .paths import ArcLengthPath
from ..errors import TrajectoryError

__all__ = ['SpeedProfile', 'ConstantSpeed', 'SinusoidalSpeed', 'CurvatureSpeed', 'curvature_speed']


class SpeedProfile(abc.ABC):
    """Speed along a path, ``v(s)`` with three derivatives in s (C^3 gives a C^4 trajectory)."""

    @abc.abstractmethod
    def at(self, s: float) -> Tuple[float, float, float, float]:
        """Return ``(v, dv/ds, d2v/ds2, d3v/ds3)`` at ``s`` [m] (units m/s, 1/s, ...)."""

    def speed(self, s: float) -> float:
        """Return ``v`` at ``s`` [m/s]: ``at(s)[0]`` (a profile may compute it alone)."""
        return self.at(s)[0]


@dataclass(frozen=True)
class ConstantSpeed(SpeedProfile):
    """Constant speed [m/s]."""

    v: float

    def at(self, s: float) -> Tuple[float, float, float, float]:
        """Return ``(v, 0, 0, 0)``."""
        return self.v, 0.0, 0.0, 0.0


@dataclass(frozen=True)
class SinusoidalSpeed(SpeedProfile):
    """``v(s) = v_mean + amplitude sin(2 pi s / wavelength + phase)``."""

    v_mean: float       #: mean speed [m/s]
    amplitude: float    #: amplitude [m/s]
    wavelength: float   #: wavelength along the path [m]
    phase: float = 0.0  #: phase [rad]

    def at(self, s: float) -> Tuple[float, float, float, float]:
        """Return ``(v, v', v'', v''')`` at ``s`` [m]."""
        k = 2.0 * math.pi / self.wavelength
        a = k * s + self.phase
        sa, ca = math.sin(a), math.cos(a)
        A = self.amplitude
        return self.v_mean + A * sa, A * k * ca, -A * k * k * sa, -A * k ** 3 * ca


@dataclass(frozen=True)
class CurvatureSpeed(SpeedProfile):
    """
    Speed from ``w = v^2 = v_max^2 - sum_i dw_i B_i(s)``, with smoothstep plateaus B_i.

    ``bumps`` holds ``(a, b, L_r, dw)``: the plateau [a, b] (the turn), the ramp length
    before and after it, and the drop of v^2. Ramping v^2 rather than v bounds the
    longitudinal acceleration ``a = w_s / 2`` by ``35 dw / (32 L_r)``. Built by
    :func:`curvature_speed`.
    """

    v_max: float
    bumps: Tuple[Tuple[float, float, float, float], ...]
    length: float
    closed: bool

    @cached_property
    def _flat(self):
        shifts = (0.0, -self.length, self.length) if self.closed else (0.0,)
        return tuple((a - lr + sh, b + lr + sh, a + sh, b + sh, lr, dw)
                     for a, b, lr, dw in self.bumps for sh in shifts)

    @cached_property
    def _active(self):
        """
        Return ``(breaks, active)``: the sorted ends of the bumps of :attr:`_flat`.

        ``active[j]`` holds the bumps active on the open interval ``(breaks[j],
        breaks[j + 1])``, in their :attr:`_flat` order (so that :meth:`at` sums the same
        terms in the same order as a pass over all of them).
        """
        breaks = sorted({e for lo, hi, *_ in self._flat for e in (lo, hi)})
        active = []
        for j in range(len(breaks) - 1):
            mid = 0.5 * (breaks[j] + breaks[j + 1])
            active.append(tuple(f for f in self._flat if f[0] < mid < f[1]))
        return breaks, tuple(active)

    def _bumps_at(self, s: float) -> tuple:
        """Return the bumps with ``lo < s < hi``, in :attr:`_flat` order."""
        breaks, active = self._active
        j = bisect.bisect_right(breaks, s) - 1
        if j < 0 or s > breaks[-1]:
            return ()
        if s == breaks[j]:
            return tuple(f for f in self._flat if f[0] < s < f[1])
        return active[j]

    def speed(self, s: float) -> float:
        """Return ``v`` at ``s`` [m/s]: ``at(s)[0]`` by the same operations, v alone."""
        w = self.v_max ** 2
        for lo, hi, a, b, lr, dw in self._bumps_at(s):
            if lo < s < hi:
                if s < a:
                    u = (s - lo) / lr
                elif s <= b:
                    w -= dw * 1.0
                    continue
                else:
                    u = (hi - s) / lr
                if u <= 0.0:                 # S of smoothstep7, as it computes it
                    w -= dw * 0.0
                elif u >= 1.0:
                    w -= dw * 1.0
                else:
                    u2 = u * u
                    w -= dw * (u2 * u2 * (35.0 - 84.0 * u + 70.0 * u2 - 20.0 * u2 * u))
        return math.sqrt(w)

    def at(self, s: float) -> Tuple[float, float, float, float]:
        """Return ``(v, v', v'', v''')`` at ``s`` [m]."""
        w, w1, w2, w3 = self.v_max ** 2, 0.0, 0.0, 0.0
        for lo, hi, a, b, lr, dw in self._bumps_at(s):
            if lo < s < hi:
                if s < a:
                    S0, S1, S2, S3, _ = smoothstep7((s - lo) / lr)
                    sg = 1.0
                elif s <= b:
                    S0, S1, S2, S3, sg = 1.0, 0.0, 0.0, 0.0, 1.0
                else:
                    S0, S1, S2, S3, _ = smoothstep7((hi - s) / lr)
                    sg = -1.0
                w -= dw * S0
                w1 -= sg * dw * S1 / lr
                w2 -= dw * S2 / lr ** 2
                w3 -= sg * dw * S3 / lr ** 3
        v = math.sqrt(w)
        v1 = 0.5 * w1 / v
        v2 = (0.5 * w2 - v1 * v1) / v
        v3 = (0.5 * w3 - 3.0 * v1 * v2) / v
        return v, v1, v2, v3


def curvature_speed(path: ArcLengthPath, v_max: float, a_lat_max: float,
                    a_long_max: float, v_min: float = 2.0, step: float = 0.25) -> CurvatureSpeed:
    """
    Build a curvature-dependent speed: ``v <= sqrt(a_lat_max/|kappa|)``, ``|a_long| <= max``.

    Each stretch where ``sqrt(a_lat_max/|kappa|) < v_max`` gets a plateau at the lowest
    such speed (clipped to ``v_min``); v^2 ramps to ``v_max^2`` over
    ``35 (v_max^2 - v_i^2) / (32 a_long_max)`` (the smoothstep's peak slope is 35/16), and
    bumps whose ramps would overlap are merged into one plateau at the lower speed.

    :param path: the path
    :param v_max: speed on straights [m/s]
    :param a_lat_max: lateral acceleration limit [m/s^2]
    :param a_long_max: longitudinal acceleration limit [m/s^2]
    :param v_min: floor of the plateau speeds [m/s]
    :param step: curvature sampling step [m]
    """
    if not (v_max > 0.0 and a_lat_max > 0.0 and a_long_max > 0.0 and 0.0 < v_min <= v_max):
        raise TrajectoryError('curvature_speed: need v_max >= v_min > 0 and positive limits')
    L = path.length
    ss = np.arange(0.0, L, step)
    kap = np.array([abs(path.curvature(s)) for s in ss])
    v_req = np.where(kap > 0.0, np.sqrt(a_lat_max / np.maximum(kap, 1e-12)), np.inf)
    slow = v_req < v_max
    regions = []
    i = 0
    while i < len(ss):
        if slow[i]:
            j = i
            while j + 1 < len(ss) and slow[j + 1]:
                j += 1
            regions.append([ss[i] - step, ss[j] + step, max(v_min, float(v_req[i:j + 1].min()))])
            i = j + 1
        else:
            i += 1
    if path.closed and len(regions) > 1 and regions[0][0] <= 0.0 and regions[-1][1] >= L - step:
        first = regions.pop(0)
        regions[-1] = [regions[-1][0], first[1] + L, min(first[2], regions[-1][2])]

    def ramp(vp):
        return 35.0 * (v_max ** 2 - vp ** 2) / (32.0 * a_long_max)

    merged = True
    while merged and len(regions) > 1:
        merged = False
        out = [regions[0]]
        for reg in regions[1:]:
            prev = out[-1]
            if prev[1] + ramp(prev[2]) > reg[0] - ramp(reg[2]):
                out[-1] = [prev[0], reg[1], min(prev[2], reg[2])]
                merged = True
            else:
                out.append(reg)
        if path.closed and len(out) > 1:
            a, b = out[-1], out[0]
            if a[1] + ramp(a[2]) > b[0] + L - ramp(b[2]):
                out[0] = [a[0] - L, b[1], min(a[2], b[2])]
                out.pop()
                merged = True
        regions = out
    bumps = tuple((float(a), float(b), ramp(vp), v_max ** 2 - vp ** 2)
                  for a, b, vp in regions)
    if path.closed:
        for a, b, lr, _ in bumps:
            if (b + lr) - (a - lr) >= L:
                raise TrajectoryError('curvature_speed: the track is too short for the '
                                      'acceleration limit; lower v_max or raise a_long_max')
    return CurvatureSpeed(float(v_max), bumps, float(L), bool(path.closed))
