"""bench/bench_step_cost.py runs on its tiny input."""

import os
import subprocess
import sys
from pathlib import Path

BENCH_DIR = Path(__file__).resolve().parents[1] / 'bench'


def run_script(name: str, *args: str, timeout_s: float = 240.0) -> str:
    """stdout of `python bench/<name> args...` as a user runs it; fails on a non-zero exit."""
    done = subprocess.run([sys.executable, str(BENCH_DIR / name), *args], env=os.environ,
                          capture_output=True, text=True, timeout=timeout_s)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def test_quick_run_prints_step_table_and_profile():
    """The quick run prints the step table with the 10-obstacle row and its target verdicts."""
    out = run_script('bench_step_cost.py', '--quick')
    assert '### Planner step cost' in out
    assert '| 7-DOF, 10 obstacles | 10 |' in out
    assert 'numpy.linalg.pinv (3x7)' in out
    assert ('p50 met' in out) or ('Profile of one replay' in out)
