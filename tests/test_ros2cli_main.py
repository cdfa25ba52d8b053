"""Tests of hrm_ros2cli.main: dispatch, help, and ros2cli's exit-code conventions."""

import importlib.util
from pathlib import Path

_SPEC = importlib.util.spec_from_file_location(
    'ros2cli_harness', Path(__file__).resolve().parent / 'ros2cli_support' / 'harness.py'
)
harness = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(harness)


def test_no_command_prints_help() -> None:
    """Plain `ros2` lists the commands and exits 0."""
    result = harness.run_ros2()
    assert result.returncode == 0
    for command in ('run', 'topic', 'node', 'param'):
        assert f'    {command} ' in result.stdout


def test_unknown_command_is_a_usage_error() -> None:
    """An unknown command exits 2 with argparse's usage message, like ros2cli."""
    result = harness.run_ros2('launch', 'x')
    assert result.returncode == 2
    assert "invalid choice: 'launch'" in result.stderr


def test_error_text_goes_to_stderr_with_exit_1() -> None:
    """A verb's error is printed on stderr alone and the exit code is 1."""
    result = harness.run_ros2('topic', 'pub', '--once', '/x', 'nopkg/msg/X')
    assert result.returncode == 1
    assert result.stdout == ''
    assert result.stderr.startswith("The passed message type 'nopkg/msg/X' is invalid")
