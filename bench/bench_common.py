"""Shared helpers of the benchmark scripts: percentiles, markdown tables, the machine and versions.

Not a benchmark itself; every `bench_*.py` imports it (run them from the repository root or from
bench/, both work).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import time
from collections.abc import Callable, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import yaml

BENCH_DIR = Path(__file__).resolve().parent
REPO_DIR = BENCH_DIR.parent
SCENARIO_DIR = REPO_DIR / 'scenarios'


def stats_us(samples_s: Sequence[float]) -> dict[str, float]:
    """p50, p99, max and mean of wall times given in seconds, in microseconds."""
    us = np.asarray(samples_s, dtype=float) * 1e6
    if us.size == 0:
        return {
            'p50': float('nan'),
            'p99': float('nan'),
            'max': float('nan'),
            'mean': float('nan'),
            'n': 0,
        }
    return {
        'p50': float(np.percentile(us, 50)),
        'p99': float(np.percentile(us, 99)),
        'max': float(us.max()),
        'mean': float(us.mean()),
        'n': int(us.size),
    }


def time_call_s(fn: Callable[[], object], repetitions: int) -> list[float]:
    """Wall time of each of `repetitions` calls of fn [s]."""
    out = []
    for _ in range(repetitions):
        started = time.perf_counter()
        fn()
        out.append(time.perf_counter() - started)
    return out


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A GitHub markdown table; floats printed with 4 significant digits."""

    def cell(value: object) -> str:
        if isinstance(value, float):
            return f'{value:.4g}'
        return str(value)

    lines = ['| ' + ' | '.join(headers) + ' |', '|' + '---|' * len(headers)]
    lines += ['| ' + ' | '.join(cell(v) for v in row) + ' |' for row in rows]
    return '\n'.join(lines)


def cpu_model() -> str:
    """The CPU model name from /proc/cpuinfo (the platform string elsewhere)."""
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_lines() -> list[str]:
    """Markdown bullet lines: CPU, cores, load, Python and the versions that matter."""
    packages = (
        'pin',
        'coal',
        'numpy',
        'pin-pink',
        'daqp',
        'qpsolvers',
        'roboticstoolbox-python',
        'scipy',
        'psutil',
        'ros-jazzy-rclpy',
    )
    versions = []
    for name in packages:
        try:
            versions.append(f'{name} {metadata.version(name)}')
        except metadata.PackageNotFoundError:
            versions.append(f'{name} (not installed)')
    load = os.getloadavg() if hasattr(os, 'getloadavg') else (float('nan'),) * 3
    return [
        f'- CPU: {cpu_model()}, {os.cpu_count()} cores; load average at start '
        f'{load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} (1/5/15 min)',
        f'- Python {platform.python_version()} on {platform.platform()}',
        f'- Versions: {", ".join(versions)}',
    ]


def console_task(
    folder: Path, number: int, scenario: dict[str, Any], timeout_s: float
) -> dict[str, Any]:
    """Run one task with the operator console as a user does (`console run`, joining the
    lockstep); its summary, or {'final_state': 'no summary: <its last line>'} when it was refused
    or failed before one. The task, summary and log stay in `folder` as task_N.yaml,
    summary_N.json and console_N.log."""
    path = folder / f'task_{number}.yaml'
    path.write_text(yaml.safe_dump(scenario, sort_keys=False))
    summary_path, log_path = folder / f'summary_{number}.json', folder / f'console_{number}.log'
    with open(log_path, 'w') as log:
        subprocess.run(
            [
                'ros2',
                'run',
                'hrm_console',
                'console',
                'run',
                str(path),
                '--summary-json',
                str(summary_path),
                '--real-time-timeout',
                f'{timeout_s:g}',
                '--print-period',
                '60',
                '--ros-args',
                '-p',
                'use_sim_time:=true',
            ],
            env=os.environ,
            stdout=log,
            stderr=log,
            timeout=timeout_s + 100.0,
        )
    if summary_path.is_file():
        return json.loads(summary_path.read_text())
    lines = log_path.read_text().strip().splitlines()
    return {'final_state': 'no summary: ' + (lines[-1] if lines else '')}
