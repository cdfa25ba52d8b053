"""bench/bench_peers.py runs on its tiny input."""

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


def test_quick_run_scores_every_planner():
    """Every planner appears in the shipped and random tables, with target lines."""
    out = run_script('bench_peers.py', '--quick')
    for name in ('ours (escape velocity)', 'pink (CBF, DAQP)', 'NEO (rtb + qpsolvers, DAQP)',
                 'floor (plain pseudo-inverse)'):
        assert out.count(f'| {name} |') == 2, name
    assert '- step p50' in out
