"""
Benchmark bag_recorder: sustained rate with zero loss, and memory over a realtime run.

Usage::

    python bench/bench_recorder.py [--burst S] [--soak S] [--soak-rate HZ]

Two runs, each a ``bag_recorder`` subprocess recording a publisher subprocess that publishes
the simulator's topic set (/clock, /imu/data, /odom, /joint_states, /ground_truth/odom,
/ground_truth/state with 40 named values, /diagnostics every 100th step), with the QoS of
:mod:`moto_sim_node.runtime.qos` (reliable; KEEP_ALL, diagnostics KEEP_LAST 100):

1. **burst**: the publisher steps as fast as it can for ``--burst`` seconds (default 8). KEEP_ALL
   makes a slow reader hold the writer back, so this is the sustained rate of the pair. It
   prints msgs/s and MB/s as the recorder wrote them (log-time span), and whether the
   recorded counts equal the published ones for every topic.
2. **soak**: ``--soak-rate`` steps per second (default 100 Hz, the control rate) for
   ``--soak`` seconds (default 30; ``--soak 600`` is the 10-minute realtime run of the issue).
   It prints the recorder's RSS at the start and end and its peak (VmHWM): the recorder
   streams to disk, so memory stays flat.

Prints figures only; exits non-zero if a message was lost.
"""

import argparse
import json
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import tempfile
import time

import yaml

REPO = Path(__file__).resolve().parent.parent
GT_NAMES = [f'state_{i} [1]' for i in range(40)]
#: Steps between /diagnostics: sim_node's default is once per second of sim time, 100 steps.
DIAG_EVERY = 100


def _env():
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(
        [str(REPO)] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p])
    env['PYTHONUNBUFFERED'] = '1'
    return env


def _rss_kib(pid, key='VmRSS'):
    try:
        with open(f'/proc/{pid}/status') as f:
            for line in f:
                if line.startswith(key + ':'):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def publisher(mode, seconds, rate):
    """Publish the simulator's topic set; print the published counts as JSON."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from moto_sim_node.runtime.qos import CLOCK_QOS, DIAGNOSTICS_QOS, GROUND_TRUTH_QOS, SENSOR_QOS
    from nav_msgs.msg import Odometry
    import rclpy
    from rclpy.duration import Duration
    from rclpy._rclpy_pybind11 import RCLError
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState

    rclpy.init()
    node = rclpy.create_node('bench_publisher')
    topics = [('/clock', Clock, CLOCK_QOS), ('/imu/data', Imu, SENSOR_QOS),
              ('/odom', Odometry, SENSOR_QOS), ('/joint_states', JointState, SENSOR_QOS),
              ('/ground_truth/odom', Odometry, GROUND_TRUTH_QOS),
              ('/ground_truth/state', JointState, GROUND_TRUTH_QOS)]
    pubs = {t: node.create_publisher(cls, t, q) for t, cls, q in topics}
    diag_pub = node.create_publisher(DiagnosticArray, '/diagnostics', DIAGNOSTICS_QOS)
    everything = [*pubs.values(), diag_pub]
    deadline = time.monotonic() + 30.0
    while any(p.get_subscription_count() < 1 for p in everything):
        if time.monotonic() > deadline:
            print(json.dumps({'error': 'recorder did not subscribe'}), flush=True)
            return 1
        time.sleep(0.05)
    msgs = {'/clock': Clock(), '/imu/data': Imu(), '/odom': Odometry(),
            '/joint_states': JointState(name=['steering', 'front_wheel', 'rear_wheel'],
                                        position=[0.0] * 3, velocity=[0.0] * 3),
            '/ground_truth/odom': Odometry(),
            '/ground_truth/state': JointState(name=GT_NAMES, position=[0.0] * 40)}
    diag = DiagnosticArray(status=[DiagnosticStatus(name='sim_node: plant', message='ok')])
    counts = dict.fromkeys([*pubs, '/diagnostics'], 0)
    retries = 0

    def send(topic, pub, msg):
        nonlocal retries
        while True:
            try:
                pub.publish(msg)
                counts[topic] += 1
                return
            except RCLError:  # KEEP_ALL writer blocked past its max blocking time: retry
                retries += 1

    start = time.monotonic()
    step = 0
    while time.monotonic() - start < seconds:
        if mode == 'paced':
            wait = start + step / rate - time.monotonic()
            if wait > 0:
                time.sleep(wait)
        ns = 1_000_000_000 + step * 10_000_000
        for topic, pub in pubs.items():
            msg = msgs[topic]
            if topic == '/clock':
                msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
            else:
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            send(topic, pub, msg)
        if step % DIAG_EVERY == 0:
            send('/diagnostics', diag_pub, diag)
        step += 1
    elapsed = time.monotonic() - start
    for pub in everything:
        pub.wait_for_all_acked(Duration(seconds=60.0))
    print(json.dumps({'counts': counts, 'elapsed': elapsed, 'retries': retries}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _run(mode, seconds, rate, workdir):
    bag = Path(workdir) / f'bag_{mode}'
    rec = subprocess.Popen([sys.executable, '-m', 'moto_sim_node.bag.recorder', '-o', str(bag),
                            '--status-period', '0'],
                           env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(1.0)
    rss = []
    pub = subprocess.Popen([sys.executable, __file__, '--publisher', mode, str(seconds),
                            str(rate)], env=_env(), stdout=subprocess.PIPE, text=True)
    while pub.poll() is None:
        value = _rss_kib(rec.pid)
        if value:
            rss.append(value)
        time.sleep(0.5)
    out = pub.stdout.read()
    peak = _rss_kib(rec.pid, 'VmHWM')
    rec.send_signal(signal.SIGINT)
    rec.wait(timeout=60)
    result = json.loads(out.strip().splitlines()[-1])
    if 'error' in result:
        raise RuntimeError(result['error'])
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    recorded = {t['topic_metadata']['name']: t['message_count']
                for t in info['topics_with_message_count']}
    lost = {t: n - recorded.get(t, 0) for t, n in result['counts'].items()
            if n != recorded.get(t, 0)}
    total = sum(recorded.get(t, 0) for t in result['counts'])
    size = sum((bag / f).stat().st_size for f in info['relative_file_paths'])
    span = info['duration']['nanoseconds'] / 1e9
    return {'published': sum(result['counts'].values()), 'recorded': total, 'lost': lost,
            'span': span, 'bytes': size, 'retries': result['retries'], 'rss': rss,
            'peak_kib': peak, 'elapsed': result['elapsed']}


def main(argv=None):
    """Run the burst and the soak and print their figures; return 1 if anything was lost."""
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ['--publisher']:
        return publisher(argv[1], float(argv[2]), float(argv[3]))
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--burst', type=float, default=8.0, help='burst duration [s]')
    parser.add_argument('--soak', type=float, default=30.0, help='realtime run duration [s]')
    parser.add_argument('--soak-rate', type=float, default=100.0, help='soak step rate [Hz]')
    opts = parser.parse_args(argv)
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 200)))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    failed = False
    with tempfile.TemporaryDirectory(prefix='bench_recorder_') as workdir:
        burst = _run('burst', opts.burst, 0.0, workdir)
        print(f'recorder burst ({opts.burst:g} s, 7 topics, full rate): '
              f"{burst['recorded'] / burst['span']:.0f} msgs/s, "
              f"{burst['bytes'] / burst['span'] / 1e6:.2f} MB/s, "
              f"{burst['recorded']} of {burst['published']} recorded, lost "
              f"{sum(burst['lost'].values())} {burst['lost'] or ''}, "
              f"publisher retries {burst['retries']}, peak RSS {burst['peak_kib'] / 1024:.0f} MiB")
        soak = _run('paced', opts.soak, opts.soak_rate, workdir)
        rss = soak['rss']
        quarters = ', '.join(f'{rss[min(len(rss) - 1, i * len(rss) // 4)] / 1024:.1f}'
                             for i in range(1, 4))
        print(f'recorder soak ({opts.soak:g} s at {opts.soak_rate:g} Hz x 6 topics + '
              f"diagnostics, {soak['recorded'] / max(soak['span'], 1e-9):.0f} msgs/s): RSS "
              f'start {rss[0] / 1024:.1f} MiB, at 1/4, 1/2, 3/4: {quarters} MiB, end '
              f"{rss[-1] / 1024:.1f} MiB, peak {soak['peak_kib'] / 1024:.1f} MiB; lost "
              f"{sum(soak['lost'].values())}")
        failed = bool(burst['lost'] or soak['lost'])
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
