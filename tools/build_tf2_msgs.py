#!/usr/bin/env python3
"""
Build ``tf2_msgs`` (``TFMessage`` only) from ``vendor/tf2_msgs`` into a virtualenv.

``tf2_msgs`` has no PyPI wheel for Jazzy. ``make venv`` runs this after pip: it configures
``vendor/tf2_msgs`` with the PyPI ``rosidl`` and ``ament_cmake`` wheels (pinned in
``requirements.txt``) and the machine's cmake and C/C++ compiler, and installs the result into
the venv's prefix, beside the wheels' own message packages (``lib/``, ``share/``,
``lib/python3.X/site-packages``). The vendored ``TFMessage.msg`` is the one of Jazzy, so the
RIHS01 type hash equals Jazzy's (checked after the install, against rosbags' Jazzy type store).

Nothing is done when ``tf2_msgs`` already imports with a type support from outside the prefix
(a full ROS install sourced) or was built into it from the same sources (a digest is kept in
``share/tf2_msgs/.moto-source-sha256``); ``--force`` rebuilds. Exit 0 done or not needed, 1
failed (one line naming the step; the full cmake log is kept in the build directory).

Usage: ``python tools/build_tf2_msgs.py [--prefix PREFIX] [--force] [--keep-build]``
"""

import argparse
import hashlib
import os
from pathlib import Path
import shutil
import subprocess
import sys
import tempfile
import time

__all__ = ['main', 'build', 'available', 'up_to_date', 'source_digest', 'SOURCE',
           'JAZZY_TFMESSAGE_RIHS01']

SOURCE = Path(__file__).resolve().parent.parent / 'vendor' / 'tf2_msgs'
#: RIHS01 of tf2_msgs/msg/TFMessage on Jazzy (what ``ros2 topic info -v /tf`` reports)
JAZZY_TFMESSAGE_RIHS01 = \
    'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'
#: digest of the sources an install was built from, in share/tf2_msgs/
STAMP_NAME = '.moto-source-sha256'

_CHECK = ('import tf2_msgs.msg, rclpy.type_support as t; m = tf2_msgs.msg.TFMessage; '
          't.check_for_type_support(m); print(tf2_msgs.__file__)')


def available(python: str):
    """Return the directory of the tf2_msgs that ``python`` imports with a type support."""
    try:
        res = subprocess.run([python, '-c', _CHECK], capture_output=True, text=True,
                             timeout=120)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if res.returncode != 0 or not res.stdout.strip():
        return None
    return Path(res.stdout.strip().splitlines()[-1]).resolve().parent


def source_digest() -> str:
    """Return the SHA-256 of the vendored sources (a change rebuilds)."""
    h = hashlib.sha256()
    for path in sorted(p for p in SOURCE.rglob('*') if p.is_file()):
        h.update(path.relative_to(SOURCE).as_posix().encode() + b'\0' + path.read_bytes())
    return h.hexdigest()


def up_to_date(prefix: Path, python: str) -> str:
    """Return why no build is needed ('' when one is)."""
    found = available(python)
    if found is None:
        return ''
    if prefix not in found.parents:
        return f'tf2_msgs already available from {found.parent}'
    stamp = prefix / 'share' / 'tf2_msgs' / STAMP_NAME
    if stamp.is_file() and stamp.read_text().strip() == source_digest():
        return 'tf2_msgs already built from these sources'
    return ''


def _run(cmd, cwd: Path, env: dict, log: Path, step: str) -> None:
    """Run one build step, appending its output to ``log``; raise on failure."""
    with log.open('a') as out:
        out.write(f'\n$ {" ".join(str(c) for c in cmd)}\n')
        out.flush()
        res = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, stdout=out,
                             stderr=subprocess.STDOUT)
    if res.returncode != 0:
        tail = log.read_text(errors='replace').strip().splitlines()[-12:]
        raise RuntimeError(f'{step} failed (exit {res.returncode}); log {log}:\n  '
                           + '\n  '.join(tail))


def build(prefix: Path, python: str, build_dir: Path, jobs: int = 2) -> None:
    """
    Configure, build and install vendor/tf2_msgs into ``prefix``.

    :param prefix: install prefix: the venv's ``sys.prefix``, where the ROS wheels live
    :param python: the venv's interpreter (Python and NumPy headers come from it)
    :param build_dir: scratch directory for cmake
    :param jobs: parallel compile jobs
    :raises RuntimeError: a tool is missing or a step failed
    """
    for tool in ('cmake', 'cc', 'c++'):
        if shutil.which(tool) is None:
            raise RuntimeError(f'{tool} not found: building tf2_msgs needs cmake and a C/C++ '
                               'compiler (Debian: apt-get install cmake g++)')
    env = dict(os.environ)
    env['PATH'] = os.pathsep.join([str(Path(python).parent), env.get('PATH', '')])
    ament = [str(prefix)] + [p for p in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep)
                             if p and p != str(prefix)]
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(ament)     # ament_index_get_resources
    env.pop('CMAKE_PREFIX_PATH', None)
    log = build_dir / 'build.log'
    _run(['cmake', '-S', SOURCE, '-B', build_dir, f'-DCMAKE_PREFIX_PATH={prefix}',
          f'-DCMAKE_INSTALL_PREFIX={prefix}', f'-DPython3_EXECUTABLE={python}',
          '-DCMAKE_BUILD_TYPE=Release', '-DBUILD_TESTING=OFF'],
         build_dir, env, log, 'cmake configure')
    _run(['cmake', '--build', build_dir, '-j', str(jobs)], build_dir, env, log, 'cmake build')
    _run(['cmake', '--install', build_dir], build_dir, env, log, 'cmake install')


def installed_hash(prefix: Path) -> str:
    """Return the RIHS01 hash that the installed TFMessage.json declares."""
    import json
    desc = json.loads((prefix / 'share' / 'tf2_msgs' / 'msg' / 'TFMessage.json').read_text())
    return next(h['hash_string'] for h in desc['type_hashes']
                if h['type_name'] == 'tf2_msgs/msg/TFMessage')


def main(argv=None) -> int:
    """Build tf2_msgs into the venv unless it is already there."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--prefix', type=Path, default=Path(sys.prefix),
                    help="install prefix (default: this interpreter's venv)")
    ap.add_argument('--python', default=sys.executable, help="the venv's interpreter")
    ap.add_argument('--force', action='store_true', help='rebuild even if tf2_msgs imports')
    ap.add_argument('--keep-build', action='store_true', help='keep the build directory')
    a = ap.parse_args(argv)
    prefix = a.prefix.resolve()
    why = '' if a.force else up_to_date(prefix, a.python)
    if why:
        print(f'build_tf2_msgs: {why}; nothing to do')
        return 0
    t0 = time.monotonic()
    build_dir = Path(tempfile.mkdtemp(prefix='tf2_msgs-build-'))
    try:
        build(prefix, a.python, build_dir)
        got = installed_hash(prefix)
        if got != JAZZY_TFMESSAGE_RIHS01:
            raise RuntimeError(f"TFMessage type hash {got} is not Jazzy's "
                               f'{JAZZY_TFMESSAGE_RIHS01}')
        if available(a.python) is None:
            raise RuntimeError('installed, but tf2_msgs does not import with a type support')
        (prefix / 'share' / 'tf2_msgs' / STAMP_NAME).write_text(source_digest() + '\n')
    except RuntimeError as exc:
        print(f'build_tf2_msgs: {exc}', file=sys.stderr)
        a.keep_build = True
        return 1
    finally:
        if not a.keep_build:
            shutil.rmtree(build_dir, ignore_errors=True)
    print(f'build_tf2_msgs: tf2_msgs built into {a.prefix} in {time.monotonic() - t0:.1f} s '
          f'({got})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
