"""
Lint under ament's rules: flake8 as ament_flake8 runs it, pydocstyle as ament_pep257 does.

Both read their configuration from setup.cfg (``[flake8]``: ament_flake8.ini of Jazzy's
ament_lint, with ament_flake8's plugins installed; ``[pydocstyle]``: the "ament" convention).
Every problem is printed with its file and line.
"""

from pathlib import Path
import subprocess
import sys

REPO = Path(__file__).resolve().parent.parent
LINT_PATHS = [p for p in ('moto_dynamics', 'moto_control', 'moto_sim_node', 'test', 'bench',
                          'tools', 'launch', 'setup.py') if (REPO / p).exists()]


def _run(tool):
    result = subprocess.run([sys.executable, '-m', tool, '--config=setup.cfg', *LINT_PATHS],
                            cwd=REPO, capture_output=True, text=True, timeout=300)
    print(result.stdout)
    print(result.stderr)
    return result


def test_flake8():
    result = _run('flake8')
    assert result.returncode == 0, f'flake8 found problems:\n{result.stdout}{result.stderr}'


def test_pep257():
    result = _run('pydocstyle')
    assert result.returncode == 0, f'pydocstyle found problems:\n{result.stdout}{result.stderr}'
