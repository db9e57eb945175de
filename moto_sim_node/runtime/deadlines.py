"""
Realtime deadline statistics: latency median, p99, max and overruns; how far a loop is behind.

No ROS imports (the nodes wrap it: :mod:`moto_sim_node.runtime.diagnostics`). A
:class:`DeadlineMonitor` takes one figure per step:

- ``latency`` [s]: the controller's step (receipt of the sample that completes a set →
  command published), the sim's step in lockstep (command received → sample published) or its
  pacing lateness in realtime (sample published − its ideal wall time);
- ``behind`` [s]: how far the loop is behind its schedule (the controller: node-clock age of
  the sample it answers, and in ``sync: latest`` how late its timer woke: the node-clock
  time since the previous wake-up minus the period, which is how a stalled controller
  process sees its own stall; the realtime sim: the samples still due × the wall period).

Levels: OK; WARN when a step since the last report went past ``budget``; ERROR while the loop
is behind by more than ``behind_limit`` (``enforce`` False: figures only, always OK, as for a
lockstep sim). The first ``warmup`` steps (first calls, caches) are left out. Run-wide
quantiles come from a log-spaced histogram (bins 1 % wide from 1 us to 1000 s: O(1) per step,
at most 1 % error); the report period's from the exact values of that period (kept in a list,
at most ``window``).
"""

from dataclasses import dataclass
import math

__all__ = ['DeadlineConfig', 'DeadlineMonitor', 'ERROR', 'LatencyStats', 'OK', 'WARN']

OK, WARN, ERROR = 0, 1, 2

_LO = 1e-6          #: histogram floor [s]
_RATIO = 1.01       #: bin width ratio [1]
_BINS = int(math.ceil(math.log(1e3 / _LO) / math.log(_RATIO))) + 2
_LOG_RATIO = math.log(_RATIO)


@dataclass(frozen=True)
class DeadlineConfig:
    """The budget of one loop."""

    budget: float           #: a step's latency past this is an overrun (WARN) [s]
    behind_limit: float     #: ERROR while the loop is behind by more than this [s]
    window: int = 1000      #: most values kept for the report period's quantiles [1]
    #: first steps left out of every figure (imports, first calls, caches) [1]
    warmup: int = 10
    #: False: figures only, the level stays OK (a lockstep sim has no wall-clock deadline)
    enforce: bool = True

    def __post_init__(self):
        """Refuse a non-positive budget, limit or window."""
        for name in ('budget', 'behind_limit'):
            value = getattr(self, name)
            if not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f'{name} must be > 0 and finite, not {value!r}')
        if self.window < 1:
            raise ValueError(f'window must be >= 1, not {self.window!r}')
        if self.warmup < 0:
            raise ValueError(f'warmup must be >= 0, not {self.warmup!r}')


def _quantile(sorted_values, q):
    """Return the ``q`` quantile of ascending ``sorted_values`` (linear interpolation)."""
    n = len(sorted_values)
    if n == 0:
        return math.nan
    pos = q * (n - 1)
    i = int(pos)
    if i >= n - 1:
        return sorted_values[-1]
    frac = pos - i
    return sorted_values[i] + frac * (sorted_values[i + 1] - sorted_values[i])


class LatencyStats:
    """Latency statistics over a run: count, overruns, max and quantiles (histogram)."""

    def __init__(self, budget: float):
        """
        Start empty.

        :param budget: a value past it counts as an overrun [s]
        """
        self.budget = budget
        self.count = 0
        self.overruns = 0
        self.max = 0.0
        self.total = 0.0
        self._hist = [0] * _BINS

    def add(self, value: float) -> None:
        """Add one latency [s] (negative values count as 0)."""
        value = max(float(value), 0.0)
        self.count += 1
        self.total += value
        if value > self.max:
            self.max = value
        if value > self.budget:
            self.overruns += 1
        if value <= _LO:
            b = 0
        else:
            b = min(int(math.log(value / _LO) / _LOG_RATIO) + 1, _BINS - 1)
        self._hist[b] += 1

    def quantile(self, q: float) -> float:
        """Return the ``q`` quantile [s] (its bin's geometric centre, <= max); NaN if empty."""
        if not 0.0 <= q <= 1.0:
            raise ValueError(f'q must be in [0, 1], not {q!r}')
        if self.count == 0:
            return math.nan
        rank = q * (self.count - 1)
        seen = 0
        for b, n in enumerate(self._hist):
            seen += n
            if seen > rank:
                if b == 0:
                    return min(_LO, self.max)
                centre = _LO * _RATIO ** (b - 0.5)
                return min(centre, self.max)
        return self.max

    def summary(self) -> dict:
        """Return ``count, median_ms, p99_ms, max_ms, mean_ms, overruns, budget_ms``."""
        def ms(v):
            return round(1e3 * v, 4) if math.isfinite(v) else None
        return {'count': self.count, 'median_ms': ms(self.quantile(0.5)),
                'p99_ms': ms(self.quantile(0.99)), 'max_ms': ms(self.max),
                'mean_ms': ms(self.total / self.count) if self.count else None,
                'overruns': self.overruns, 'budget_ms': ms(self.budget)}


class DeadlineMonitor:
    """One loop's deadlines: run-wide :class:`LatencyStats`, the period's values, the level."""

    def __init__(self, config: DeadlineConfig):
        """
        Start a run.

        :param config: budget, behind limit and window
        """
        self.config = config
        self.run = LatencyStats(config.budget)
        self.behind = 0.0           #: latest behind figure [s]
        self.max_behind = 0.0       #: largest behind figure of the run [s]
        self._period = []
        self._period_overruns = 0
        self._period_max = 0.0
        self._period_max_behind = 0.0
        self._published_level = OK
        self._warmup = config.warmup

    def step(self, latency: float, behind: float = 0.0) -> None:
        """Record one step: its latency [s] and how far the loop is behind [s]."""
        if self._warmup:
            self._warmup -= 1
            return
        self.run.add(latency)
        latency = max(float(latency), 0.0)
        if len(self._period) < self.config.window:
            self._period.append(latency)
        if latency > self._period_max:
            self._period_max = latency
        if latency > self.config.budget:
            self._period_overruns += 1
        self.note_behind(behind)

    def note_behind(self, behind: float) -> None:
        """Record how far the loop is behind [s] without a step (e.g. a late timer wake-up)."""
        self.behind = max(float(behind), 0.0)
        self.max_behind = max(self.max_behind, self.behind)
        self._period_max_behind = max(self._period_max_behind, self.behind)

    def condition(self):
        """Return ``(level, message)`` for the current report period."""
        cfg = self.config
        if not cfg.enforce:
            return OK, 'measured (no wall-clock deadline in this mode)'
        if self._period_max_behind > cfg.behind_limit:
            return ERROR, (f'fell behind by {self._period_max_behind * 1e3:.1f} ms (limit '
                           f'{cfg.behind_limit * 1e3:g} ms)')
        if self._period_overruns:
            return WARN, (f'{self._period_overruns} of {len(self._period)} steps past the '
                          f'{cfg.budget * 1e3:g} ms budget (max {self._period_max * 1e3:.2f} '
                          'ms)')
        return OK, 'deadlines held'

    @property
    def level(self) -> int:
        """Return the period's level: OK, WARN or ERROR (cheap, every step)."""
        if not self.config.enforce:
            return OK
        if self._period_max_behind > self.config.behind_limit:
            return ERROR
        return WARN if self._period_overruns else OK

    @property
    def fresh(self) -> bool:
        """Return True when the level rose above the one last published (say it now)."""
        return self.level > self._published_level

    def values(self) -> list:
        """Return ``[(key, text)]`` for a diagnostic status: period and run figures [ms]."""
        values = sorted(self._period)
        run = self.run.summary()

        def fmt(v):
            return 'nan' if v is None or not math.isfinite(v) else f'{v:.3f}'
        return [
            ('period steps', str(len(values))),
            ('period median [ms]', fmt(1e3 * _quantile(values, 0.5))),
            ('period p99 [ms]', fmt(1e3 * _quantile(values, 0.99))),
            ('period max [ms]', fmt(1e3 * self._period_max if values else math.nan)),
            ('period overruns', str(self._period_overruns)),
            ('run steps', str(run['count'])),
            ('run median [ms]', fmt(run['median_ms'])),
            ('run p99 [ms]', fmt(run['p99_ms'])),
            ('run max [ms]', fmt(run['max_ms'])),
            ('run overruns', str(run['overruns'])),
            ('budget [ms]', fmt(1e3 * self.config.budget)),
            ('behind [ms]', fmt(1e3 * self.behind)),
            ('max behind [ms]', fmt(1e3 * self.max_behind)),
            ('behind limit [ms]', fmt(1e3 * self.config.behind_limit)),
        ]

    def published(self, periodic: bool) -> None:
        """Note a publication of :meth:`condition`; a periodic one starts a new period."""
        self._published_level = self.level
        if periodic:
            self._period = []
            self._period_overruns = 0
            self._period_max = 0.0
            self._period_max_behind = 0.0
            self._published_level = OK

    def summary(self) -> dict:
        """Return the run's figures for ``summary.json``."""
        out = self.run.summary()
        out['max_behind_ms'] = round(1e3 * self.max_behind, 4)
        out['behind_limit_ms'] = round(1e3 * self.config.behind_limit, 4)
        return out
