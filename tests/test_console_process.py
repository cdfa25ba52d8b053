"""The console process as a user runs it (`ros2 run`): refusing a bad key file, and against a
notebook planner process (on wall time: no simulated clock needed for command answers), the
answers and exit codes a user sees. Here, not in hrm_console/test, because hrm_planner's tests
use the console node: a test dependency of hrm_console on hrm_planner would make a cycle."""

from __future__ import annotations

import os
import secrets
import signal
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest


def _key_file(path: Path, mode: int = 0o600) -> Path:
    path.write_text(secrets.token_hex(32) + '\n')
    path.chmod(mode)
    return path


def _console(key: Path, *argv: str, timeout_s: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run(
        [
            'ros2',
            'run',
            'hrm_console',
            'console',
            '--key-file',
            str(key),
            '--timeout',
            '20',
            *argv,
        ],
        env=os.environ.copy(),
        capture_output=True,
        text=True,
        timeout=timeout_s,
    )


@pytest.mark.parametrize('mode, message', [(0o644, 'group/others'), (None, 'cannot stat')])
def test_bad_key_file_exits_2(tmp_path, mode, message):
    """A too-open or missing key file: a clear error and exit code 2, nothing sent."""
    key = _key_file(tmp_path / 'k', mode) if mode is not None else tmp_path / 'missing'
    result = _console(key, 'estop')
    assert result.returncode == 2 and message in result.stderr


@pytest.fixture(scope='module')
def notebook(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """A notebook planner process with its own key; yields the key path."""
    key = _key_file(tmp_path_factory.mktemp('key') / 'operator.key')
    process = subprocess.Popen(
        ['ros2', 'run', 'hrm_planner', 'notebook_planner', '--ros-args', '-p', f'key_file:={key}'],
        env=os.environ.copy(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        yield key
    finally:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


def test_status_prints_the_notebook_state(notebook):
    """`console status` prints the notebook's state (IDLE, no task) and exits 0."""
    result = _console(notebook, 'status')
    assert result.returncode == 0, result.stderr
    assert 'task 0' in result.stdout and 'IDLE' in result.stdout


def test_refused_command_exits_3_with_the_reason(notebook):
    """START of an unknown task: NAK; exit code 3 and the rig's reason on stderr."""
    result = _console(notebook, 'start', '--task', '42')
    assert result.returncode == 3
    assert 'the rig refused START' in result.stderr and 'unknown task id 42' in result.stderr


def test_wrong_key_is_refused(notebook, tmp_path):
    """A console with another key: the notebook NAKs the tag; exit code 3."""
    result = _console(_key_file(tmp_path / 'other.key'), 'estop')
    assert result.returncode == 3 and 'HMAC tag does not match' in result.stderr


def test_run_refused_scenario_exits_3(notebook, tmp_path):
    """`console run` of a malformed scenario: the upload is NAKed naming the field; exit 3."""
    scenario = tmp_path / 'bad.yaml'
    scenario.write_text('name: bad\nq_initial_deg: [0, 1]\nq_target_deg: [0, 0, 0, 0, 0, 0, 0]\n')
    result = _console(notebook, 'run', str(scenario))
    assert result.returncode == 3 and 'q_initial_deg' in result.stderr
