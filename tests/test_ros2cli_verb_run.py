"""Tests of `ros2 run` (hrm_ros2cli.verb_run) against a throwaway ament prefix in a tmp dir.

The prefix holds share/ament_index/resource_index/packages/fakepkg and lib/fakepkg/fake_exe, and
is put first on AMENT_PREFIX_PATH, so the real ament index lookup finds it.
"""

import importlib.util
import json
import os
import shutil
import signal
import stat
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

_SPEC = importlib.util.spec_from_file_location(
    'ros2cli_harness', Path(__file__).resolve().parent / 'ros2cli_support' / 'harness.py'
)
harness = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(harness)


@pytest.fixture(scope='module')
def fake_prefix(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """An ament prefix with package 'fakepkg' and executable 'fake_exe', first on the index."""
    prefix = tmp_path_factory.mktemp('ament_prefix')
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'fakepkg'
    marker.parent.mkdir(parents=True)
    marker.touch()
    lib = prefix / 'lib' / 'fakepkg'
    lib.mkdir(parents=True)
    exe = lib / 'fake_exe'
    shutil.copy(harness.SUPPORT_DIR / 'fake_exe.py', exe)
    exe.write_text(exe.read_text().replace('#!/usr/bin/env python3', f'#!{sys.executable}', 1))
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    (lib / 'not_executable').write_text('data\n')
    (lib / '.hidden').mkdir()
    (lib / '.hidden' / 'fake_exe').write_text('#!/bin/sh\n')
    (lib / '.hidden' / 'fake_exe').chmod(0o755)
    old = os.environ.get('AMENT_PREFIX_PATH', '')
    os.environ['AMENT_PREFIX_PATH'] = f'{prefix}:{old}' if old else str(prefix)
    yield prefix
    os.environ['AMENT_PREFIX_PATH'] = old


def test_arguments_pass_through_including_ros_args(fake_prefix: Path) -> None:
    """Every argument after the executable, --ros-args and --help too, reaches the child."""
    args = ['a b', '--help', '--ros-args', '-p', 'gain:=5', '-r', '__node:=x']
    result = harness.run_ros2('run', 'fakepkg', 'fake_exe', *args)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.splitlines()[0]) == args


@pytest.mark.parametrize('code', [0, 3, 77])
def test_exit_code_is_returned(fake_prefix: Path, code: int) -> None:
    """ros2 run exits with the child's exit code."""
    assert harness.run_ros2('run', 'fakepkg', 'fake_exe', 'exit', str(code)).returncode == code


def test_prefix_command_goes_first(fake_prefix: Path) -> None:
    """--prefix runs the given command line in front of the executable."""
    result = harness.run_ros2(
        'run', '--prefix', f'{sys.executable} -S', 'fakepkg', 'fake_exe', 'x'
    )
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.splitlines()[0]) == ['x']


def test_unknown_package(fake_prefix: Path) -> None:
    """An unknown package exits 1 with ros2cli's message."""
    result = harness.run_ros2('run', 'no_such_package_xyz', 'fake_exe')
    assert (result.returncode, result.stderr) == (1, "Package 'no_such_package_xyz' not found\n")


@pytest.mark.parametrize('exe', ['missing_exe', 'not_executable'])
def test_unknown_or_non_executable(fake_prefix: Path, exe: str) -> None:
    """A missing or non-executable file (and dot-directories) give 'No executable found'."""
    result = harness.run_ros2('run', 'fakepkg', exe)
    assert (result.returncode, result.stderr) == (1, 'No executable found\n')


@pytest.mark.parametrize(('signum', 'code'), [(signal.SIGINT, 42), (signal.SIGTERM, 43)])
def test_signals_are_forwarded(fake_prefix: Path, signum: int, code: int) -> None:
    """SIGINT/SIGTERM sent to the ros2 process alone reach the child; its code comes back."""
    process = harness.Background(['ros2', 'run', 'fakepkg', 'fake_exe', 'wait'])
    try:
        assert process.wait_for_line('waiting', timeout_s=15.0)
        rc, out = process.interrupt(signum)
    finally:
        process.stop()
    assert f'got {signal.Signals(signum).name}' in out, (rc, out, process.stderr_text())
    assert rc == code
