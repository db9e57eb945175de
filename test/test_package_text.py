"""
The package's text cites papers and shipped documents, not its development history.

Every tracked file (``git ls-files``) except docs/design/ (where the history belongs), vendor/
and this file is searched for names a user of the package does not have: the working names of
the papers ("seed 002", "seed 000", the seed notes), the unshipped contract ("../shared",
"INTERFACE.md"), issue numbers, development sessions and rounds, and "the brief". Each hit is
reported as ``file:line: text``. Cite the papers as README.md's References do (Yi and Zhang;
Nehaoua et al. 2013), the contract as docs/interface.md and the errata as docs/errata.md.

Not hits: the random-number seed (``seed: 1``, ``--seed``, ``seed=0``, "seeds 1-2"), links to
docs/interface.md, and ``scope='session'`` fixtures.
"""

from pathlib import Path
import re
import subprocess

import pytest

REPO = Path(__file__).resolve().parent.parent
SELF = Path(__file__).resolve().relative_to(REPO).as_posix()
EXCLUDED = ('docs/design/', 'vendor/')

#: (what it is, pattern); matched case-insensitively unless the pattern says otherwise
PATTERNS = [
    ('a paper by its seed number', r'\bseed[ _-]?0\d\d\b'),
    ('the seed notes', r'\bseed[ _-]notes?\b'),
    ("a paper as 'the seed'", r"\bthe seed's\b|\bas the seed\b"),
    ('the unshipped shared directory', r'\.\./shared\b|\bshared/(?:seed|INTERFACE)'),
    ('the unshipped INTERFACE.md', r'(?-i:INTERFACE\.md)'),
    ('an issue number', r'\bissues? ?#?\d+'),
    ('a development session', r'\bsessions?\b'),
    ('a development round', r'\brounds? \d+\b'),
    ("'the brief'", r'\bthe brief\b'),
]
_COMPILED = [(what, re.compile(pat, re.IGNORECASE)) for what, pat in PATTERNS]
#: code uses of the word, not prose
_SESSION_CODE = re.compile(r'scope\s*=\s*[\x22\x27]session[\x22\x27]')     # quoted


def problems_in_line(line):
    """Return what the line names that a user of the package does not have (empty: nothing)."""
    found = []
    for what, rx in _COMPILED:
        if what == 'a development session':
            line_checked = _SESSION_CODE.sub('', line)
        else:
            line_checked = line
        if rx.search(line_checked):
            found.append(what)
    return found


def _tracked_files():
    try:
        out = subprocess.run(['git', 'ls-files', '-z'], cwd=REPO, capture_output=True,
                             check=True, timeout=60).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip('not a git checkout: no tracked files to check')
    names = [n for n in out.decode('utf-8', 'surrogateescape').split('\0') if n]
    return [n for n in names if n != SELF and not n.startswith(EXCLUDED)]


def test_no_seed_files_issues_or_sessions_in_the_package():
    """No tracked file outside docs/design/ names seed files, issues or sessions."""
    hits = []
    for name in _tracked_files():
        path = REPO / name
        if not path.is_file():                   # deleted in the work tree, not yet committed
            continue
        data = path.read_bytes()
        if b'\0' in data:                        # binary
            continue
        for number, line in enumerate(data.decode('utf-8', 'replace').splitlines(), 1):
            for what in problems_in_line(line):
                hits.append(f'{name}:{number}: {what}: {line.strip()[:120]}')
    assert not hits, ('the package names what its users do not have (cite the papers, '
                      'docs/interface.md, docs/errata.md):\n' + '\n'.join(hits))


@pytest.mark.parametrize('line', [
    'Scenario (seed 002, Sec. 5.4): eq. (68) path following',
    '# Seed 000 Sec. 5 experiments',
    'Derive the seed-002 equations of motion',
    '(reading in seed-notes)',
    'camber stiffness (shared/seed-notes.md)',
    "Geometry is the seed's Table 1",
    'numbers give the mirrored curve (../shared/INTERFACE.md)',
    'yaw rate > 0 (INTERFACE.md).',
    'Benchmark the envelope (issue 8): a suite.',
    'in the fault of issue 10, case 1',
    'see Issue #12',
    'as the previous session found',
    'measured in round 3',
    'The example of the brief and the module docstring.',
])
def test_history_is_found(line):
    """Each kind of name the package must not use is found."""
    assert problems_in_line(line)


@pytest.mark.parametrize('line', [
    'seed: 1',
    "    ap.add_argument('--seed', type=int, default=0)",
    'sensors = SensorModel(params, noise, seed=0)',
    '(0.27-0.28 m with noise, seeds 1-2, 60 s)',
    '| `seed` | 0 | [0, 2^31 - 1] | no | noise seed |',
    'a function of the seed only; reset restarts it',
    'The topic contract of [the interface contract](docs/interface.md).',
    'signs and frames ([interface.md](interface.md); REP 103/105/145)',
    "@pytest.fixture(scope='session')",
    'subprocess.Popen(cmd, start_new_session=True)',
    'Yi and Zhang, Sec. 5.4; Nehaoua et al. (2013), Table 3',
    'rounded to 3 decimals, round(x, 3)',
])
def test_legitimate_text_is_not_flagged(line):
    """The random seed, docs/interface.md links and code uses of 'session' are no hits."""
    assert problems_in_line(line) == []
