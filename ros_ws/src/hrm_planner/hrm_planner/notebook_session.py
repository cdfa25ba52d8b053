"""The simulation notebook's task session: operator commands, task state machine, closed loop.

Pure Python (no rclpy): the notebook node feeds it datagram bytes and ticks, and sends what it
returns. States (protocol.TaskState):

    IDLE -> LOADING (TASK_CHUNKs assembled, scenario parsed, reference chosen in a worker)
         -> READY -> RUNNING <-> PAUSED -> SUCCEEDED | FAILED | STOPPED | ESTOPPED

ESTOP, START and RESUME are also forwarded, signed, to the ground inspection relay (ESTOP latches
the rig's e-stop there, START and RESUME clear the latch).

Operator datagrams (console -> notebook) must carry a valid HMAC tag and a fresh sequence number;
a wrong tag, a replay, an unknown task id or a command not valid in the current state is answered
with a NAK naming the reason and changes nothing; an accepted command is answered with an ACK.
Datagrams too damaged to name their sender (CRC, length, header) are counted (by error class
in `link_errors`) and dropped. Joint telemetry is kept only when newer than the latest kept: a
datagram whose sequence is not after the latest one's from the same relay (a duplicate, or one
overtaken on the link) is counted and ignored, so the loop never steps on an older measurement.

Operator deadman: `console run` sends a HEARTBEAT for its task every `heartbeat_period_s` while
it follows the task. Heartbeats are not ACKed (they would double the link's traffic) but counted
(`heartbeats`); a refused one (tag, replay, unknown task) is NAKed and counted like any command
and feeds nothing. The first accepted heartbeat of a RUNNING or PAUSED task arms the deadman;
while the task is RUNNING and armed, no accepted operator datagram for longer than
`operator_timeout_s` (simulated time; 0 disables) pauses it: PAUSED with the fault 'operator link
lost: no heartbeat for X s: holding' (in STATUS; counted in `deadman_pauses`), the arm held as
on a PAUSE. A pause (the deadman's or the operator's) disarms it, START too; a RESUME (from any
console) resumes the task as after a PAUSE, and the next heartbeat arms the deadman again. A
console that sends no heartbeat never arms it: the task then runs on as before.

Closed loop: on each control tick (PlannerConfig.control_period_s of simulated time) the session
takes the latest JointTelemetrySet measured by the rig, calls `EscapeVelocityPlanner.step` on it
and returns a JointCommandSet: position q_measured + qdot * lead, velocity qdot. Locked joints are
commanded at their locked angle and failed joints at the angle where they failed. The task clock
advances one control period per step actually taken (as in `runner.simulate`), so paused and
telemetry-stale ticks do not count against the planner's stall detection; obstacles move on the
same task clock. After START the session holds (zero velocity) until the rig reports RUN (the
relay sends RUN with the first commands; `rig_run_timeout_s` bounds the wait); an ESTOP reported
after that ends the task. Telemetry older than `telemetry_timeout_s` makes the session hold (the
last measured position, zero velocity) and report a fault.

Joint failures (the paper's backup: the remaining joints finish the task). Joint faults
TRACKING_ERROR, ENCODER and OFFLINE (the central controller declared the joint silent) mean the
joint cannot be moved as commanded. The session locks it where it is (`fail_joint`, commanded at
that angle) and decides whether the rest can still do the task: the remaining joints must span
the task's dimensions and the target tool point must be within their reach with the failed
joints locked (`EscapeVelocityPlanner.target_reachability`). If so, the joint's bit goes into the
isolated mask of every command from then on (the central controller holds it and stops faulting
the rig for it; the relay sends RUN for the FAULT once such a command is through), the session
holds (zero velocity) while the rig reports FAULT, bounded by `rig_run_timeout_s`, and tracks
with the remaining joints once it runs again. If not, the task is STOPPED with the reason
(joint, angle, working joints, closest reachable error) and the joint is not isolated, so the
rig stays in FAULT and holds every joint. A FAULT that follows no isolation ends the task
FAILED ('the rig reports a fault').
"""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from hrm_msgs_py.errors import ConfigError, LinkError, ReplayError, TagError
from hrm_msgs_py.parameters import strict_float
from hrm_msgs_py.protocol.states import JointFault, RigState, TaskState
from hrm_msgs_py.protocol.udp import (
    OPERATOR_COMMAND_TYPES,
    Ack,
    EStop,
    Heartbeat,
    JointCommandSet,
    JointTelemetrySet,
    MessageType,
    Nak,
    ObstacleUpdate,
    Pause,
    Payload,
    Resume,
    Start,
    Status,
    Stop,
    TaskChunk,
)
from hrm_msgs_py.udp_link import DatagramWriter, ReplayGuard, TaskAssembler, decode_datagram
from hrm_planner.errors import PlannerError, ScenarioError
from hrm_planner.planner import EscapeVelocityPlanner, StepOutput
from hrm_planner.planner_config import PlannerConfig
from hrm_planner.progress import PlanStatus
from hrm_planner.robot import N_JOINTS
from hrm_planner.runner import PlanningChecker
from hrm_planner.scenario import Scenario, scenario_from_yaml
from hrm_planner.task_planning import LoadRequest, PlanResult, RestPlan

FAIL_JOINT_FAULTS = JointFault.TRACKING_ERROR | JointFault.ENCODER | JointFault.OFFLINE
"""Joint faults after which the joint cannot be moved as commanded: the planner locks it.

POSITION_LIMIT, SPEED_LIMIT and COMMAND_REJECTED say a command was clipped or refused (the joint
still moves) and WATCHDOG_HOLD is a transient hold: those are reported, not acted on."""
CLEARANCE_CAP_M = 1000.0
"""Status carries finite numbers only: no obstacle (infinite clearance) is sent as this value."""
_TIME_EPSILON_S = 1e-9
"""Sums of control periods are not exact in binary: time comparisons allow this much."""
HOLDING_STATES = frozenset(
    {TaskState.PAUSED, TaskState.SUCCEEDED, TaskState.FAILED, TaskState.STOPPED}
)
"""States in which the session keeps commanding the held position (zero velocity)."""


@dataclass(frozen=True)
class SessionConfig:
    """Settings of a session (the node's parameters); times in simulated seconds."""

    control_period_s: float = 0.05
    telemetry_timeout_s: float = 0.15
    status_period_s: float = 0.2
    start_tolerance_rad: float = math.radians(1.0)
    command_lead_s: float = 0.05
    rig_run_timeout_s: float = 2.0
    operator_timeout_s: float = 1.0

    def __post_init__(self) -> None:
        checks = (
            ('control_period_s', 1e-3, 1.0),
            ('telemetry_timeout_s', self.control_period_s, 60.0),
            ('status_period_s', self.control_period_s, 60.0),
            ('start_tolerance_rad', 0.0, math.pi),
            ('command_lead_s', 0.0, 1.0),
            ('rig_run_timeout_s', self.control_period_s, 60.0),
            ('operator_timeout_s', 0.0, 60.0),
        )
        for name, low, high in checks:
            strict_float(name, getattr(self, name), low, high)


@dataclass(frozen=True)
class CommandOutcome:
    """The answer to one operator datagram: replies to the console, a task to plan, log lines."""

    replies: tuple[bytes, ...] = ()
    to_inspection: tuple[bytes, ...] = ()
    load: LoadRequest | None = None
    log: tuple[str, ...] = ()
    accepted: bool = False


@dataclass(frozen=True)
class TickOutput:
    """One control tick: datagrams to send, what the planner saw, log lines."""

    to_inspection: tuple[bytes, ...]
    to_console: tuple[bytes, ...]
    step: StepOutput | None
    q_measured_rad: np.ndarray | None
    min_clearance_m: float  # true minimum (all pairs), inf without obstacles or while idle
    log: tuple[str, ...]


@dataclass
class SessionCounters:
    """Counts reported on /diagnostics."""

    operator_datagrams: int = 0
    acks: int = 0
    naks: int = 0
    bad_datagrams: int = 0
    tag_failures: int = 0
    replays: int = 0
    telemetry_datagrams: int = 0
    bad_telemetry: int = 0
    duplicate_telemetry: int = 0
    out_of_order_telemetry: int = 0
    stale_ticks: int = 0
    steps: int = 0
    commands_sent: int = 0
    status_sent: int = 0
    heartbeats: int = 0
    deadman_pauses: int = 0
    failed_joints: list[int] = field(default_factory=list)
    link_errors: Counter[str] = field(default_factory=Counter)
    """'operator:CrcError', 'telemetry:LengthError', ...: datagrams refused by the checks."""


@dataclass(frozen=True)
class _Telemetry:
    payload: JointTelemetrySet
    received_s: float
    sender_id: int
    sequence: int


_WAITING_FOR_REST = 'waiting for the plan of the rest: holding'


class CommandRefused(PlannerError):  # noqa: N818 (a refusal, answered with a NAK)
    """An operator command that is not valid now; the reason goes into the NAK."""


class NotebookSession:
    """The task state machine and the closed-loop step of the simulation notebook."""

    def __init__(
        self,
        key: bytes,
        config: SessionConfig | None = None,
        planner_config: PlannerConfig | None = None,
    ) -> None:
        self.config = config or SessionConfig()
        self.planner_config = planner_config or PlannerConfig(
            control_period_s=self.config.control_period_s
        )
        if not math.isclose(self.planner_config.control_period_s, self.config.control_period_s):
            raise ConfigError(
                'planner_config.control_period_s',
                self.planner_config.control_period_s,
                f'the session period {self.config.control_period_s:g} s',
            )
        self._key = key
        # Strictly increasing per sender: an operator command overtaken on the link (a PAUSE
        # that arrives after the RESUME sent after it) is refused, never applied out of order.
        self._replay_guard = ReplayGuard(window=1)
        self._assembler = TaskAssembler()
        self._to_console = DatagramWriter()
        self._to_inspection = DatagramWriter(key=key)
        self.counters = SessionCounters()
        self.state = TaskState.IDLE
        self.task_id = 0
        self.fault = ''
        self.scenario: Scenario | None = None
        self.plan: PlanResult | None = None
        self.rest: RestPlan | None = None  # the plan after the prefix, once the worker has it
        self.planner: EscapeVelocityPlanner | None = None
        self.task_time_s = 0.0
        self._time_offset_s = 0.0  # task time at which the planner's reference starts
        self.progress = 0.0
        self.end_error_m = 0.0
        self.min_clearance_m = math.inf
        self.last_step: StepOutput | None = None
        self._checker: PlanningChecker | None = None
        self._telemetry: _Telemetry | None = None
        self._hold_q_rad: np.ndarray | None = None
        self._fixed_q_rad: dict[int, float] = {}  # 1-based joint -> commanded angle
        self._isolated_mask = 0  # joints given up after a failure (bit j-1 = joint j)
        self._isolated_since_s: float | None = None  # the last isolation, until the rig runs
        self._isolation_fault_seen = False  # the rig reported FAULT since that isolation
        self._task_dimension = 0
        self._rig_running = False
        self._started_s = 0.0
        self._status_due = True
        self._last_status_s = -math.inf
        self.deadman_armed = False
        self._operator_seen_s = -math.inf  # the last accepted operator datagram

    # ---- operator datagrams ------------------------------------------------------------------

    def set_sender_id(self, sender_id: int) -> None:
        """The sender id of this session's datagrams (both links; lockstep makes it the same in
        every run, see udp_link.session_sender_id)."""
        self._to_console.sender_id = self._to_inspection.sender_id = sender_id

    def on_operator_datagram(self, data: bytes, now_s: float) -> CommandOutcome:
        """Check, apply and answer one datagram from the console."""
        self.counters.operator_datagrams += 1
        try:
            datagram = decode_datagram(data, key=self._key)
        except TagError as error:
            self.counters.tag_failures += 1
            known = error.type_name in MessageType.__members__
            type_code = MessageType[error.type_name] if known else 0
            return self._nak(error.sequence, int(type_code), f'refused: {error.reason}', now_s)
        except LinkError as error:
            self.counters.bad_datagrams += 1
            self.counters.link_errors[f'operator:{type(error).__name__}'] += 1
            return CommandOutcome(log=(f'dropped a bad operator datagram: {error}',))
        if datagram.message_type not in OPERATOR_COMMAND_TYPES:
            self.counters.bad_datagrams += 1
            return self._nak(
                datagram.sequence,
                int(datagram.message_type),
                f'refused: {datagram.message_type.name} is not an operator command',
                now_s,
            )
        try:
            self._replay_guard.accept(datagram.sender_id, datagram.sequence)
        except ReplayError as error:
            self.counters.replays += 1
            return self._nak(
                datagram.sequence,
                int(datagram.message_type),
                f'refused: replayed datagram ({error.reason})',
                now_s,
            )
        try:
            load, to_inspection, log = self._apply(datagram.payload, now_s)
        except CommandRefused as refusal:
            return self._nak(datagram.sequence, int(datagram.message_type), str(refusal), now_s)
        self._operator_seen_s = now_s
        if isinstance(datagram.payload, Heartbeat):
            return CommandOutcome(log=log, accepted=True)  # not ACKed
        self.counters.acks += 1
        reply = self._to_console.encode(
            Ack(datagram.sequence, int(datagram.message_type)), _stamp_ns(now_s)
        )
        return CommandOutcome((reply,), to_inspection, load, log, accepted=True)

    def _nak(self, sequence: int, type_code: int, reason: str, now_s: float) -> CommandOutcome:
        self.counters.naks += 1
        reply = self._to_console.encode(Nak(sequence, type_code, reason), _stamp_ns(now_s))
        return CommandOutcome((reply,), log=(f'NAK {sequence}: {reason}',))

    def _apply(
        self, payload: Payload, now_s: float
    ) -> tuple[LoadRequest | None, tuple[bytes, ...], tuple[str, ...]]:
        if isinstance(payload, TaskChunk):
            return self._apply_chunk(payload), (), ()
        if isinstance(payload, EStop):
            self._enter(TaskState.ESTOPPED, 'e-stop by the operator')
            self.planner = None
            return None, (self._forward(payload, now_s),), ('E-STOP by the operator',)
        if isinstance(payload, Start):
            self._check_task(payload.task_id, 'START', (TaskState.READY,))
            self._start(now_s)
            # The first command goes out with the START, not at the next control tick: it
            # holds the measured position and brings the rig to RUN (the response time).
            assert self._hold_q_rad is not None
            first = self._hold_command(self._hold_q_rad, now_s)
            self.counters.commands_sent += 1
            return None, (self._forward(payload, now_s), first), (f'task {self.task_id} started',)
        if isinstance(payload, Heartbeat):
            return None, (), self._heartbeat(payload)
        if isinstance(payload, Pause):
            self._check_task(payload.task_id, 'PAUSE', (TaskState.RUNNING,))
            self.deadman_armed = False
            self._hold_here()
            self._enter(TaskState.PAUSED, '')
            return None, (), (f'task {self.task_id} paused',)
        if isinstance(payload, Resume):
            self._check_task(payload.task_id, 'RESUME', (TaskState.PAUSED,))
            self._require_fresh_telemetry(now_s, 'RESUME')
            self._enter(TaskState.RUNNING, '')
            return None, (self._forward(payload, now_s),), (f'task {self.task_id} resumed',)
        if isinstance(payload, Stop):
            self._check_task(
                payload.task_id, 'STOP', (TaskState.READY, TaskState.RUNNING, TaskState.PAUSED)
            )
            self._hold_here()
            self._enter(TaskState.STOPPED, 'stopped by the operator')
            return None, (), (f'task {self.task_id} stopped by the operator',)
        if isinstance(payload, ObstacleUpdate):
            self._check_task(
                payload.task_id, 'OBSTACLE_UPDATE', (TaskState.RUNNING, TaskState.PAUSED)
            )
            self._update_obstacle(payload)
            return (
                None,
                (),
                (
                    f'obstacle {payload.index} moved to {payload.position_m} '
                    f'at {payload.velocity_m_s} m/s',
                ),
            )
        raise CommandRefused(f'refused: {type(payload).__name__} not handled')

    def _heartbeat(self, heartbeat: Heartbeat) -> tuple[str, ...]:
        """Count a heartbeat of the loaded task (valid in any state); arm the deadman of a
        RUNNING or PAUSED task."""
        self._check_task(heartbeat.task_id, 'HEARTBEAT', tuple(TaskState))
        self.counters.heartbeats += 1
        arm = (
            self.state in (TaskState.RUNNING, TaskState.PAUSED)
            and self.config.operator_timeout_s > 0.0
        )
        if not arm or self.deadman_armed:
            return ()
        self.deadman_armed = True
        return (
            f'task {self.task_id}: operator heartbeat: deadman armed (the task pauses after '
            f'{self.config.operator_timeout_s:g} s without operator datagrams)',
        )

    def _check_operator_link(self, now_s: float, log: list[str]) -> None:
        """The deadman of a RUNNING task: pause it when armed and no operator datagram was
        accepted for longer than operator_timeout_s."""
        silent_s = now_s - self._operator_seen_s
        if not self.deadman_armed or silent_s <= self.config.operator_timeout_s + _TIME_EPSILON_S:
            return
        self.deadman_armed = False
        self.counters.deadman_pauses += 1
        self._hold_here()
        self._enter(
            TaskState.PAUSED, f'operator link lost: no heartbeat for {silent_s:.2f} s: holding'
        )
        log.append(f'task {self.task_id} paused: {self.fault}')

    def _forward(self, payload: EStop | Start | Resume, now_s: float) -> bytes:
        """The command for the ground inspection relay, signed: ESTOP latches its e-stop,
        START and RESUME clear the latch."""
        return self._to_inspection.encode(payload, _stamp_ns(now_s))

    def _check_task(self, task_id: int, command: str, valid: tuple[TaskState, ...]) -> None:
        if self.task_id == 0 or task_id != self.task_id:
            loaded = f'the loaded task is {self.task_id}' if self.task_id else 'no task loaded'
            raise CommandRefused(f'refused: {command}: unknown task id {task_id} ({loaded})')
        if self.state not in valid:
            raise CommandRefused(
                f'refused: {command} not valid in state {self.state.name} (valid in '
                f'{", ".join(s.name for s in valid)})'
            )

    def _apply_chunk(self, chunk: TaskChunk) -> LoadRequest | None:
        if self.state in (TaskState.RUNNING, TaskState.PAUSED):
            raise CommandRefused(
                f'refused: TASK_CHUNK: task {self.task_id} is {self.state.name}; stop it first'
            )
        if self.state is TaskState.LOADING and self.scenario is not None:
            raise CommandRefused(f'refused: TASK_CHUNK: task {self.task_id} is being planned')
        if self.state is not TaskState.LOADING or chunk.task_id != self.task_id:
            self._assembler = TaskAssembler()  # a new task replaces an unfinished upload
        try:
            text = self._assembler.add(chunk)
        except LinkError as error:
            raise CommandRefused(f'refused: TASK_CHUNK: {error}') from None
        self.task_id = chunk.task_id
        self.scenario, self.plan, self.planner, self.rest = None, None, None, None
        self.progress, self.end_error_m, self.min_clearance_m = 0.0, 0.0, math.inf
        self._enter(TaskState.LOADING, '')
        if text is None:
            return None
        try:
            scenario = scenario_from_yaml(text)
        except ScenarioError as error:
            reason = f'refused: malformed scenario: {error}'
            self._enter(TaskState.FAILED, reason)
            raise CommandRefused(reason) from None
        self.scenario = scenario
        return LoadRequest(chunk.task_id, scenario)

    def retarget(self, task_id: int, q_target_rad: np.ndarray) -> LoadRequest | None:
        """The vision baseline's target state (mark points, PnP, IK) replaces the uploaded one
        of the task being loaded: what is planned, run and judged. None when that task is no
        longer loading (replaced, refused)."""
        if (
            self.state is not TaskState.LOADING
            or task_id != self.task_id
            or (self.scenario is None or self.plan is not None)
        ):
            return None
        self.scenario = dataclasses.replace(
            self.scenario, q_target_rad=np.array(q_target_rad, dtype=float)
        )
        return LoadRequest(task_id, self.scenario)

    def refuse_load(self, task_id: int, reason: str) -> tuple[str, ...]:
        """The task being loaded cannot be planned (no target estimate): FAILED with `reason`."""
        if self.state is not TaskState.LOADING or task_id != self.task_id:
            return ()
        self._enter(TaskState.FAILED, reason)
        return (f'task {task_id} refused: {reason}',)

    def plan_ready(self, result: PlanResult) -> tuple[str, ...]:
        """Take the worker's plan: READY, or FAILED with the refusal. A stale plan is ignored."""
        if (
            self.state is not TaskState.LOADING
            or result.task_id != self.task_id
            or self.scenario is None
        ):
            return (
                f'ignored the plan of task {result.task_id} (state {self.state.name}, '
                f'task {self.task_id})',
            )
        self.plan, self.rest = result, None
        if result.reference is None:
            self._enter(TaskState.FAILED, result.refusal or 'refused')
            return (f'task {result.task_id} refused: {result.refusal}',)
        self._enter(TaskState.READY, '')
        if result.prefix is not None:
            return (
                f'task {result.task_id} ready: prefix {result.reference.label!r} until '
                f'{result.prefix.commit_s:g} s, proven clear in {result.planning_wall_s:.3f} '
                's; planning the rest from where it ends',
            )
        return (
            f'task {result.task_id} ready: reference {result.reference.label!r}, '
            f'{result.reference.timing.duration_s:.1f} s planned, chosen in '
            f'{result.planning_wall_s:.2f} s',
        )

    def rest_ready(self, rest: RestPlan) -> tuple[str, ...]:
        """Take the worker's plan of the rest (used at commit_s). A stale one is ignored."""
        plan = self.plan
        if (
            plan is None
            or plan.prefix is None
            or rest.task_id != self.task_id
            or plan.task_id != rest.task_id
            or self.rest is not None
            or self.state not in (TaskState.READY, TaskState.RUNNING, TaskState.PAUSED)
        ):
            return (
                f'ignored the plan of the rest of task {rest.task_id} (state '
                f'{self.state.name}, task {self.task_id})',
            )
        self.rest = rest
        if rest.reference is None:
            return (f'task {rest.task_id}: no plan of the rest: {rest.refusal}',)
        return (
            f'task {rest.task_id}: the rest planned from {rest.commit_s:g} s: reference '
            f'{rest.reference.label!r}, {rest.reference.timing.duration_s:.1f} s planned, '
            f'chosen in {rest.planning_wall_s:.2f} s',
        )

    def scenario_zero_s(self, now_s: float) -> float | None:
        """The simulated instant the task clock would read 0 at, if it had never paused (what
        places moving obstacles at now_s); None before START."""
        return now_s - self.task_time_s if self.planner is not None else None

    @property
    def planner_time_s(self) -> float:
        """The task clock as the current planner's reference counts it (the rest's clock
        starts at the prefix's commit_s)."""
        return self.task_time_s - self._time_offset_s

    def rest_due(self) -> bool:
        """The next step needs the plan of the rest and the worker has not delivered it yet
        (in lockstep the node holds simulated time until it has)."""
        return self._commit_due() and self.rest is None

    def _commit_due(self) -> bool:
        plan = self.plan
        return (
            self.state is TaskState.RUNNING
            and plan is not None
            and plan.prefix is not None
            and self._time_offset_s == 0.0
            and self.task_time_s >= plan.prefix.commit_s - _TIME_EPSILON_S
        )

    def _switch_to_rest(self, log: list[str]) -> None:
        """Track the rest's reference from now on: operator obstacle updates and failed joints
        carry over, on the rest's clock; FAILED when there is no plan of the rest."""
        rest, old = self.rest, self.planner
        assert rest is not None and old is not None
        if rest.reference is None:
            self._enter(TaskState.FAILED, f'no plan after the prefix: {rest.refusal}')
            log.append(self.fault)
            return
        new = EscapeVelocityPlanner(rest.scenario, self.planner_config, rest.reference)
        for index, obstacle in enumerate(old.obstacles):
            new.update_obstacle(
                index,
                obstacle.position_m + obstacle.velocity_m_s * rest.commit_s,
                obstacle.velocity_m_s,
                0.0,
            )
        for joint in old.failed_joints:
            new.fail_joint(joint)
        self.planner, self._time_offset_s = new, rest.commit_s
        specs = tuple(o.spec for o in new.obstacles)
        self._checker = (
            PlanningChecker(dataclasses.replace(rest.scenario, obstacles=specs)) if specs else None
        )
        log.append(
            f'task {self.task_id}: tracking the rest from {rest.commit_s:g} s '
            f'({rest.reference.label!r})'
        )

    def _require_fresh_telemetry(self, now_s: float, command: str) -> _Telemetry:
        """The latest telemetry, refusing a command when it is older than rig_run_timeout_s
        (the loop itself holds on anything older than telemetry_timeout_s)."""
        telemetry = self._telemetry
        if telemetry is None:
            raise CommandRefused(f'refused: {command}: no joint telemetry from the rig')
        age = now_s - telemetry.received_s
        if age > self.config.rig_run_timeout_s + _TIME_EPSILON_S:
            raise CommandRefused(f'refused: {command}: joint telemetry stale ({age:.3f} s old)')
        return telemetry

    def _start(self, now_s: float) -> None:
        assert self.plan is not None and self.plan.reference is not None
        scenario = self.plan.scenario
        telemetry = self._require_fresh_telemetry(now_s, 'START')
        q = np.array(telemetry.payload.positions_rad)
        off = np.abs(q - scenario.q_initial_rad)
        far = [int(j) + 1 for j in np.flatnonzero(off > self.config.start_tolerance_rad)]
        if far:
            raise CommandRefused(
                f"refused: START: the arm is not at the task's initial configuration (joints "
                f'{far} off by {[round(math.degrees(off[j - 1]), 3) for j in far]} deg, '
                f'tolerance {math.degrees(self.config.start_tolerance_rad):g} deg)'
            )
        self.planner = EscapeVelocityPlanner(scenario, self.planner_config, self.plan.reference)
        self._time_offset_s = 0.0
        self._checker = PlanningChecker(scenario) if scenario.obstacles else None
        self._task_dimension = self.planner.task_dimension
        self._fixed_q_rad = dict(scenario.locked_joints_rad)
        self._isolated_mask, self._isolated_since_s = 0, None
        self.task_time_s = 0.0
        self._hold_q_rad = q
        self._rig_running = False
        self._started_s = now_s
        self.deadman_armed = False
        self._enter(TaskState.RUNNING, '')

    def _hold_here(self) -> None:
        if self._telemetry is not None:
            self._hold_q_rad = np.array(self._telemetry.payload.positions_rad)

    def _update_obstacle(self, update: ObstacleUpdate) -> None:
        assert self.planner is not None
        try:
            self.planner.update_obstacle(
                update.index,
                np.array(update.position_m),
                np.array(update.velocity_m_s),
                self.planner_time_s,
            )
        except PlannerError as error:
            raise CommandRefused(f'refused: OBSTACLE_UPDATE: {error}') from None
        scenario = self.planner.scenario
        specs = tuple(o.spec for o in self.planner.obstacles)
        self._checker = PlanningChecker(dataclasses.replace(scenario, obstacles=specs))

    # ---- telemetry and ticks -----------------------------------------------------------------

    def on_telemetry_datagram(self, data: bytes, now_s: float) -> tuple[str, ...]:
        """Keep the latest joint telemetry from the ground inspection; bad ones are counted."""
        try:
            datagram = decode_datagram(data, verify_tag=False)
        except LinkError as error:
            self.counters.bad_telemetry += 1
            self.counters.link_errors[f'telemetry:{type(error).__name__}'] += 1
            return (f'dropped a bad telemetry datagram: {error}',)
        if not isinstance(datagram.payload, JointTelemetrySet):
            return ()  # ACK/NAK of the relay: counted by the node, no state
        self.counters.telemetry_datagrams += 1
        latest = self._telemetry
        if (
            latest is not None
            and latest.sender_id == datagram.sender_id
            and datagram.sequence == latest.sequence
        ):
            self.counters.duplicate_telemetry += 1
            return (f'dropped duplicate telemetry (sequence {datagram.sequence})',)
        if latest is not None and (
            datagram.payload.sim_time_s < latest.payload.sim_time_s
            or (latest.sender_id == datagram.sender_id and datagram.sequence < latest.sequence)
        ):
            self.counters.out_of_order_telemetry += 1
            return (
                f'dropped out-of-order telemetry stamped {datagram.payload.sim_time_s:.3f} s '
                f'(sequence {datagram.sequence})',
            )
        self._telemetry = _Telemetry(
            datagram.payload, now_s, datagram.sender_id, datagram.sequence
        )
        return ()

    @property
    def telemetry(self) -> JointTelemetrySet | None:
        """The latest joint telemetry received."""
        return self._telemetry.payload if self._telemetry else None

    def telemetry_age_s(self, now_s: float) -> float:
        """Age of the latest joint telemetry (inf before the first)."""
        return math.inf if self._telemetry is None else now_s - self._telemetry.received_s

    def tick(self, now_s: float) -> TickOutput:
        """One control period: step the planner on the latest measurement, emit commands."""
        log: list[str] = []
        commands: list[bytes] = []
        step: StepOutput | None = None
        q_measured = np.array(self._telemetry.payload.positions_rad) if self._telemetry else None
        if self.state is TaskState.RUNNING:
            self._check_operator_link(now_s, log)
        if self.state is TaskState.RUNNING:
            step = self._running_tick(now_s, commands, log)
        elif self.state in HOLDING_STATES and self._hold_q_rad is not None:
            commands.append(self._hold_command(self._hold_q_rad, now_s))
        self.counters.commands_sent += len(commands)
        to_console = []
        period_s = self.config.status_period_s - _TIME_EPSILON_S
        if self._status_due or now_s - self._last_status_s >= period_s:
            to_console.append(self._status_datagram(now_s))
        return TickOutput(
            tuple(commands),
            tuple(to_console),
            step,
            q_measured,
            self.min_clearance_m if step is not None else math.inf,
            tuple(log),
        )

    def _running_tick(
        self, now_s: float, commands: list[bytes], log: list[str]
    ) -> StepOutput | None:
        assert self.planner is not None
        age = self.telemetry_age_s(now_s)
        if age > self.config.telemetry_timeout_s + _TIME_EPSILON_S:
            self.counters.stale_ticks += 1
            stale = f'joint telemetry stale ({age:.3f} s old): holding'
            if self.fault != stale.split(' (')[0]:
                log.append(stale)
            self.fault = 'joint telemetry stale: holding'
            assert self._hold_q_rad is not None
            commands.append(self._hold_command(self._hold_q_rad, now_s))
            return None
        assert self._telemetry is not None
        telemetry = self._telemetry.payload
        q = np.array(telemetry.positions_rad)
        self._hold_q_rad = q
        if self.fault == 'joint telemetry stale: holding':
            self.fault = ''
            log.append('joint telemetry back: tracking again')
        if telemetry.rig_state is RigState.RUN:
            self._rig_running = True
        elif not self._rig_running:
            # The command stream makes the relay send RUN (which also clears a start-up FAULT
            # or e-stop of the central controller): hold until the rig runs.
            waited_s = now_s - self._started_s
            if waited_s > self.config.rig_run_timeout_s + _TIME_EPSILON_S:
                self._enter(
                    TaskState.FAILED,
                    f'the rig did not enter RUN within '
                    f'{self.config.rig_run_timeout_s:g} s (it reports '
                    f'{telemetry.rig_state.name})',
                )
                log.append(self.fault)
            commands.append(self._hold_command(q, now_s))
            return None
        elif telemetry.rig_state is RigState.ESTOP:
            self._enter(TaskState.ESTOPPED, 'the rig reports an e-stop')
            log.append(self.fault)
            commands.append(self._hold_command(q, now_s))
            return None
        stop_reason = self._apply_joint_faults(telemetry, q, now_s, log)
        if stop_reason:
            self._hold_q_rad = q
            self._enter(TaskState.STOPPED, stop_reason)
            log.append(stop_reason)
            commands.append(self._hold_command(q, now_s))
            return None
        if self._held_for_fault(telemetry, now_s, log):
            commands.append(self._hold_command(q, now_s))
            return None
        if self._commit_due():
            if self.rest is None:  # free-running: the worker is late; lockstep never gets here
                if self.fault != _WAITING_FOR_REST:
                    self.fault = _WAITING_FOR_REST
                    log.append(f'{_WAITING_FOR_REST} at {self.task_time_s:.2f} s')
                commands.append(self._hold_command(q, now_s))
                return None
            if self.fault == _WAITING_FOR_REST:
                self.fault = ''
            self._switch_to_rest(log)
            if self.state is not TaskState.RUNNING:
                commands.append(self._hold_command(q, now_s))
                return None
        step_time_s = self.planner_time_s
        step = self.planner.step(step_time_s, q)
        self.counters.steps += 1
        self.task_time_s += self.config.control_period_s
        self.last_step = step
        self.progress = min(max(step.progress, 0.0), 1.0)
        self.end_error_m = step.goal_error_m
        self.min_clearance_m = (
            self._checker.min_clearance_m(q, step_time_s) if self._checker else math.inf
        )
        if step.status is PlanStatus.RUNNING:
            commands.append(self._command(q, step.qdot_rad_s, now_s))
        else:
            self._hold_q_rad = q
            commands.append(self._hold_command(q, now_s))
            if step.status is PlanStatus.REACHED:  # with failed joints, the reason says so
                self._enter(TaskState.SUCCEEDED, step.reason if self.planner.failed_joints else '')
            else:
                self._enter(TaskState.FAILED, step.reason)
            log.append(
                f'task {self.task_id} {self.state.name}: {step.reason} (end error '
                f'{step.goal_error_m * 1000:.2f} mm at t = {self.task_time_s:.2f} s)'
            )
        return step

    def _apply_joint_faults(
        self, telemetry: JointTelemetrySet, q: np.ndarray, now_s: float, log: list[str]
    ) -> str:
        """Lock the joints whose faults mean they cannot move and, when the rest can still do
        the task, isolate them; the reason when it cannot (see the module docstring)."""
        assert self.planner is not None
        new: list[int] = []
        failed: list[str] = []  # 'joint 4 failed (TRACKING_ERROR) at -54.3 deg'
        for index, faults in enumerate(telemetry.joint_faults):
            joint = index + 1
            if not faults & FAIL_JOINT_FAULTS or joint in self.counters.failed_joints:
                continue
            self.counters.failed_joints.append(joint)
            new.append(joint)
            if joint in self._fixed_q_rad:
                log.append(f'locked joint {joint} reports {faults!r}: isolated')
                continue
            self.planner.fail_joint(joint)
            self._fixed_q_rad[joint] = float(q[index])
            failed.append(
                f'joint {joint} failed ({(faults & FAIL_JOINT_FAULTS).name}) at '
                f'{math.degrees(q[index]):.1f} deg'
            )
        if not new:
            return ''
        what = ', '.join(failed)
        moving = [int(j) + 1 for j in np.flatnonzero(self.planner.active)]
        if failed and (not moving or self.planner.task_dimension < self._task_dimension):
            return (
                f'{what}: the remaining {len(moving)} joints span '
                f'{self.planner.task_dimension} task dimensions of '
                f'{self._task_dimension}: task infeasible, holding'
            )
        if failed:
            q_locked = q.copy()
            for joint, angle in self._fixed_q_rad.items():
                q_locked[joint - 1] = angle
            reach = self.planner.target_reachability(q_locked)
            working = ', '.join(str(j) for j in moving)
            closest = f'closest {reach.closest_error_m * 1000:.1f} mm'
            if not reach.reachable:
                return (
                    f'{what}: the target is out of reach of joints {working} ({closest}): '
                    'task infeasible, holding'
                )
            log.append(
                f'{what}: locked and isolated; the target is within reach of joints '
                f'{working} ({closest}): they carry on once the rig runs without it'
            )
        for joint in new:
            self._isolated_mask |= 1 << (joint - 1)
        self._isolated_since_s, self._isolation_fault_seen = now_s, False
        return ''

    def _held_for_fault(self, telemetry: JointTelemetrySet, now_s: float, log: list[str]) -> bool:
        """Whether this tick holds for a rig FAULT: after an isolation, until the rig runs
        again (at most rig_run_timeout_s); any other FAULT ends the task (FAILED)."""
        timeout_s = self.config.rig_run_timeout_s + _TIME_EPSILON_S
        since = self._isolated_since_s
        if telemetry.rig_state is RigState.FAULT:
            if since is None:
                self._enter(TaskState.FAILED, 'the rig reports a fault')
                log.append(self.fault)
            elif now_s - since > timeout_s:
                isolated = [
                    j for j in range(1, N_JOINTS + 1) if self._isolated_mask >> (j - 1) & 1
                ]
                self._enter(
                    TaskState.FAILED,
                    f'the rig did not clear its fault within '
                    f'{self.config.rig_run_timeout_s:g} s of isolating joints {isolated} '
                    '(it reports FAULT)',
                )
                log.append(self.fault)
            self._isolation_fault_seen = True
            return True
        if since is not None and (self._isolation_fault_seen or now_s - since > timeout_s):
            if self._isolation_fault_seen:
                log.append(
                    f'the rig runs again ({telemetry.rig_state.name}) with the failed '
                    f'joints isolated (mask 0x{self._isolated_mask:02X}): tracking with '
                    'the rest'
                )
            self._isolated_since_s = None
        return False

    def _hold_command(self, q_rad: np.ndarray, now_s: float) -> bytes:
        """The command that holds `q_rad` (zero velocity)."""
        return self._command(q_rad, np.zeros(N_JOINTS), now_s)

    def _command(self, q_rad: np.ndarray, qdot_rad_s: np.ndarray, now_s: float) -> bytes:
        position = q_rad + qdot_rad_s * self.config.command_lead_s
        for joint, angle in self._fixed_q_rad.items():
            position[joint - 1] = angle
        payload = JointCommandSet(
            now_s, tuple(position.tolist()), tuple(qdot_rad_s.tolist()), self._isolated_mask
        )
        return self._to_inspection.encode(payload, _stamp_ns(now_s))

    def _enter(self, state: TaskState, fault: str) -> None:
        if state != self.state or fault != self.fault:
            self._status_due = True
        self.state = state
        self.fault = fault

    def status(self) -> Status:
        """The Status payload of the session now."""
        clearance = min(self.min_clearance_m, CLEARANCE_CAP_M)
        return Status(
            self.task_id, self.state, self.progress, clearance, self.end_error_m, self.fault
        )

    def due_status(self, now_s: float) -> tuple[bytes, ...]:
        """The STATUS of a state change now rather than at the next tick (READY: the console
        starts the task at once), or nothing when there is none."""
        return (self._status_datagram(now_s),) if self._status_due else ()

    def _status_datagram(self, now_s: float) -> bytes:
        self._status_due = False
        self._last_status_s = now_s
        self.counters.status_sent += 1
        return self._to_console.encode(self.status(), _stamp_ns(now_s))


def _stamp_ns(now_s: float) -> int:
    return max(0, round(now_s * 1e9))
