"""bench/bench_graph.py runs on its tiny input (one demo run through the node graph)."""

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


def test_quick_run_reports_one_factor():
    """One row for the single factor of the quick run, and the sustained-factor line."""
    out = run_script('bench_graph.py', '--quick', timeout_s=400.0)
    assert '| 20 |' in out
    assert 'Highest sustained real-time factor tried:' in out
