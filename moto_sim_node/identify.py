"""
``identify``: a bike's Lagrangian parameter set from its own bags, with confidence.

Usage::

    identify BAG [BAG ...] --initial SET --out FILE.yaml [--fix NAME[=VALUE],...]

It reads only what a real bike records (``imu/data``, ``odom``, ``joint_states``,
``moto/command``; never ``ground_truth/*``), estimates the unknowns by output error (the
plant simulated over short segments of the ride with the recorded commands,
:mod:`moto_control.identification.fit`), keeps what the user measured (``m``, ``l``, ``b``,
``r``), prints the table and the held-out fit per channel, and writes a complete parameter
set (loads by path wherever a set does) with its ``_identification`` block, and a plot of the
held-out segments next to it (``FILE.png``). A value the ride did not determine is kept from
``--initial`` (or the ``--fix`` value) and the table says what would determine it.

Exit status: 0 written; 2 bad input in one line (a bag without the topics, too little
excitation, a bad ``--fix``); 130 interrupted.
"""

import math
from pathlib import Path
import sys
import time

from .runtime.cli import ArgumentParser, EXIT_BAD_INPUT, EXIT_INTERRUPTED, quiet_broken_pipe

__all__ = ['main', 'parse_fix']


def parse_fix(text: str, candidates) -> dict:
    """
    Return ``{name: value or None}`` of ``--fix h=0.35,l_t`` (None: keep the initial value).

    :raises ValueError: an unknown name or a value that is not a positive number
    """
    out = {}
    for item in filter(None, (s.strip() for s in text.split(','))):
        name, _, value = item.partition('=')
        name = name.strip()
        if name not in candidates:
            raise ValueError(f'--fix {name}: not an unknown of the fit (one of '
                             f'{", ".join(candidates)})')
        if value.strip():
            try:
                v = float(value)
            except ValueError:
                raise ValueError(f'--fix {name}={value}: not a number') from None
            if not (v > 0.0 and math.isfinite(v)):
                raise ValueError(f'--fix {name}={value}: must be a positive number')
            out[name] = v
        else:
            out[name] = None
    return out


def _parser():
    p = ArgumentParser(
        prog='identify',
        description="Identify a bike's Lagrangian parameter set from its bags (output error "
                    'on the recorded commands; imu/data, odom, joint_states and moto/command '
                    'only). Ride the excitation ride first (config/scenarios/'
                    'pocket_identification.yaml; docs/identification.md).')
    p.add_argument('bags', nargs='+', metavar='BAG', help='bag directories or .mcap files')
    p.add_argument('--initial', required=True, metavar='SET',
                   help='the set to start from: a shipped name (pocket_bike) or a path; its '
                        'm, l, b, r (what you measured) stay')
    p.add_argument('--out', required=True, metavar='FILE.yaml', help='the identified set')
    p.add_argument('--fix', default='', metavar='NAME[=VALUE],...',
                   help='unknowns to hold (the initial value, or VALUE), e.g. h=0.35 from the '
                        'tilt test (default: none)')
    p.add_argument('--namespace', default=None,
                   help="the bike's namespace in the bags (default: the one found)")
    p.add_argument('--segment', type=float, default=0.5, metavar='S',
                   help='segment length of the output-error fit [s] (default 0.5)')
    p.add_argument('--no-plot', action='store_true', help='do not draw FILE.png')
    p.add_argument('--quiet', action='store_true', help='no progress lines')
    return p


def _run(opts) -> int:
    from moto_control.identification.fit import CANDIDATES, fit
    from moto_control.identification.report import (parameter_set, plot_validation, table,
                                                    validation_lines)
    from moto_control.identification.ride import concat_rides, IdentificationError
    from moto_dynamics.errors import MotoDynamicsError
    from moto_dynamics.params import load_params, read_param_file
    import yaml
    from .bag.errors import BagError
    from .bag.ride import read_ride

    def say(line):
        if not opts.quiet:
            print(line, flush=True)

    try:
        fixed_req = parse_fix(opts.fix, CANDIDATES)
        path, mapping = read_param_file(opts.initial)
        initial = load_params(opts.initial)
    except (ValueError, MotoDynamicsError) as err:
        print(f'identify: error: {err}', file=sys.stderr)
        return EXIT_BAD_INPUT
    from moto_control.identification.fit import pendulum_length
    fixed = {k: (v if v is not None else (pendulum_length(initial) if k == 'L'
                                          else float(getattr(initial, k))))
             for k, v in fixed_req.items()}
    out = Path(opts.out).expanduser()
    if out.suffix not in ('.yaml', '.yml'):
        print(f'identify: error: --out {opts.out}: give a .yaml file', file=sys.stderr)
        return EXIT_BAD_INPUT
    t0 = time.monotonic()
    rides = []
    try:
        for bag in opts.bags:
            say(f'identify: reading {bag}')
            rides.append(read_ride(Path(bag).expanduser(), opts.namespace))
        ride = concat_rides(rides)
        say(f'identify: {ride.duration:.0f} s of ride at {1.0 / ride.period:.0f} Hz; fitting '
            f'{", ".join(c for c in CANDIDATES if c not in fixed)} (m, l, b, r kept from '
            f'{path.name})')
        count = [0]

        def progress(line):
            count[0] += 1
            if line.startswith('identify:') or count[0] % 25 == 0:
                say(line if line.startswith('identify:') else
                    f'identify: {line.strip()} ({time.monotonic() - t0:.0f} s)')

        result = fit(initial, ride, fixed, length_s=opts.segment, progress=progress)
    except (BagError, IdentificationError) as err:
        print(f'identify: error: {err}', file=sys.stderr)
        return EXIT_BAD_INPUT
    for line in table(result, fixed):
        print(line)
    for line in validation_lines(result):
        print(line)
    for note in result.notes:
        print(f'note: {note}')
    data = parameter_set(result, mapping, out.stem, [str(b) for b in opts.bags], fixed)
    out.parent.mkdir(parents=True, exist_ok=True)
    header = (f'# Identified by identify from {", ".join(str(b) for b in opts.bags)}\n'
              f'# starting from {path}. Values with determined: false in _identification\n'
              '# are the initial ones: its "why" says what would determine them.\n')
    out.write_text(header + yaml.safe_dump(data, sort_keys=False, width=95))
    print(f'identify: wrote {out} ({result.wall:.0f} s, {result.evaluations} plant runs of the '
          'ride)')
    if not opts.no_plot and result.validation is not None and len(result.validation[0]):
        png = out.with_suffix('.png')
        seg, y_new, y_old = result.validation
        plot_validation(ride, seg, y_new, y_old, png, title=f'identify: {out.name}')
        print(f'identify: wrote {png}')
    return 0


@quiet_broken_pipe
def main(args=None) -> int:
    """Run ``identify``; return the exit code."""
    opts = _parser().parse_args(sys.argv[1:] if args is None else args)
    try:
        return _run(opts)
    except KeyboardInterrupt:
        print('identify: interrupted', file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == '__main__':
    sys.exit(main())
