"""
The README's first ride and the faults of a real bike, rehearsed on driver_emulator.

Processes as on the bike (moto_sim_node.rehearsal): driver_emulator (pocket bike on its
stand, pushed off at 2 m/s) and controller_node with config/first_ride.yaml (sync latest,
wall clock), armed through moto/arm as bike_operator does. Ground truth decides "up".

- The first ride: disarmed until armed; engages at the push-off; stays up, never faster
  than speed_cap (3 m/s) although the 15 m circle of the file is written around the odom
  origin (anchored at the bike); then the e-stop: stopping, balancing down to the lowest
  balancing speed, and no further ride.
- Faults in one first ride: odometry silent 3 s (degraded on dead reckoning, then straight
  and slow, re-joined: stays up), then the IMU frozen (ERROR naming it: the stop).
"""

import math

from moto_sim_node.rehearsal import Case, FAULT_AT, ride
import pytest

#: the processes it starts run against the wall clock (conftest: realtime)
pytestmark = pytest.mark.realtime


def test_first_ride_holds_the_speed_cap_and_the_estop_stops_it(tmp_path):
    r = ride(Case('first ride, then the e-stop', estop=True, duration=FAULT_AT + 5.0,
                  circle=False), tmp_path)
    log = (tmp_path / 'controller.log').read_text()
    assert r.armed == 'armed', log
    assert r.up, (r.said, log)
    assert r.v_max <= 3.0 + 0.05, (r.v_max, log)          # speed_cap of first_ride.yaml
    assert r.states[:2] == ['armed', 'engaged'], r.states
    assert 'reference anchored at the bike' in log
    assert r.first('state engaged -> stopping: e-stop') is not None, r.said
    assert r.first(r'\(steering held') is None
    assert math.degrees(r.roll_max) < 30.0


def test_odometry_dropout_degrades_and_a_frozen_imu_stops(tmp_path):
    faults = ('[{kind: dropout, topic: odom, at: 4.0, duration: 3.0}, '
              '{kind: freeze, topic: imu, at: 9.0, duration: 1.0}]')
    r = ride(Case('odometry, then the IMU', faults=faults, duration=12.5, circle=False),
             tmp_path)
    log = (tmp_path / 'controller.log').read_text()
    degraded = r.first(r'-> degraded: odometry lost: balancing, dead reckoning')
    assert degraded is not None and degraded[0] < 0.6, (r.said, log)
    assert r.first('straight and slow') is not None, r.said
    assert r.first('re-joined the reference') is not None, r.said
    frozen = r.first(r'imu/data frozen')
    assert frozen is not None, r.said
    assert 4.9 < frozen[0] < 5.3, frozen              # 5 s after the odometry's fault
    assert r.first(r'-> stopping: imu/data frozen') is not None, r.said
    # the bike stayed up through the odometry loss: no fall before the IMU froze
    falls = r.first('fallen')
    assert falls is None or falls[0] > 5.0, (falls, log)


def test_the_identification_ride_rides_on_the_emulator(tmp_path):
    """config/identification_ride.yaml on the drivers: armed, engaged, excited, up, capped."""
    import yaml
    from moto_sim_node.rehearsal import REPO
    cfg = yaml.safe_load((REPO / 'config' / 'identification_ride.yaml').read_text())
    cfg = cfg['/**']['ros__parameters']
    over = {k: cfg[k] for k in ('reference', 'path_v_max', 'speed_cap', 'excitation',
                                'excitation_speed_step')}
    over['reference'] = f'"{over["reference"]}"'
    r = ride(Case('the excitation ride', duration=20.0, circle=False), tmp_path, over)
    log = (tmp_path / 'controller.log').read_text()
    assert r.armed == 'armed', log
    assert r.up, (r.said, log)
    assert r.states[:2] == ['armed', 'engaged'], r.states
    assert 'identification excitation: 0.40 rad/s RMS steering' in log
    assert r.v_max <= cfg['speed_cap'] + 0.05, r.v_max
