"""Shared helpers of the benchmark scripts: percentiles, markdown tables, the machine and versions.

Not a benchmark itself; every `bench_*.py` imports it (run them from the repository root or from
bench/, both work).
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable, Sequence
from importlib import metadata
from pathlib import Path

import numpy as np

BENCH_DIR = Path(__file__).resolve().parent
REPO_DIR = BENCH_DIR.parent
SCENARIO_DIR = REPO_DIR / 'scenarios'


def stats_us(samples_s: Sequence[float]) -> dict[str, float]:
    """p50, p99, max and mean of wall times given in seconds, in microseconds."""
    us = np.asarray(samples_s, dtype=float) * 1e6
    if us.size == 0:
        return {'p50': float('nan'), 'p99': float('nan'), 'max': float('nan'),
                'mean': float('nan'), 'n': 0}
    return {'p50': float(np.percentile(us, 50)), 'p99': float(np.percentile(us, 99)),
            'max': float(us.max()), 'mean': float(us.mean()), 'n': int(us.size)}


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
    packages = ('pin', 'coal', 'numpy', 'pin-pink', 'daqp', 'qpsolvers',
                'roboticstoolbox-python', 'scipy', 'psutil', 'ros-jazzy-rclpy')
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
