"""
Realtime-mode command latency: from a sensor sample to the command that answers it.

Runs ``sim_node`` (realtime, 100 Hz) and ``controller_node`` (eq. 68 path following) as two
processes, and a probe node in this process that subscribes to ``/imu/data`` and
``/moto/command``. For each sample stamp k the probe records the wall time at which the IMU
sample with stamp k arrived and the wall time at which the command stamped k arrived (one
clock, one process); the latency is their difference. (The stamps are sim time, which starts
at 0, so they cannot be compared with the wall clock directly.) The controller answers once all
three sensor messages of a sample are in, so this includes the wait for the last of them.

Run: ``.venv/bin/python bench/bench_latency.py [--seconds 30]``. Prints figures only.
"""

import argparse
import os
import signal
import statistics
import subprocess
import sys
import time

from moto_sim_node.runtime.qos import COMMAND_QOS, SENSOR_QOS
import rclpy
from sensor_msgs.msg import Imu, JointState


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def main() -> int:
    """Print the latency figures."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--seconds', type=float, default=30.0, help='wall time to measure [s]')
    a = ap.parse_args()
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    sim = subprocess.Popen([sys.executable, '-m', 'moto_sim_node.sim_node', '--ros-args', '-p',
                            'mode:=realtime', '-p', 'x0:=0.0', '-p', 'y0:=40.0', '-p',
                            'v0:=0.1'], env=env, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    ctl = subprocess.Popen([sys.executable, '-m', 'moto_sim_node.controller_node',
                            '--ros-args', '-p', 'use_sim_time:=true', '-p', 'reference:=eq68'],
                           env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node('latency_probe')
    t_imu = {}
    rx_lat = []

    def on_imu(msg):
        t_imu[_stamp(msg)] = time.monotonic_ns()

    def on_cmd(msg):
        now_mono = time.monotonic_ns()
        k = _stamp(msg)
        if k in t_imu:
            rx_lat.append((now_mono - t_imu.pop(k)) * 1e-6)

    node.create_subscription(Imu, '/imu/data', on_imu, SENSOR_QOS)
    node.create_subscription(JointState, '/moto/command', on_cmd, COMMAND_QOS)
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < a.seconds + 10.0:
            rclpy.spin_once(node, timeout_sec=0.05)
            if len(rx_lat) > 300 and time.monotonic() - t0 > a.seconds:
                break
    finally:
        for p in (ctl, sim):
            p.send_signal(signal.SIGINT)
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
        node.destroy_node()
        rclpy.try_shutdown()
    if len(rx_lat) < 50:
        print(f'latency: only {len(rx_lat)} answered samples; is the controller running?')
        return 1
    rx = sorted(rx_lat[100:])       # skip the start (compilation, discovery)
    p99 = rx[int(0.99 * (len(rx) - 1))]
    load = os.getloadavg()[0]
    print(f'realtime 100 Hz, {len(rx)} samples: IMU receipt -> command receipt median '
          f'{statistics.median(rx):.2f} ms, p99 {p99:.2f} ms, max {rx[-1]:.2f} ms '
          f'(goal p99 <= 2 ms; load average {load:.1f} on {os.cpu_count()} cores)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
