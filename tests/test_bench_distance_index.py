"""bench/bench_distance_index.py runs on its tiny input."""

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


def test_quick_run_agrees_with_brute_force_and_plots(tmp_path):
    """The pre-selected index agrees exactly with brute force, and the plot is written."""
    plot = tmp_path / 'scaling.png'
    out = run_script('bench_distance_index.py', '--quick', '--plot', str(plot))
    assert plot.stat().st_size > 0
    rows = [line for line in out.splitlines() if '| pre-selected |' in line]
    assert len(rows) == 2
    for row in rows:
        worst_m = float(row.split('|')[-2].split(' m,')[0])
        assert worst_m < 1e-9 and ' 0 safe-flag mismatches' in row
