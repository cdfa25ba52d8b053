"""How much memory do the planner and the whole graph need? (issue 5, item 5)

Run: `source env.sh && python bench/bench_memory.py [--quick]`

Peak resident set size (VmHWM, from /proc) of: the planner core running paper_fig4 offline (a
child process, `runner.run_scenario`); the notebook planner node started as `ros2 run` starts it;
the whole graph started by the bring-up (every process of its tree, summed, and the largest one).
A bare `python -c 'import numpy'` child is the baseline measured in the same run.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
from bench_common import SCENARIO_DIR, markdown_table

# VmHWM of the child itself: ru_maxrss would carry the parent's peak over fork and exec.
PRINT_HWM = (
    "print([line.split()[1] for line in open('/proc/self/status') "
    "if line.startswith('VmHWM:')][0])\n"
)
CORE_SCRIPT = (
    'import sys\n'
    'from hrm_planner.runner import run_scenario\n'
    'from hrm_planner.scenario import load_scenario\n'
    'record = run_scenario(load_scenario(sys.argv[1]))\n' + PRINT_HWM
)


def _child_peak_mib(argv: list[str]) -> float:
    """Peak RSS of a child process that runs to completion [MiB] (its VmHWM, printed last)."""
    done = subprocess.run(
        argv, env=os.environ, capture_output=True, text=True, check=True, timeout=600
    )
    return int(done.stdout.strip().splitlines()[-1]) / 1024.0


def _hwm_mib(process: psutil.Process) -> float:
    """VmHWM (peak resident set) of a live process [MiB]; 0 when it is gone."""
    try:
        for line in Path(f'/proc/{process.pid}/status').read_text().splitlines():
            if line.startswith('VmHWM:'):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return 0.0


def _running_peak_mib(
    argv: list[str], settle_s: float, ready: str | None = None
) -> tuple[float, float, int]:
    """(sum, largest, processes) of the peak RSS of a started process tree after it settles.

    The tree is stopped with SIGINT (then SIGKILL of what is left) before returning.
    """
    proc = subprocess.Popen(
        argv,
        env=os.environ,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 90.0
        if ready is not None and proc.stdout is not None:
            for line in proc.stdout:
                if ready in line or time.monotonic() > deadline:
                    break
        time.sleep(settle_s)
        root = psutil.Process(proc.pid)
        tree = [root, *root.children(recursive=True)]
        peaks = [_hwm_mib(p) for p in tree]
        return sum(peaks), max(peaks), len(tree)
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def run(quick: bool = False) -> str:
    """The memory table as markdown."""
    python = sys.executable
    rows = [
        (
            'python + numpy (baseline)',
            1,
            _child_peak_mib([python, '-c', 'import numpy\n' + PRINT_HWM]),
            '-',
        )
    ]
    scenario = 'moving_obstacle' if quick else 'paper_fig4'
    rows.append(
        (
            f'planner core, {scenario} offline',
            1,
            _child_peak_mib([python, '-c', CORE_SCRIPT, str(SCENARIO_DIR / f'{scenario}.yaml')]),
            '-',
        )
    )
    total, largest, count = _running_peak_mib(
        [python, '-m', 'hrm_planner.notebook_node'], 2.0 if quick else 5.0
    )
    rows.append(('notebook planner node (idle, after start-up)', count, total, largest))
    if not quick:
        total, largest, count = _running_peak_mib(
            [python, '-m', 'hrm_bringup.bringup'], 5.0, ready='nodes up'
        )
        rows.append(('whole graph (bring-up and every node, idle)', count, total, largest))
    return '\n'.join(
        [
            '### Memory (peak RSS)',
            '',
            markdown_table(
                ('what', 'processes', 'peak RSS sum [MiB]', 'largest process [MiB]'), rows
            ),
            '',
            'Peak RSS while idle after start-up for the nodes; the planner core figure is the '
            'whole offline run including reference selection.',
        ]
    )


def main(argv: list[str]) -> None:
    """Command line entry: print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='tiny input (tests)')
    args = parser.parse_args(argv)
    print(run(args.quick))


if __name__ == '__main__':
    main(sys.argv[1:])
