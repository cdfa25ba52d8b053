"""Tests of hrm_console.console_session: `console run` as a session fed statuses, joint states
and the joint-bus probe, with exact times; the running time and the silence check."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hrm_console.console_core import NO_OBSTACLE_CLEARANCE_M, ExitCode, format_status
from hrm_console.console_session import (
    Line,
    RunLimits,
    RunningTime,
    RunSession,
    RunSummary,
    SilenceWatch,
    latency_summary,
    motion_started,
    task_id_for,
)
from hrm_msgs_py.protocol.states import TaskState
from hrm_msgs_py.protocol.udp import Status, Stop

LIMITS = RunLimits(real_time_timeout_s=100.0, silence_timeout_s=5.0, print_period_s=1.0, tty=False)
STILL = [0.0] * 7
MOVING = [0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0]


def _status(state: TaskState, progress: float = 0.0, task_id: int = 7, fault: str = '') -> Status:
    return Status(task_id, state, progress, 0.25, 0.001, fault)


def _started(limits: RunLimits = LIMITS, lockstep: bool = False) -> RunSession:
    """A session made at wall 0 s / sim 10 s, READY, started at wall 2 s / sim 12 s."""
    session = RunSession(7, limits, lockstep, wall_s=0.0, sim_s=10.0)
    session.on_status(_status(TaskState.READY), 11.0)
    session.start(wall_s=2.0, wall_clock_s=1000.0, sim_s=12.0, instant_ns=12_000_000_000)
    return session


def test_module_does_not_import_rclpy():
    """The console session is pure: importing it loads no rclpy."""
    code = 'import sys, hrm_console.console_session; assert "rclpy" not in sys.modules'
    subprocess.run([sys.executable, '-c', code], check=True)


def test_running_time_counts_only_while_simulated_time_moves():
    """In lockstep, wall time at a held instant does not count; without lockstep all of it."""
    running = RunningTime(lockstep=True, wall_s=10.0, instant_ns=0)
    assert running.update(11.0, 0) == 0.0
    assert running.update(12.5, 50) == 1.5
    assert running.update(13.0, 50) == 1.5
    assert running.update(14.0, 100) == 2.5
    assert RunningTime(lockstep=False, wall_s=10.0, instant_ns=0).update(11.0, 0) == 1.0


def test_silence_watch_resets_on_each_status():
    """Silent once no new STATUS came for more than the timeout of running time."""
    watch = SilenceWatch(2.0, lockstep=False, statuses=0, wall_s=0.0, instant_ns=0)
    assert not watch.silent(0, 2.0, 0)
    assert watch.silent(0, 2.5, 0)
    assert not watch.silent(1, 3.0, 0) and not watch.silent(1, 5.0, 0)
    assert watch.silent(1, 5.5, 0)
    assert watch.error().exit_code is ExitCode.NO_ANSWER


def test_task_ids_are_odd_31_bit_and_repeatable_in_lockstep():
    """In lockstep the id depends on the scenario and the joining instant only."""
    assert task_id_for('a', 5) == task_id_for('a', 5) != task_id_for('a', 6)
    for task_id in (task_id_for('a', 5), task_id_for('a', None)):
        assert task_id % 2 == 1 and 0 < task_id < 2**31


def test_settles_on_ready_of_its_own_task():
    """Planning: an IDLE status of no task does not settle; READY of this task does; a
    status of another task is not this task's."""
    session = RunSession(7, LIMITS, False, wall_s=0.0, sim_s=10.0)
    assert session.planning_line(Path('s.yaml')) == Line(
        'task 7: s.yaml sent, the notebook is planning'
    )
    assert session.wall_left_s(30.0) == 70.0
    session.on_status(_status(TaskState.IDLE, task_id=0), 10.5)
    assert not session.settled() and session.status is None
    session.on_status(_status(TaskState.READY), 11.0)
    assert session.settled() and not session.finished()
    session.on_status(_status(TaskState.RUNNING, task_id=8), 11.5)
    assert session.status is None and not session.settled()


def test_refused_while_planning_ends_before_start():
    """A refusal while planning: exit code 3 and the reason on stderr."""
    session = RunSession(7, LIMITS, False, wall_s=0.0, sim_s=10.0)
    session.on_status(_status(TaskState.FAILED, fault='refused: out of limits'), 11.0)
    assert session.settled() and session.finished()
    assert session.ended_before_start() == (
        ExitCode.REFUSED,
        Line('task 7 FAILED: refused: out of limits', 'err'),
    )
    assert (session.summary.final_state, session.summary.fault) == (
        'FAILED',
        'refused: out of limits',
    )
    assert session.summary.start_sent_sim_s is None


def test_a_run_to_success_with_its_latencies():
    """From START at sim 12 s / wall 2 s: the first motion at 12.25 s, the first TRACK command
    at 12.125 s, SUCCEEDED stamped 20 s; status lines on state changes and every period."""
    session = RunSession(7, LIMITS, False, wall_s=0.0, sim_s=10.0)
    session.on_joint_state(11.0, 11.0, [0.1] * 7, MOVING, 0.5)  # before START: not counted
    assert not session.awaits_first_command
    session.on_status(_status(TaskState.READY), 11.0)
    assert session.start(2.0, 1000.0, 12.0, 12_000_000_000) == Line('task 7: started')
    assert session.awaits_first_command
    session.on_joint_command(11.875, 2.1)  # stamped before START: not the response
    session.on_joint_command(12.125, 2.25)
    session.on_joint_command(12.5, 2.5)  # not the first
    assert not session.awaits_first_command
    session.on_joint_state(12.0, 12.0, [0.2] * 7, MOVING, 2.3)  # at START: not after it
    session.on_joint_state(12.25, 12.5, [0.3] * 7, MOVING, 2.75)
    session.on_joint_state(12.5, 12.5, [0.4] * 7, STILL, 3.0)
    running = _status(TaskState.RUNNING, 0.5)
    session.on_status(running, 12.5)
    tick = session.tick(3.0, 0)
    assert tick.lines == (Line(format_status(running, [0.4] * 7)),) and not tick.over
    assert session.tick(3.5, 0).lines == ()  # same state, within the print period
    assert len(session.tick(4.0, 0).lines) == 1  # a period later
    session.on_status(_status(TaskState.SUCCEEDED, 1.0), 20.0)
    session.on_joint_state(20.0, 20.0, [0.5] * 7, STILL, 4.5)  # the end instant: not counted
    assert session.finished()
    tick = session.tick(4.5, 0)
    assert tick.over and tick.send is None and tick.error is None and len(tick.lines) == 1
    assert session.result(5.0) == (ExitCode.OK, Line('task 7 SUCCEEDED (end error 1.00 mm)'))
    summary = session.summary
    assert (summary.start_sent_sim_s, summary.start_sent_wall_s) == (12.0, 1000.0)
    assert (summary.first_motion_sim_s, summary.latency_sim_s) == (12.25, 0.25)
    assert summary.latency_wall_s == 0.75
    assert (summary.response_sim_s, summary.response_wall_s) == (0.125, 0.25)
    assert (summary.task_response_sim_s, summary.task_response_wall_s) == (2.125, 2.25)
    assert summary.run_wall_s == 3.0
    assert summary.joint_state_latency_sim_s == {'p50': 0.0, 'p99': 0.25, 'max': 0.25, 'count': 2}
    assert (summary.final_state, summary.fault, summary.statuses) == ('SUCCEEDED', '', 3)
    assert (summary.min_clearance_m, summary.end_error_m) == (0.25, 0.001)


def test_run_timeout_sends_stop():
    """Past the run timeout (wall time from the upload) the session sends STOP and ends with
    NO_ANSWER."""
    limits = RunLimits(10.0, 5.0, 1.0, tty=False)
    session = _started(limits)
    session.on_status(_status(TaskState.RUNNING, 0.5), 12.0)
    assert session.tick(10.0, 0).error is None
    tick = session.tick(10.5, 0)
    assert tick.send == Stop(7) and not tick.over
    assert tick.error is not None and tick.error.exit_code is ExitCode.NO_ANSWER
    assert str(tick.error) == 'task 7 not finished within 10 s: sent STOP'


def test_silent_notebook_ends_the_run():
    """No STATUS for the silence timeout of running time: NO_ANSWER, nothing sent; in
    lockstep a held instant does not count."""
    session = _started()
    assert session.tick(7.0, 0).error is None
    tick = session.tick(7.5, 0)
    assert tick.error is not None and tick.error.exit_code is ExitCode.NO_ANSWER
    assert tick.send is None
    held = _started(lockstep=True)
    assert held.tick(50.0, 12_000_000_000).error is None


def test_tty_shows_a_bar_on_every_tick():
    """On a TTY each tick rewrites the progress bar in place, cut to one line."""
    session = _started(RunLimits(100.0, 5.0, 1.0, tty=True))
    session.on_status(_status(TaskState.RUNNING, 0.5, fault='x' * 300), 12.0)
    for wall_s in (3.0, 3.1):
        (line,) = session.tick(wall_s, 0).lines
        assert line.stream == 'bar' and line.text.startswith('\r[###############---')
        assert line.text.endswith('\x1b[K') and len(line.text) == 1 + 200 + 3


def test_summary_tracks_smallest_clearance_of_its_task():
    """RunSummary keeps the smallest finite clearance and the last error of its own task."""
    summary = RunSummary(3)
    for task, clearance, error in (
        (3, 0.2, 0.5),
        (4, 0.01, 0.0),
        (3, 0.1, 0.2),
        (3, NO_OBSTACLE_CLEARANCE_M, 0.1),
    ):
        summary.observe(Status(task, TaskState.RUNNING, 0.1, clearance, error))
    assert summary.min_clearance_m == 0.1 and summary.end_error_m == 0.1
    assert summary.statuses == 3


def test_motion_threshold():
    """Motion is any joint faster than the threshold."""
    assert not motion_started([0.0] * 7) and not motion_started([1e-6] * 7)
    assert motion_started([0, 0, -2e-5, 0, 0, 0, 0])


def test_latency_summary_is_nearest_rank():
    """p50 and p99 are nearest-rank percentiles of the samples; no samples, no summary."""
    samples = [0.01 * i for i in range(1, 101)]  # 0.01 .. 1.00 s, shuffled below
    summary = latency_summary(samples[::-1])
    assert summary == {
        'p50': pytest.approx(0.50),
        'p99': pytest.approx(0.99),
        'max': pytest.approx(1.0),
        'count': 100,
    }
    assert latency_summary([0.02]) == {'p50': 0.02, 'p99': 0.02, 'max': 0.02, 'count': 1}
    assert latency_summary([]) is None
