"""bench/bench_memory.py runs on its tiny input."""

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


def test_quick_run_measures_core_and_node():
    """The quick run reports a baseline, the planner core and the planner node above it."""
    out = run_script('bench_memory.py', '--quick')
    values = {}
    for line in out.splitlines():
        cells = [c.strip() for c in line.split('|')[1:-1]]
        if len(cells) == 4 and cells[2].replace('.', '').isdigit():
            values[cells[0].split(',')[0]] = float(cells[2])
    assert set(values) == {'python + numpy (baseline)', 'planner core',
                           'notebook planner node (idle'}
    assert values['planner core'] > values['python + numpy (baseline)']
