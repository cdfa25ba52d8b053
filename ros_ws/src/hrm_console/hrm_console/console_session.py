"""`console run` without ROS: the run of one task as a session fed by the console node.

The node feeds it what comes in (STATUS datagrams, /joint_states, the joint-bus probe's first
TRACK commands) and the clocks (wall time for the deadlines and the status lines, simulated
time for the stamps); the session answers what to print and send and when the task is over,
and keeps the latency bookkeeping of the RunSummary.

Running time: in lockstep an answer cannot come while the clock holds an instant (the notebook
planning in it); that wait is not the peer's lateness, so the silence check and the answer
timeouts count only wall time that passed while simulated time moved.
"""

from __future__ import annotations

import math
import secrets
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from hrm_console.console_core import (
    NO_OBSTACLE_CLEARANCE_M,
    ConsoleError,
    ExitCode,
    final_exit_code,
    format_status,
    progress_bar,
)
from hrm_msgs_py.protocol.states import FINAL_STATES, TaskState
from hrm_msgs_py.protocol.udp import Payload, Status, Stop

MOTION_THRESHOLD_RAD_S = 1e-5
"""A joint state shows motion when any joint moves faster than this."""
BAR_COLUMNS = 200
"""The progress bar is cut to this many characters (one terminal line)."""


@dataclass
class RunSummary:
    """What `console run` observed, written with --summary-json."""

    task_id: int
    final_state: str = ''
    fault: str = ''
    exit_code: int = int(ExitCode.NO_ANSWER)
    end_error_m: float | None = None
    min_clearance_m: float | None = None
    start_sent_sim_s: float | None = None
    start_sent_wall_s: float | None = None
    first_motion_sim_s: float | None = None
    latency_sim_s: float | None = None
    latency_wall_s: float | None = None
    # The response time (the paper's Fig. 5): to the first TRACK joint command on the joint bus,
    # from START and from the task's upload (a new target: planning included) [s]
    response_sim_s: float | None = None
    response_wall_s: float | None = None
    task_response_sim_s: float | None = None
    task_response_wall_s: float | None = None
    run_wall_s: float | None = None
    statuses: int = 0
    # joint sample -> console receipt of /joint_states during the run [s, simulated]: p50, p99,
    # max, count (at the /clock step's resolution)
    joint_state_latency_sim_s: dict[str, float] | None = None

    def observe(self, status: Status) -> None:
        """Track the smallest clearance and the latest end error of this task's statuses."""
        if status.task_id != self.task_id:
            return
        self.statuses += 1
        self.end_error_m = status.end_error_m
        if status.min_clearance_m < NO_OBSTACLE_CLEARANCE_M:
            self.min_clearance_m = (
                status.min_clearance_m
                if self.min_clearance_m is None
                else min(self.min_clearance_m, status.min_clearance_m)
            )


def latency_summary(samples_s: Sequence[float]) -> dict[str, float] | None:
    """p50, p99 (nearest rank), max and count of latency samples [s]; None without samples."""
    if not samples_s:
        return None
    ordered = sorted(samples_s)

    def rank(fraction: float) -> float:
        return ordered[min(len(ordered) - 1, max(0, math.ceil(fraction * len(ordered)) - 1))]

    return {'p50': rank(0.50), 'p99': rank(0.99), 'max': ordered[-1], 'count': len(ordered)}


def motion_started(
    velocities_rad_s: Sequence[float], threshold_rad_s: float = MOTION_THRESHOLD_RAD_S
) -> bool:
    """A joint state shows motion when any joint moves faster than the threshold."""
    return any(abs(v) > threshold_rad_s for v in velocities_rad_s)


def task_id_for(scenario_text: str, admitted_after_ns: int | None) -> int:
    """A new task id: random on the wall clock; in lockstep the same in every run of the
    scenario from the same instant (odd, 31 bits)."""
    if admitted_after_ns is None:
        return secrets.randbits(31) | 1
    return (zlib.crc32(f'{admitted_after_ns}:{scenario_text}'.encode()) & 0x7FFFFFFF) | 1


class RunningTime:
    """Wall seconds that passed while simulated time moved (all of them without lockstep)."""

    def __init__(self, lockstep: bool, wall_s: float, instant_ns: int) -> None:
        self.lockstep = lockstep
        self._wall_s, self._instant_ns = wall_s, instant_ns
        self.running_s = 0.0

    def update(self, wall_s: float, instant_ns: int) -> float:
        """Running seconds since this was made, at wall time `wall_s` and instant `instant_ns`."""
        if not self.lockstep or instant_ns != self._instant_ns:
            self.running_s += wall_s - self._wall_s
        self._wall_s, self._instant_ns = wall_s, instant_ns
        return self.running_s


class SilenceWatch:
    """Has the notebook been silent (no STATUS) for `timeout_s` of running time?"""

    def __init__(
        self, timeout_s: float, lockstep: bool, statuses: int, wall_s: float, instant_ns: int
    ) -> None:
        self.timeout_s = timeout_s
        self._statuses = statuses
        self._since = RunningTime(lockstep, wall_s, instant_ns)

    def silent(self, statuses: int, wall_s: float, instant_ns: int) -> bool:
        """True once the STATUS count `statuses` stayed the same for `timeout_s`."""
        if statuses != self._statuses:
            self._statuses = statuses
            self._since = RunningTime(self._since.lockstep, wall_s, instant_ns)
        return self._since.update(wall_s, instant_ns) > self.timeout_s

    def error(self) -> ConsoleError:
        """The NO_ANSWER that ends a wait on a silent notebook."""
        return ConsoleError(
            f'the notebook sent no STATUS for {self.timeout_s:g} s (is it still running?)',
            ExitCode.NO_ANSWER,
        )


@dataclass(frozen=True)
class RunLimits:
    """The bounds and the pace of `console run` (from its command line)."""

    real_time_timeout_s: float  # wall seconds from the upload to the task's end
    silence_timeout_s: float  # running seconds without a STATUS: the notebook is gone
    print_period_s: float  # wall seconds between status lines (not on a TTY)
    tty: bool  # stderr is a terminal: one progress bar rewritten in place


@dataclass(frozen=True)
class Line:
    """Text for the operator: a line on stdout or stderr, or the progress bar (stderr, raw)."""

    text: str
    stream: Literal['out', 'err', 'bar'] = 'out'


@dataclass(frozen=True)
class Tick:
    """What one look at the run gives: lines to show, a payload to send, and whether the run
    is over (`error`: it ends with that ConsoleError, after `send`)."""

    lines: tuple[Line, ...] = ()
    send: Payload | None = None
    over: bool = False
    error: ConsoleError | None = None


@dataclass
class _Probe:
    """Motion and response bookkeeping from START on (sim stamps [s], wall times [s])."""

    start_wall_s: float
    start_sim_s: float
    first_motion: tuple[float, float] | None = None  # (wall time, sim stamp)
    first_command: tuple[float, float] | None = None  # same, of the first TRACK command
    joint_state_latencies_s: list[tuple[float, float]] = field(default_factory=list)


class RunSession:
    """One `console run`: upload, wait for READY, START, follow to a final state."""

    def __init__(
        self,
        task_id: int,
        limits: RunLimits,
        lockstep: bool,
        wall_s: float,
        sim_s: float,
        q_rad: Sequence[float] | None = None,
    ) -> None:
        """Made when the upload begins, at wall time `wall_s` and simulated time `sim_s`."""
        self.task_id = task_id
        self.limits = limits
        self.lockstep = lockstep
        self.summary = RunSummary(task_id)
        self.status: Status | None = None  # the latest STATUS, when it is this task's
        self.statuses = 0  # STATUS datagrams of any task (the notebook is alive)
        self.q_rad = None if q_rad is None else list(q_rad)
        self._upload_wall_s, self._upload_sim_s = wall_s, sim_s
        self._deadline_wall_s = wall_s + limits.real_time_timeout_s
        self._final_stamp_s = math.inf  # stamp of this task's first final STATUS
        self._probe: _Probe | None = None
        self._watch: SilenceWatch | None = None
        self._last_line_wall_s = 0.0
        self._last_state: TaskState | None = None

    # What comes in

    def on_status(self, status: Status, stamp_s: float) -> None:
        """A STATUS kept by the link checks (newer than the latest), stamped `stamp_s`."""
        self.statuses += 1
        self.summary.observe(status)
        if status.task_id != self.task_id:
            self.status = None
            return
        self.status = status
        if status.state in FINAL_STATES and self._final_stamp_s == math.inf:
            self._final_stamp_s = stamp_s

    def on_joint_state(
        self,
        stamp_s: float,
        receipt_sim_s: float,
        q_rad: Sequence[float],
        v_rad_s: Sequence[float],
        wall_s: float,
    ) -> None:
        """A /joint_states sample stamped `stamp_s`, received at `receipt_sim_s`."""
        self.q_rad = list(q_rad)
        probe = self._probe
        if probe is None or stamp_s <= probe.start_sim_s:
            return
        probe.joint_state_latencies_s.append((stamp_s, receipt_sim_s - stamp_s))
        if probe.first_motion is None and motion_started(v_rad_s):
            probe.first_motion = (wall_s, stamp_s)

    @property
    def awaits_first_command(self) -> bool:
        """Started, and no TRACK joint command seen yet (the probe may skip decoding)."""
        return self._probe is not None and self._probe.first_command is None

    def on_joint_command(self, stamp_s: float, wall_s: float) -> None:
        """The joint-bus probe saw TRACK joint commands stamped `stamp_s`."""
        probe = self._probe
        if probe is not None and probe.first_command is None and stamp_s >= probe.start_sim_s:
            probe.first_command = (wall_s, stamp_s)

    # The phases

    def planning_line(self, scenario: Path) -> Line:
        """Shown once the task is uploaded."""
        return Line(f'task {self.task_id}: {scenario} sent, the notebook is planning')

    def wall_left_s(self, wall_s: float) -> float:
        """Wall seconds left of the run timeout."""
        return self._deadline_wall_s - wall_s

    def settled(self) -> bool:
        """The task is READY to start, or already over (refused while planning)."""
        return self.status is not None and (
            self.status.state is TaskState.READY or self.status.state in FINAL_STATES
        )

    def finished(self) -> bool:
        """The task reached a final state."""
        return self.status is not None and self.status.state in FINAL_STATES

    def ended_before_start(self) -> tuple[ExitCode, Line]:
        """The exit code and the message of a task over before START (settled, not READY)."""
        status = self._record_final()
        return final_exit_code(status), Line(
            f'task {self.task_id} {status.state.name}: {status.fault}', 'err'
        )

    def start(self, wall_s: float, wall_clock_s: float, sim_s: float, instant_ns: int) -> Line:
        """START goes out now (monotonic `wall_s`, epoch `wall_clock_s`, simulated `sim_s`):
        motion and commands count from here, and so does the silence check."""
        self._probe = _Probe(start_wall_s=wall_s, start_sim_s=sim_s)
        self.summary.start_sent_sim_s = sim_s
        self.summary.start_sent_wall_s = wall_clock_s
        self._watch = SilenceWatch(
            self.limits.silence_timeout_s, self.lockstep, self.statuses, wall_s, instant_ns
        )
        return Line(f'task {self.task_id}: started')

    def tick(self, wall_s: float, instant_ns: int) -> Tick:
        """One look at the running task: the silence check, the status line, the run timeout."""
        assert self._watch is not None, 'tick() before start()'
        if self._watch.silent(self.statuses, wall_s, instant_ns):
            return Tick(error=self._watch.error())
        lines: tuple[Line, ...] = ()
        status = self.status
        if status is not None and (
            status.state is not self._last_state
            or wall_s - self._last_line_wall_s >= self.limits.print_period_s
            or self.limits.tty
        ):
            lines = (self._render(status),)
            self._last_line_wall_s, self._last_state = wall_s, status.state
            if status.state in FINAL_STATES:
                return Tick(lines, over=True)
        if wall_s > self._deadline_wall_s:
            return Tick(
                lines,
                send=Stop(self.task_id),
                error=ConsoleError(
                    f'task {self.task_id} not finished within '
                    f'{self.limits.real_time_timeout_s:g} s: sent STOP',
                    ExitCode.NO_ANSWER,
                ),
            )
        return Tick(lines)

    def result(self, ended_wall_s: float) -> tuple[ExitCode, Line]:
        """The exit code and the final line of a task that ran to a final state, the summary
        filled in; `ended_wall_s`: when the loop saw the end."""
        probe = self._probe
        assert probe is not None, 'result() before start()'
        summary = self.summary
        summary.run_wall_s = ended_wall_s - probe.start_wall_s
        # Joint states stamped before the instant the task ended: those of that instant may
        # come in after its final STATUS.
        end_s = self._final_stamp_s
        summary.joint_state_latency_sim_s = latency_summary(
            [latency for stamp_s, latency in probe.joint_state_latencies_s if stamp_s < end_s]
        )
        if probe.first_motion is not None:
            motion_wall_s, motion_sim_s = probe.first_motion
            summary.first_motion_sim_s = motion_sim_s
            summary.latency_wall_s = motion_wall_s - probe.start_wall_s
            summary.latency_sim_s = motion_sim_s - probe.start_sim_s
        if probe.first_command is not None:
            command_wall_s, command_sim_s = probe.first_command
            summary.response_sim_s = command_sim_s - probe.start_sim_s
            summary.response_wall_s = command_wall_s - probe.start_wall_s
            summary.task_response_sim_s = command_sim_s - self._upload_sim_s
            summary.task_response_wall_s = command_wall_s - self._upload_wall_s
        status = self._record_final()
        return final_exit_code(status), Line(
            f'task {self.task_id} {status.state.name}'
            + (f': {status.fault}' if status.fault else '')
            + f' (end error {1000 * status.end_error_m:.2f} mm)'
        )

    def _record_final(self) -> Status:
        status = self.status
        assert status is not None and status.state in FINAL_STATES
        self.summary.final_state, self.summary.fault = status.state.name, status.fault
        return status

    def _render(self, status: Status) -> Line:
        if self.limits.tty:
            bar = progress_bar(status, self.q_rad)[:BAR_COLUMNS]
            return Line('\r' + bar + '\x1b[K', 'bar')
        return Line(format_status(status, self.q_rad))
