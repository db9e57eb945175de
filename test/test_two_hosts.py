"""
Two hosts: the plant in one network namespace, the controller in another, over a veth pair.

The test creates two network namespaces and a veth pair between them, with the addresses
10.231.<n>.1/24 and .2/24 inside them only (and a multicast route, for SPDP discovery);
nothing is added to the machine's own namespace. ``driver_emulator`` runs in the first,
``controller_node sync:=latest`` and a probe in the second, with ordinary DDS discovery
(``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``, no static peers) and Fast DDS on UDPv4 only
(``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``: otherwise the two processes, on one kernel, could
talk through shared memory and the veth would carry nothing). The loop closes when the
emulator applies the controller's commands; the probe reads the emulator's diagnostics
across the link: ``command_age`` is the sensor -> command round trip (stamp of the IMU
sample in namespace A -> controller in B -> command back in A; same kernel clock). The veth
counters show the traffic went through it. The namespaces are deleted in ``finally``.

Skipped (with the reason) when not root or without ``ip``, or when ``ip netns add`` is
refused (a container without CAP_SYS_ADMIN).
"""

import json
import os
import shutil
import subprocess
import sys

from helpers.ros import executable_module, param_args, REPO, ros_env
from moto_sim_node.logic.scenario import load_scenario
import pytest

#: the processes it starts run against the wall clock (conftest: realtime)
pytestmark = pytest.mark.realtime

TIMEOUT = 45.0
PROBE = r"""
import json, sys, time
import rclpy
from diagnostic_msgs.msg import DiagnosticArray

rclpy.init()
node = rclpy.create_node('two_host_probe')
last = {}
def cb(msg):
    for st in msg.status:
        if st.name == 'driver_emulator: drivers':
            last.clear()
            last.update({kv.key: kv.value for kv in st.values}, message=st.message)
node.create_subscription(DiagnosticArray, 'diagnostics', cb, 100)
end = time.monotonic() + float(sys.argv[1])
while time.monotonic() < end and int(last.get('commands_applied', 0)) < 300:
    rclpy.spin_once(node, timeout_sec=0.1)
print(json.dumps(last), flush=True)
"""


def _ip(*args, check=True):
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check,
                          timeout=20)


def _env():
    env = ros_env()
    env.pop('ROS_STATIC_PEERS', None)
    env.pop('ROS_LOCALHOST_ONLY', None)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'      # ordinary discovery, not localhost
    env['FASTDDS_BUILTIN_TRANSPORTS'] = 'UDPv4'          # through the veth, not /dev/shm
    return env


def _in_ns(ns, args, log):
    return subprocess.Popen(['ip', 'netns', 'exec', ns, *args], cwd=REPO, env=_env(),
                            stdout=open(log, 'w') if log else subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)


def _kill(proc):
    for sig in (2, 9):
        try:
            os.killpg(proc.pid, sig)
            proc.wait(timeout=10)
            return
        except ProcessLookupError:
            return
        except subprocess.TimeoutExpired:
            continue


def _tx_bytes(ns, dev):
    out = _ip('-n', ns, '-j', '-s', 'link', 'show', dev).stdout
    return int(json.loads(out)[0]['stats64']['tx']['bytes'])


@pytest.fixture
def two_hosts():
    """Namespaces A and B joined by a veth pair; removed afterwards."""
    if os.geteuid() != 0:
        pytest.skip('network namespaces need root')
    if shutil.which('ip') is None:
        pytest.skip('no ip command (iproute2)')
    n = os.getpid() % 200 + 20
    a, b = f'moto_plant_{os.getpid()}', f'moto_ctrl_{os.getpid()}'
    va, vb = f'mpa{os.getpid() % 100000}', f'mpb{os.getpid() % 100000}'
    made = []
    try:
        for ns in (a, b):
            r = _ip('netns', 'add', ns, check=False)
            if r.returncode != 0:
                pytest.skip(f'ip netns add refused: {r.stderr.strip()}')
            made.append(ns)
        _ip('link', 'add', va, 'type', 'veth', 'peer', 'name', vb)
        _ip('link', 'set', va, 'netns', a)
        _ip('link', 'set', vb, 'netns', b)
        for ns, dev, host in ((a, va, 1), (b, vb, 2)):
            _ip('-n', ns, 'addr', 'add', f'10.231.{n}.{host}/24', 'dev', dev)
            _ip('-n', ns, 'link', 'set', 'lo', 'up')
            _ip('-n', ns, 'link', 'set', dev, 'up')
            _ip('-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', dev)
        yield a, b, va
    finally:
        for ns in made:
            _ip('netns', 'del', ns, check=False)


def test_plant_and_controller_on_two_hosts_close_the_loop(two_hosts, tmp_path):
    """Emulator in A, controller in B: commands applied in A; the round trip measured."""
    a, b, va = two_hosts
    sc = load_scenario('pocket_figure8')
    ctrl = dict(sc.controller_parameters, sync='latest', use_sim_time=False,
                stale_timeout=0.25)
    emu = {k: v for k, v in sc.sim_parameters.items()
           if k in ('params_file', 'x0', 'y0', 'yaw0', 'v0', 'curvature0', 'seed')}
    emu.update(sensor_latency=0.0, sensor_jitter=0.0, command_latency=0.0,
               command_jitter=0.0, drop_probability=0.0)
    py = sys.executable
    procs = []
    try:
        procs.append(_in_ns(b, [py, '-m', executable_module('controller_node'), '--ros-args',
                                *param_args(ctrl)], tmp_path / 'controller.log'))
        procs.append(_in_ns(a, [py, '-m', executable_module('driver_emulator'), '--ros-args',
                                *param_args(emu)], tmp_path / 'emulator.log'))
        tx0 = _tx_bytes(a, va)
        probe = _in_ns(b, [py, '-c', PROBE, str(TIMEOUT)], None)
        procs.append(probe)
        out, _ = probe.communicate(timeout=TIMEOUT + 30)
        logs = {p: (tmp_path / p).read_text() for p in ('controller.log', 'emulator.log')}
        status = json.loads(out.strip().splitlines()[-1]) if out.strip() else {}
        assert int(status.get('commands_applied', 0)) >= 300, (out, logs)
        assert 'on the stand' not in status['message']
        age_median = float(status['command_age_median [s]'])
        age_p99 = float(status['command_age_p99 [s]'])
        print(f'two hosts: sensor -> command round trip median {age_median * 1e3:.2f} ms, '
              f'p99 {age_p99 * 1e3:.2f} ms, max {float(status["command_age_max [s]"]) * 1e3:.2f}'
              ' ms (controller at 100 Hz: up to 10 ms of it is the wait for its tick)')
        assert 0.0 < age_median < 0.5, status
        assert _tx_bytes(a, va) - tx0 > 100_000       # the sensor stream went over the veth
    finally:
        for p in procs:
            _kill(p)
