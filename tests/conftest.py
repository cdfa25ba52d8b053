"""Fixtures of the benchmark-script tests: run a bench/ script as a user does, or import one."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest

BENCH_DIR = Path(__file__).resolve().parents[1] / 'bench'


def _run_bench(name: str, *args: str, timeout_s: float = 240.0) -> str:
    done = subprocess.run(
        [sys.executable, str(BENCH_DIR / name), *args],
        env=os.environ,
        capture_output=True,
        text=True,
        timeout=timeout_s,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def _bench_module(name: str) -> ModuleType:
    if str(BENCH_DIR) not in sys.path:  # the scripts import each other by bare name
        sys.path.insert(0, str(BENCH_DIR))
    return importlib.import_module(name)


@pytest.fixture
def run_bench() -> Callable[..., str]:
    """`run_bench(name, *args, timeout_s=240)`: stdout of `python bench/<name> args...`;
    fails the test on a non-zero exit."""
    return _run_bench


@pytest.fixture(scope='session')
def bench_module() -> Callable[[str], ModuleType]:
    """`bench_module(name)`: a module of bench/, imported with bench/ on the path."""
    return _bench_module
