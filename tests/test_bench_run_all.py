"""bench/run_all.py writes a results document."""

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


def test_quick_step_section_written(tmp_path):
    """A quick run of one section writes the machine, versions and that section."""
    out_path = tmp_path / 'RESULTS.md'
    run_script('run_all.py', '--quick', '--only', 'step', '--out', str(out_path))
    text = out_path.read_text()
    assert text.startswith('# Benchmark results')
    assert '- CPU: ' in text and 'pin-pink ' in text
    assert '### Planner step cost' in text and '### Peers' not in text
