"""
The plant-stream bookkeeping of the controller, without ROS (``runtime/liveness.py``).

Streams are fed as DDS would deliver them: a sample's header stamp, its arrival on the
steady clock and its writer's publication sequence number. Two writers are told from one
restarted writer; the DDS end of the same logic is case 9 of test_faults.py.
"""

from moto_sim_node.runtime.liveness import (command_age_problem, EPOCH_JUMP, MIX_EPOCH_WINDOW,
                                            MIX_REGRESSIONS, MIX_WINDOW, PlantStreams)
import pytest

NS = 1_000_000_000
DT = 10_000_000                                   # 100 Hz samples [ns]


def _streams():
    return PlantStreams(['/imu/data'], plant_timeout=3.0)


def _feed(streams, samples):
    """Feed ``(stamp_ns, wall_ns, seq)`` samples; return the epoch jumps seen [s]."""
    return [streams.sample(0, k, w, {'publication_sequence_number': q}) for k, w, q in samples]


def test_one_writer_is_never_mixed():
    s = _streams()
    jumps = _feed(s, [(j * DT, j * DT, j + 1) for j in range(500)])
    assert not any(jumps)
    assert s.mixed(500 * DT, lambda topic: 2) == []          # even with a stale second listed


def test_two_writers_in_step_are_mixed_while_both_are_listed():
    # two lockstep sims answered together: a, b, a, b ... their sequence numbers interleave
    s = _streams()
    samples = []
    for j in range(50):
        samples += [(j * DT, j * DT, j + 1), (j * DT, j * DT + 1000, j + 1)]
    _feed(s, samples)
    now = 50 * DT
    assert s.mixed(now, lambda topic: 2) == [('/imu/data', 2)]
    # latched while the graph lists two (one of them may pause), released at one
    assert s.mixed(now + 5 * NS, lambda topic: 2) == [('/imu/data', 2)]
    assert s.mixed(now + 5 * NS, lambda topic: 1) == []
    assert s.mixed(now + 6 * NS, lambda topic: 2) == []      # nothing new interleaved


def test_two_writers_apart_in_time_are_mixed():
    # one sim ran ahead, the other one waits at its own stamp and re-publishes it every 2 s:
    # few sequence regressions, but the plant time jumps back and forth
    s = _streams()
    ahead, behind = 77 * DT, 0
    samples = [(ahead, 0, 78), (behind, NS, 1), (ahead, 3 * NS, 79), (behind, 5 * NS, 2)]
    jumps = _feed(s, samples)
    assert sum(1 for j in jumps if j) >= 2
    assert all(j == 0 or j > EPOCH_JUMP for j in jumps)
    # fewer regressions than the fast criterion needs within its window
    assert max(sum(1 for w in s.regressions[0] if t - MIX_WINDOW * NS <= w <= t)
               for t in range(0, 6 * NS, NS // 10)) < MIX_REGRESSIONS
    assert s.mixed(5 * NS, lambda topic: 2) == [('/imu/data', 2)]
    assert s.mixed(5 * NS, lambda topic: 1) == []            # one publisher: not two plants


def test_a_restarted_plant_is_a_new_epoch_not_two_plants():
    # the plant ran 5 s, was killed and restarted: its new writer starts again at 1 and at
    # time 0, while the graph still lists the dead writer (its lease has not ended)
    s = _streams()
    first = [(j * DT, j * DT, j + 1) for j in range(500)]
    restart = [(j * DT, 7 * NS + j * DT, j + 1) for j in range(500)]
    jumps = _feed(s, first + restart)
    assert sum(1 for j in jumps if j) == 1
    assert jumps[500] == pytest.approx(499 * DT * 1e-9)
    for t in (7 * NS, 9 * NS, 12 * NS):
        assert s.mixed(t, lambda topic: 2) == []
    assert s.epochs == 1


def test_epochs_far_apart_are_not_two_plants():
    # a bag looped every 20 s (one writer restarting its time): one epoch per window
    s = _streams()
    period = 2000                                              # samples per loop
    samples = [((j % period) * DT, j * DT, j + 1) for j in range(3 * period)]
    jumps = _feed(s, samples)
    assert sum(1 for j in jumps if j) == 2
    assert period * DT * 1e-9 > MIX_EPOCH_WINDOW
    assert s.mixed(3 * period * DT, lambda topic: 2) == []


def test_silence_is_measured_on_the_steady_clock():
    s = _streams()
    assert s.silent_for(100 * NS) == 0.0                      # nothing yet: not running
    _feed(s, [(0, NS, 1)])
    assert s.silent_for(3 * NS) == 0.0
    assert s.silent_for(NS + 3 * NS + 1) == pytest.approx(3.0)


@pytest.mark.parametrize('sec, nanosec, now, expected', [
    (1, 0, NS, ''),                                  # the sample just published
    (1, DT, NS, ''),                                 # one period ahead: still this sample
    (1, 2 * DT, NS, 'from the future'),
    (0, 0, NS, 'late'),                              # 1 s behind, max age 0.1 s
    (-1, 0, NS, 'negative stamp'),
])
def test_command_age(sec, nanosec, now, expected):
    problem = command_age_problem(sec, nanosec, now, DT, NS // 10)
    assert (expected in problem) if expected else problem == ''
