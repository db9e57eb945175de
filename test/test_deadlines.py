"""moto_sim_node.runtime.deadlines: quantiles against numpy, overruns, behind, levels (no ROS)."""

import math

from moto_sim_node.runtime.deadlines import (DeadlineConfig, DeadlineMonitor, ERROR,
                                             LatencyStats, OK, WARN)
import numpy as np
import pytest


def test_run_quantiles_match_numpy_within_the_bin_width():
    rng = np.random.default_rng(0)
    values = rng.lognormal(mean=math.log(1e-3), sigma=0.7, size=20000)
    stats = LatencyStats(budget=5e-3)
    for v in values:
        stats.add(v)
    assert stats.count == values.size
    assert stats.overruns == int(np.sum(values > 5e-3))
    assert stats.max == pytest.approx(values.max())
    for q in (0.5, 0.9, 0.99):
        np.testing.assert_allclose(stats.quantile(q), np.quantile(values, q), rtol=0.011)
    s = stats.summary()
    assert s['count'] == values.size and s['budget_ms'] == 5.0
    np.testing.assert_allclose(s['p99_ms'], 1e3 * np.quantile(values, 0.99), rtol=0.011)


def test_empty_and_degenerate_values():
    stats = LatencyStats(budget=1e-3)
    assert math.isnan(stats.quantile(0.5))
    assert stats.summary()['median_ms'] is None
    stats.add(-1.0)          # a clock step backwards counts as 0
    stats.add(0.0)
    assert stats.quantile(0.5) == 0.0 and stats.overruns == 0
    with pytest.raises(ValueError):
        stats.quantile(1.5)


@pytest.mark.parametrize('field,value', [('budget', 0.0), ('behind_limit', -1.0),
                                         ('budget', math.inf), ('window', 0), ('warmup', -1)])
def test_config_refuses_bad_values(field, value):
    kwargs = {'budget': 1e-3, 'behind_limit': 0.1}
    kwargs[field] = value
    with pytest.raises(ValueError, match=field):
        DeadlineConfig(**kwargs)


def test_levels_warn_past_budget_error_when_behind_and_reset_per_period():
    mon = DeadlineMonitor(DeadlineConfig(budget=2e-3, behind_limit=0.05, window=10,
                                         warmup=3))
    for _ in range(3):
        mon.step(10.0, behind=10.0)           # warm-up: left out
    for _ in range(20):
        mon.step(1e-3)
    assert mon.condition() == (OK, 'deadlines held') and not mon.fresh
    mon.step(3e-3)
    level, message = mon.condition()
    assert level == WARN and mon.fresh
    assert '1 of 10 steps past the 2 ms budget (max 3.00 ms)' == message
    mon.published(periodic=False)
    assert not mon.fresh                      # said once: not again in this period
    mon.step(1e-3, behind=0.08)
    assert mon.condition()[0] == ERROR and mon.fresh
    assert 'fell behind by 80.0 ms (limit 50 ms)' in mon.condition()[1]
    values = dict(mon.values())
    assert values['run steps'] == '22' and values['run overruns'] == '1'
    assert values['max behind [ms]'] == '80.000'
    mon.published(periodic=True)              # a new period: OK again, run figures kept
    mon.step(1e-3)
    assert mon.condition()[0] == OK
    summary = mon.summary()
    assert summary['count'] == 23 and summary['overruns'] == 1
    assert summary['max_behind_ms'] == 80.0 and summary['behind_limit_ms'] == 50.0
    np.testing.assert_allclose(summary['median_ms'], 1.0, rtol=0.011)
    # a late wake-up without a step (a stalled process, then stale sensors): ERROR too,
    # and no latency sample
    mon.note_behind(0.4)
    assert mon.condition() == (ERROR, 'fell behind by 400.0 ms (limit 50 ms)')
    assert mon.summary()['count'] == 23 and mon.summary()['max_behind_ms'] == 400.0


def test_measure_only_stays_ok():
    mon = DeadlineMonitor(DeadlineConfig(budget=1e-3, behind_limit=0.01, warmup=0,
                                         enforce=False))
    mon.step(5e-3, behind=1.0)
    assert mon.condition()[0] == OK and not mon.fresh
    assert mon.summary()['overruns'] == 1 and mon.summary()['max_behind_ms'] == 1000.0
