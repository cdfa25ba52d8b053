"""Tests of hrm_console.console_core: command line, payloads, exit codes, status formatting."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrm_console.console_core import (
    NO_OBSTACLE_CLEARANCE_M,
    ConsoleError,
    ExitCode,
    command_payload,
    final_exit_code,
    format_status,
    key_path,
    needs_task_id,
    parse_args,
    progress_bar,
    task_payloads,
)
from hrm_msgs_py.protocol.states import TaskState
from hrm_msgs_py.protocol.udp import EStop, ObstacleUpdate, Pause, Start, Status
from hrm_msgs_py.udp_link import TaskAssembler


def test_module_does_not_import_rclpy():
    """The console core is pure: importing it loads no rclpy."""
    code = 'import sys, hrm_console.console_core; assert "rclpy" not in sys.modules'
    subprocess.run([sys.executable, '-c', code], check=True)


@pytest.mark.parametrize(
    'argv, payload',
    [
        (['start', '--task', '7'], Start(7)),
        (['pause', '--task', '7'], Pause(7)),
        (['estop'], EStop()),
        (
            [
                'obstacle',
                '2',
                '--position',
                '1',
                '2',
                '3',
                '--velocity',
                '0',
                '0.1',
                '0',
                '--task',
                '7',
            ],
            ObstacleUpdate(7, 2, (1.0, 2.0, 3.0), (0.0, 0.1, 0.0)),
        ),
    ],
)
def test_commands_map_to_payloads(argv, payload):
    """Each command line gives exactly its operator payload."""
    args = parse_args(argv)
    assert command_payload(args, args.task if needs_task_id(args) else 0) == payload


@pytest.mark.parametrize(
    'argv',
    [
        ['--timeout', '-1', 'status'],
        ['run', 'x.yaml', '--real-time-timeout', 'nan'],
        ['obstacle', '0', '--position', '1', 'inf', '0'],
    ],
)
def test_bad_values_are_usage_errors(argv):
    """Non-positive timeouts and non-finite positions are refused with exit code 2."""
    with pytest.raises(ConsoleError) as caught:
        parse_args(argv)
    assert caught.value.exit_code is ExitCode.USAGE


def test_key_path_precedence(tmp_path: Path):
    """--key-file wins over $HRM_KEY_FILE, which wins over the default path."""
    assert key_path(str(tmp_path / 'a'), {'HRM_KEY_FILE': '/b'}) == tmp_path / 'a'
    assert key_path(None, {'HRM_KEY_FILE': '/b'}) == Path('/b')
    assert key_path(None, {}).name == 'operator.key'


@settings(max_examples=50, deadline=None)
@given(st.text(min_size=0, max_size=5000), st.integers(1, 2**32 - 1))
def test_task_payloads_reassemble(text, task_id):
    """The chunks of any scenario text reassemble to the same text."""
    assembler = TaskAssembler()
    results = [assembler.add(chunk) for chunk in reversed(task_payloads(task_id, text))]
    assert results[-1] == text and all(r is None for r in results[:-1])


@pytest.mark.parametrize(
    'state, fault, code',
    [
        (TaskState.SUCCEEDED, '', ExitCode.OK),
        (TaskState.FAILED, 'refused: target outside limits', ExitCode.REFUSED),
        (TaskState.FAILED, 'stalled', ExitCode.TASK_NOT_SUCCEEDED),
        (TaskState.STOPPED, 'stopped by the operator', ExitCode.TASK_NOT_SUCCEEDED),
        (TaskState.ESTOPPED, 'e-stop', ExitCode.TASK_NOT_SUCCEEDED),
    ],
)
def test_final_exit_codes(state, fault, code):
    """Only SUCCEEDED exits 0; a refusal before motion exits 3, other ends 1."""
    assert final_exit_code(Status(1, state, 1.0, 0.1, 0.0, fault)) is code


def test_status_line_and_bar():
    """The status line shows state, progress, angles in degrees, distance, error and fault."""
    status = Status(5, TaskState.RUNNING, 0.5, 0.0812, 0.0123, 'joint 4 failed')
    line = format_status(status, [0.0, -math.pi, 0, 0, 0, 0, math.pi / 2])
    assert 'task 5' in line and 'RUNNING' in line and ' 50.0%' in line
    assert '-180.00' in line and '90.00' in line and 'min dist 0.081 m' in line
    assert 'end err   12.30 mm' in line and 'fault: joint 4 failed' in line
    assert progress_bar(status, None, width=10).startswith('[#####-----] ')
    none = Status(5, TaskState.IDLE, 0.0, NO_OBSTACLE_CLEARANCE_M, 0.0)
    assert 'min dist -' in format_status(none, None)
