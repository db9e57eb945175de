"""
The fault table: the first ride and each fault of a real bike, rehearsed on driver_emulator.

Prints ``case | ground truth | max speed | what the controller said (time after the fault)
| its states`` for every case of :data:`moto_sim_node.rehearsal.CASES` (one process pair per
case, on a ROS domain of its own), with the date, commit, machine and load. Usage::

    .venv/bin/python bench/bench_faults.py [CASE ...]
"""

import os
import platform
import random
import subprocess
import sys
import time

from moto_sim_node.rehearsal import main


def _commit() -> str:
    try:
        return subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], capture_output=True,
                              text=True, check=False).stdout.strip() or '?'
    except OSError:
        return '?'


if __name__ == '__main__':
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(201, 230)))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    print(f'bench_faults: {time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}, commit '
          f'{_commit()}, {platform.node()} ({os.cpu_count()} cores), load '
          f'{" ".join(f"{x:.1f}" for x in os.getloadavg())}', flush=True)
    code = main(sys.argv[1:])
    print(f'bench_faults: load at the end {" ".join(f"{x:.1f}" for x in os.getloadavg())}')
    sys.exit(code)
