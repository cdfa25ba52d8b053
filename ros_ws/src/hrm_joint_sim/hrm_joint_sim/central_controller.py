"""Central controller core: joint-bus BC, ground-bus RT 10, rig state machine, safe hold.

Rig state, evaluated at the start of each minor frame (highest priority first):

    ESTOP          latched by RigCommand ESTOP; only RigCommand RUN clears it
    FAULT          latched when a joint is offline (answered once, then silent on both buses
                   for `offline_after_frames` frames) or reports a servo fault (tracking
                   error, encoder); RigCommand RUN clears it once no joint is faulty. A joint
                   that has never answered (still starting) is not online (see the mask in
                   GroundHealth) but does not fault the rig: it stays in HOLD.
                   Joints in the isolated mask of the current ground command (given up by
                   the notebook after a failure) neither latch nor keep FAULT: with a non-zero
                   mask RUN clears it once no other joint is faulty and every joint that
                   faulted the rig since it was latched is isolated.
    HOLD           latched by RigCommand HOLD until RigCommand RUN; also the start-up state
                   until every joint that is not isolated has answered and the first ground
                   joint command arrived
    WATCHDOG_HOLD  no new ground joint command (a new sequence number) within `watchdog_s`
    RUN            tracking the latest ground joint commands

A new ground joint command that starts a command stream does not wait for the next minor frame:
one that finds the rig waiting (HOLD or WATCHDOG_HOLD), or the first after a RigCommand RUN (the
relay sends RUN before each stream: the operator's START). The node calls `send_on_new_command`,
the state is evaluated at once and, in RUN, every joint gets its command as aperiodic transfers
(see hrm_msgs_py.mil1553.bus_controller). The rest of a stream takes the periodic frames.

In every state but RUN each joint gets a HOLD command (it stops within its acceleration limit and
holds), and so does an isolated joint in RUN. In RUN each other joint gets TRACK with the
set-point extrapolated from the ground command by its velocity, for at most
`command_extrapolation_s` after the command arrived, so the joints follow a smooth path between
20 Hz ground commands.

Ground bus (this controller is RT `CENTRAL_CONTROLLER_GROUND_RT_ADDRESS`): SA 1 ground joint
commands (a repeated sequence number is accepted but does not feed the watchdog; an older one,
within half the u16 range, is a replay: refused with message error and counted), SA 2 rig
command (a repeat of the last sequence is ignored), SA 3 joint state, SA 4 health.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field, replace
from typing import ClassVar

from hrm_joint_sim.bus_schedule import (
    ScheduleConfig,
    TransferKind,
    aperiodic_commands,
    minor_frame,
    transfer_joint,
)
from hrm_msgs_py.errors import ConfigError, LinkError
from hrm_msgs_py.mil1553 import (
    BcStep,
    Bus,
    BusController,
    BusSegment,
    Dispatch,
    Outcome,
    PlannedTransfer,
    RemoteTerminal,
    Send,
    TransferResult,
    decode_bc_segment,
    transfer_time_us,
)
from hrm_msgs_py.protocol.ground_bus import (
    GROUND_HEALTH_WORDS,
    GROUND_JOINT_COMMANDS_WORDS,
    GROUND_JOINT_STATE_WORDS,
    RIG_COMMAND_WORDS,
    SA_GROUND_HEALTH,
    SA_GROUND_JOINT_COMMANDS,
    SA_GROUND_JOINT_STATE,
    SA_RIG_COMMAND,
    BusHealth,
    GroundHealth,
    GroundJointCommands,
    GroundJointState,
    RigCommandMessage,
    saturate_u16,
)
from hrm_msgs_py.protocol.joint_bus import JointCommand, JointTelemetry, unwrap_sample_time_s
from hrm_msgs_py.protocol.states import JointFault, JointMode, RigCommand, RigState
from hrm_msgs_py.topics import CENTRAL_CONTROLLER_GROUND_RT_ADDRESS, JOINT_COUNT, JOINT_RT_ADDRESS

SERVO_FAULTS = JointFault.TRACKING_ERROR | JointFault.ENCODER
"""Joint faults that put the rig in FAULT (the others are informational)."""


@dataclass(frozen=True)
class CentralConfig:
    """Configuration of the central controller core (times in simulated seconds)."""

    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)
    response_timeout_s: float | None = 0.02  # None: the 1553B timing model (lockstep)
    watchdog_s: float = 0.5
    command_extrapolation_s: float = 0.1
    offline_after_frames: int = 2
    initial_positions_rad: tuple[float, ...] = (0.0,) * JOINT_COUNT

    def __post_init__(self) -> None:
        frame = self.schedule.minor_frame_s
        if self.response_timeout_s is not None and not (
            math.isfinite(self.response_timeout_s)
            and 1e-4 <= self.response_timeout_s <= 0.45 * frame
        ):
            raise ConfigError(
                'response_timeout_s',
                self.response_timeout_s,
                f'in [1e-4, 0.45 * minor_frame_s = {0.45 * frame}] s (a command '
                'and its retry must fit in one frame)',
            )
        if not (math.isfinite(self.watchdog_s) and 2 * frame <= self.watchdog_s <= 60.0):
            raise ConfigError('watchdog_s', self.watchdog_s, f'in [{2 * frame}, 60] s')
        if not (
            math.isfinite(self.command_extrapolation_s)
            and 0.0 <= self.command_extrapolation_s <= self.watchdog_s
        ):
            raise ConfigError(
                'command_extrapolation_s',
                self.command_extrapolation_s,
                f'in [0, watchdog_s = {self.watchdog_s}] s',
            )
        if not 1 <= self.offline_after_frames <= 1000:
            raise ConfigError('offline_after_frames', self.offline_after_frames, '1..1000')
        if len(self.initial_positions_rad) != JOINT_COUNT or not all(
            math.isfinite(q) for q in self.initial_positions_rad
        ):
            raise ConfigError(
                'initial_positions_rad', self.initial_positions_rad, f'{JOINT_COUNT} finite angles'
            )


SAMPLE_HISTORY = 4  # telemetry samples kept per joint: stamps reach back over lagging joints


@dataclass
class JointRecord:
    """What the central controller knows of one joint from its polled telemetry."""

    position_rad: float
    velocity_rad_s: float = 0.0
    faults: JointFault = JointFault.NONE
    sample_time_s: float | None = None  # when the joint measured its last telemetry (sim)
    # (sample time, position) of the last SAMPLE_HISTORY samples, oldest first
    samples: deque[tuple[float, float]] = field(
        default_factory=lambda: deque(maxlen=SAMPLE_HISTORY)
    )
    telemetry_time_s: float | None = None
    silent_frames: int = 0
    offline_since_s: float | None = None  # when it was last declared offline (sim)
    servo_fault_since_s: float | None = None  # first telemetry of its current servo fault (sim)
    terminal_flag_since_s: float | None = None  # first answer with the terminal flag set (sim)
    bit_word: int = 0
    last_silent_frame: int = -1


@dataclass(frozen=True)
class JointStateSample:
    """Joint positions and velocities after a completed minor frame (for /joint_states)."""

    time_s: float
    positions_rad: tuple[float, ...]
    velocities_rad_s: tuple[float, ...]


def _sequence_newer(sequence: int, last: int) -> bool:
    """u16 serial-number comparison: True when `sequence` is ahead of `last`."""
    return 0 < (sequence - last) % 0x10000 < 0x8000


class GroundRtApplication:
    """The central controller's ground-bus subaddresses (see the module docstring)."""

    receive_word_counts: ClassVar[dict[int, int]] = {
        SA_GROUND_JOINT_COMMANDS: GROUND_JOINT_COMMANDS_WORDS,
        SA_RIG_COMMAND: RIG_COMMAND_WORDS,
    }
    transmit_word_counts: ClassVar[dict[int, int]] = {
        SA_GROUND_JOINT_STATE: GROUND_JOINT_STATE_WORDS,
        SA_GROUND_HEALTH: GROUND_HEALTH_WORDS,
    }

    def __init__(self, controller: CentralController) -> None:
        self.controller = controller

    def receive(self, subaddress: int, data: tuple[int, ...], now_s: float) -> bool:
        """Ground joint commands or a rig command; False refuses it (message error)."""
        try:
            if subaddress == SA_GROUND_JOINT_COMMANDS:
                return self.controller.ground_joint_commands(
                    GroundJointCommands.from_words(data), now_s
                )
            message = RigCommandMessage.from_words(data)
        except LinkError as error:
            self.controller.record_bad_ground_message(subaddress, error)
            return False
        self.controller.rig_command(message.command, message.sequence, now_s)
        return True

    def transmit(self, subaddress: int, now_s: float) -> list[int]:
        """Joint state (SA 3) or health (SA 4), from the transmit buffers."""
        state, health = self.controller.ground_transmit_buffers()
        if subaddress == SA_GROUND_JOINT_STATE:
            return state.to_words()
        return health.to_words()

    def subsystem_fault(self) -> bool:
        """The rig is in FAULT."""
        return self.controller.rig_state is RigState.FAULT

    def bit_word(self) -> int:
        """Rig state in the low byte, joints-online mask in the high byte."""
        return int(self.controller.rig_state) | (self.controller.joints_online_mask() << 8)

    def synchronize(self, data: int | None, now_s: float) -> None:
        """Counted only: the joint bus keeps its own frame timing."""
        self.controller.counts['ground_synchronize'] += 1

    def reset(self, now_s: float) -> None:
        """Counted only: a terminal reset never clears an e-stop or a fault."""
        self.controller.counts['ground_reset'] += 1


def frame_stamp_s(
    sample_times_s: Collection[float], frame_start_s: float, max_spread_s: float
) -> float | None:
    """The stamp of a frame's joint state: the earliest sample time of the joints that answered
    (the frame start when none did); None when their own clocks were more than `max_spread_s`
    apart (a starved process), since no instant is then bracketed by every joint's samples."""
    if not sample_times_s:
        return frame_start_s
    earliest = min(sample_times_s)
    return None if max(sample_times_s) - earliest > max_spread_s else earliest


def position_at_stamp(
    stamp_s: float, samples: Sequence[tuple[float, float]], velocity_rad_s: float
) -> float:
    """A joint's position at `stamp_s` from its last (sample time, position) pairs, oldest first.

    Interpolated between the two samples around the stamp: a linear interpolant of samples of a
    motion never faster than v_max is itself never faster, so finite differences of stamped
    positions stay within the joint's speed limit. Before the oldest sample (a joint that just
    came online) it is brought back along the reported velocity; after the newest, held.
    """
    history = list(samples)
    if stamp_s >= history[-1][0]:
        return history[-1][1]
    for i in range(len(history) - 2, -1, -1):
        (t_a, q_a), (t_b, q_b) = history[i], history[i + 1]
        if t_a <= stamp_s:
            return q_a + (stamp_s - t_a) / (t_b - t_a) * (q_b - q_a)
    oldest_s, oldest_rad = history[0]
    return oldest_rad - velocity_rad_s * (oldest_s - stamp_s)


def missed_frames(since_first_start_s: float, frames_started: int, minor_frame_s: float) -> int:
    """Minor frames the schedule had by now that never started: a frame timer that runs late
    (an overloaded host) skips frames. Counted against the schedule from the first frame: a
    frame started late, but before the next one was due, is not missed (jitter)."""
    due = math.floor(since_first_start_s / minor_frame_s + 1e-6) + 1
    return max(0, due - frames_started)


class CentralController:
    """BC of the joint bus and RT of the ground bus; pure, driven by the node's callbacks."""

    def __init__(self, config: CentralConfig) -> None:
        self.config = config
        joints = config.schedule.joints
        self.bc = BusController(
            tuple(JOINT_RT_ADDRESS[j] for j in joints),
            Dispatch.WHOLE_FRAME,
            config.response_timeout_s,
        )
        self.ground_rt = RemoteTerminal(
            CENTRAL_CONTROLLER_GROUND_RT_ADDRESS, GroundRtApplication(self)
        )
        self.joints: dict[int, JointRecord] = {
            j: JointRecord(config.initial_positions_rad[j - 1]) for j in joints
        }
        self.counts: Counter[str] = Counter()
        """ground_commands_new / _repeated / _replayed, bad_ground_messages, rig_commands,
        bad_telemetry, frames, missed_frames, watchdog_holds, ..."""
        self.rig_state = RigState.HOLD
        self._all_joints_mask = sum(1 << (j - 1) for j in joints)
        self._latched: RigState | None = None
        self._fault_joints: set[int] = set()  # joints that faulted the rig since the latch
        self._ground_command: GroundJointCommands | None = None
        self._ground_command_time_s: float | None = None
        # Since send_on_new_command last looked: a new ground command; a RigCommand RUN (the
        # next command starts a stream).
        self._new_command = False
        self._run_commanded = False
        self._applied_sequence = 0
        self._last_rig_sequence: int | None = None
        self._frame_index = 0
        self._frame_start_s = 0.0
        self._first_frame_s = 0.0
        self._sample: JointStateSample | None = None
        self._frame_publish_pending = False
        self.last_fault_reason = ''
        self.fault_latched_s: float | None = None  # when FAULT was last latched (sim)
        self.last_bad_ground_message = ''
        self.ground_busy_us: dict[Bus, float] = dict.fromkeys(Bus, 0.0)
        self._ground_buffers: tuple[GroundJointState, GroundHealth] | None = None

    # ---- ground bus --------------------------------------------------------------------------

    def on_ground_segment(self, bus: Bus, segment: BusSegment, now_s: float) -> BusSegment | None:
        """A segment seen on the ground bus; returns this RT's answer (and accounts bus time)."""
        bus = Bus(bus)
        answer = self.ground_rt.on_bc_segment(bus, segment, now_s)
        if segment.source == 'bc':
            try:
                head = decode_bc_segment(segment)
            except LinkError:
                return answer
            mine = head.command.rt_address == CENTRAL_CONTROLLER_GROUND_RT_ADDRESS
            responded = answer is not None or not mine or not head.expected_status_addresses
            self.ground_busy_us[bus] += (
                transfer_time_us(head.command, head.tx_command, responded, self.bc.timing)
                + self.bc.timing.intermessage_gap_us
            )
        return answer

    def ground_joint_commands(self, message: GroundJointCommands, now_s: float) -> bool:
        """Take a ground joint command set; a replayed (older) sequence is refused."""
        if self._ground_command is not None:
            last = self._ground_command.sequence
            if message.sequence == last:
                self.counts['ground_commands_repeated'] += 1
                return True
            if not _sequence_newer(message.sequence, last):
                self.counts['ground_commands_replayed'] += 1
                return False
        self.counts['ground_commands_new'] += 1
        self._ground_command = message
        self._ground_command_time_s = now_s
        self._new_command = True
        return True

    def rig_command(self, command: RigCommand, sequence: int, now_s: float) -> None:
        """Apply a rig command (a repeat of the last sequence is ignored)."""
        if sequence == self._last_rig_sequence:
            self.counts['rig_commands_repeated'] += 1
            return
        self._last_rig_sequence = sequence
        self.counts[f'rig_command_{command.name.lower()}'] += 1
        if command is RigCommand.ESTOP:
            self._latched = RigState.ESTOP
        elif command is RigCommand.HOLD:
            if self._latched is None:
                self._latched = RigState.HOLD
        elif self._latched is not RigState.FAULT or self._fault_clearable():
            self._run_commanded = True
            self._latched = None
            self._fault_joints.clear()
            self.last_fault_reason = ''
        self._update_state(now_s)

    def record_bad_ground_message(self, subaddress: int, error: LinkError) -> None:
        """Count an undecodable ground message (it changes no state)."""
        self.counts['bad_ground_messages'] += 1
        self.last_bad_ground_message = f'SA{subaddress}: {type(error).__name__}: {error}'

    def swap_ground_buffers(self) -> None:
        """Load the ground transmit buffers (SA 3, SA 4) from the current state.

        A real RT double-buffers its transmit subaddresses so a BC never reads a half-updated
        message; in lockstep the node swaps at the start of every instant, so what the ground BC
        reads within an instant does not depend on the order of that instant's joint answers.
        Without swaps (wall clock) the buffers follow the state live.
        """
        self._ground_buffers = (self.ground_joint_state(), self.ground_health())

    def ground_transmit_buffers(self) -> tuple[GroundJointState, GroundHealth]:
        """What SA 3 and SA 4 answer now."""
        if self._ground_buffers is not None:
            return self._ground_buffers
        return self.ground_joint_state(), self.ground_health()

    def ground_joint_state(self) -> GroundJointState:
        """SA 3 payload: frame counter, applied sequence, measured joint state."""
        positions, velocities = self._vectors()
        return GroundJointState(
            self._frame_index & 0xFFFF, self._applied_sequence, positions, velocities
        )

    def ground_health(self) -> GroundHealth:
        """SA 4 payload: rig state, joint faults (OFFLINE added for a joint declared offline),
        online mask, joint-bus counters."""
        faults = tuple(
            (self.joints[j].faults | (JointFault.OFFLINE if self._offline(j) else JointFault.NONE))
            if j in self.joints
            else JointFault.NONE
            for j in range(1, JOINT_COUNT + 1)
        )
        return GroundHealth(
            self.rig_state,
            faults,
            self.joints_online_mask(),
            self.bus_health(Bus.A),
            self.bus_health(Bus.B),
        )

    def bus_health(self, bus: Bus) -> BusHealth:
        """Joint-bus counters of one channel, saturated to u16."""
        counts = self.bc.counts[bus]
        return BusHealth(
            saturate_u16(counts['transfers']),
            saturate_u16(counts['no_responses']),
            saturate_u16(self.bc.failed_answers(bus)),
            saturate_u16(counts['retries']),
        )

    def joints_online_mask(self) -> int:
        """Bit j-1 set when joint j answered within the last `offline_after_frames` frames."""
        mask = 0
        for joint, record in self.joints.items():
            if record.telemetry_time_s is not None and (
                record.silent_frames < self.config.offline_after_frames
            ):
                mask |= 1 << (joint - 1)
        return mask

    def isolated_mask(self) -> int:
        """Bit j-1 set when the current ground command isolates joint j (the notebook gave it
        up): it is held, and its faults no longer fault the rig."""
        return 0 if self._ground_command is None else self._ground_command.isolated_mask

    def is_isolated(self, joint: int) -> bool:
        """Joint `joint` (1-based) is in the current isolated mask."""
        return bool(self.isolated_mask() & (1 << (joint - 1)))

    # ---- joint bus ---------------------------------------------------------------------------

    def start_frame(self, now_s: float) -> list[Send]:
        """Start the next minor frame: update the rig state, command and poll every joint.

        A previous frame still open is closed first (its leftovers are no-responses) so its
        joint state is still published.
        """
        self._absorb(self.bc.end_frame(now_s), now_s)
        self._update_state(now_s)
        if not self.counts['frames']:
            self._first_frame_s = now_s
        self.counts['frames'] += 1
        self.counts['missed_frames'] = max(
            self.counts['missed_frames'],
            missed_frames(
                now_s - self._first_frame_s,
                self.counts['frames'],
                self.config.schedule.minor_frame_s,
            ),
        )
        self._frame_start_s = now_s
        transfers: list[PlannedTransfer] = []
        for transfer in minor_frame(self.config.schedule, self._frame_index):
            if transfer.kind is TransferKind.SYNC:
                frames = self.config.schedule.frames_per_major
                transfer = replace(transfer, data=((self._frame_index // frames) & 0xFFFF,))
            elif transfer.kind is TransferKind.JOINT_COMMAND:
                transfer = self._with_command(transfer, now_s)
            transfers.append(transfer)
        self._frame_index += 1
        if self.rig_state is RigState.RUN and self._ground_command is not None:
            self._applied_sequence = self._ground_command.sequence
        step = self.bc.start_frame(transfers, now_s)
        self._frame_publish_pending = True
        self._absorb(step, now_s)
        return list(step.sends)

    def _with_command(self, transfer: PlannedTransfer, now_s: float) -> PlannedTransfer:
        """A JOINT COMMAND transfer carrying its joint's command now."""
        command = self.joint_command(transfer_joint(transfer), now_s)
        return replace(transfer, data=tuple(command.to_words()))

    def send_on_new_command(self, now_s: float) -> list[Send]:
        """The aperiodic joint commands of a new ground command that starts a stream (module
        docstring); nothing for the rest of a stream, or while the rig stays held."""
        if not self._new_command:
            return []
        starts = self._run_commanded or self.rig_state is not RigState.RUN
        self._new_command = self._run_commanded = False
        if not starts:
            return []
        self._update_state(now_s)
        if self.rig_state is not RigState.RUN:
            return []
        self._applied_sequence = self._ground_command.sequence
        transfers = [
            self._with_command(t, now_s) for t in aperiodic_commands(self.config.schedule)
        ]
        self.counts['aperiodic_starts'] += 1
        step = self.bc.send_aperiodic(transfers, now_s)
        self._absorb(step, now_s)
        return list(step.sends)

    def on_joint_segment(self, bus: Bus, segment: BusSegment, now_s: float) -> list[Send]:
        """An RT answer on the joint bus."""
        step = self.bc.on_rt_segment(bus, segment, now_s)
        self._absorb(step, now_s)
        return list(step.sends)

    def poll(self, now_s: float) -> list[Send]:
        """Deadline check of the open transfer."""
        step = self.bc.poll(now_s)
        self._absorb(step, now_s)
        return list(step.sends)

    def take_joint_state(self) -> JointStateSample | None:
        """The joint state of the frame just completed, once per frame."""
        sample, self._sample = self._sample, None
        return sample

    def joint_command(self, joint: int, now_s: float) -> JointCommand:
        """The command for `joint` in the current rig state."""
        record = self.joints[joint]
        command = self._ground_command
        if self.rig_state is not RigState.RUN or command is None or self.is_isolated(joint):
            return JointCommand(JointMode.HOLD, record.position_rad, 0.0)
        elapsed_s = min(
            max(now_s - self._ground_command_time_s, 0.0), self.config.command_extrapolation_s
        )
        velocity = command.velocities_rad_s[joint - 1]
        return JointCommand(
            JointMode.TRACK, command.positions_rad[joint - 1] + velocity * elapsed_s, velocity
        )

    # ---- internals ---------------------------------------------------------------------------

    def _vectors(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        positions = tuple(
            self.joints[j].position_rad
            if j in self.joints
            else self.config.initial_positions_rad[j - 1]
            for j in range(1, JOINT_COUNT + 1)
        )
        velocities = tuple(
            self.joints[j].velocity_rad_s if j in self.joints else 0.0
            for j in range(1, JOINT_COUNT + 1)
        )
        return positions, velocities

    def _offline(self, joint: int) -> bool:
        record = self.joints[joint]
        return record.telemetry_time_s is not None and (
            record.silent_frames >= self.config.offline_after_frames
        )

    def _faulty_joints(self) -> dict[int, str]:
        """Joint -> why it faults the rig, for every faulty joint that is not isolated."""
        reasons = {}
        for joint, record in self.joints.items():
            if self.is_isolated(joint):
                continue
            if self._offline(joint):
                reasons[joint] = (
                    f'joint{joint} offline (silent on both buses for '
                    f'{record.silent_frames} frames)'
                )
            elif record.faults & SERVO_FAULTS:
                reasons[joint] = f'joint{joint} fault {record.faults!r}'
        return reasons

    def _fault_clearable(self) -> bool:
        """RUN may clear the latched FAULT: no joint that is not isolated is faulty and, when the
        notebook isolates joints, every joint that faulted the rig since the latch is one of
        them (an isolation is no licence to clear another joint's fault)."""
        if self._faulty_joints():
            return False
        isolated = self.isolated_mask()
        return not isolated or all(isolated & (1 << (j - 1)) for j in self._fault_joints)

    def _update_state(self, now_s: float) -> None:
        faulty = self._faulty_joints()
        if faulty and self._latched is not RigState.ESTOP:
            if self._latched is not RigState.FAULT:
                self.counts['faults'] += 1
                self.fault_latched_s = now_s
                self._fault_joints.clear()
            self._latched = RigState.FAULT
            self._fault_joints.update(faulty)
            self.last_fault_reason = '; '.join(faulty.values())
        previous = self.rig_state
        online = self.joints_online_mask() | self.isolated_mask()
        if self._latched is not None:
            self.rig_state = self._latched
        elif self._ground_command is None or online & self._all_joints_mask != (
            self._all_joints_mask
        ):
            self.rig_state = RigState.HOLD
        elif now_s - self._ground_command_time_s > self.config.watchdog_s:
            self.rig_state = RigState.WATCHDOG_HOLD
        else:
            self.rig_state = RigState.RUN
        if self.rig_state is RigState.WATCHDOG_HOLD and previous is not RigState.WATCHDOG_HOLD:
            self.counts['watchdog_holds'] += 1

    def _absorb(self, step: BcStep, now_s: float) -> None:
        """Fold the step's completed transfer outcomes into the joint records."""
        for outcome in step.outcomes:
            self._apply(outcome, now_s)
        if self._frame_publish_pending and self.bc.frame_done:
            self._frame_publish_pending = False
            # Stamped with when the joints measured (their own sample times, which every node's
            # sim clock reaches at a slightly different wall moment), each joint's position
            # brought to one common instant (an answer retried on the other bus was measured
            # ~20 ms later) by `position_at_stamp`, and only when every joint that is online
            # answered in this frame: a stale position under a fresh stamp would fake a stop and
            # then a jump.
            offline_s = self.config.offline_after_frames * self.config.schedule.minor_frame_s
            stale = [
                joint
                for joint, record in self.joints.items()
                if record.telemetry_time_s is None
                or self._frame_start_s - offline_s <= record.telemetry_time_s < self._frame_start_s
            ]
            sampled = {
                j: r.sample_time_s
                for j, r in self.joints.items()
                if r.sample_time_s is not None
                and r.telemetry_time_s is not None
                and r.telemetry_time_s >= self._frame_start_s
            }
            stamp_s = frame_stamp_s(
                sampled.values(), self._frame_start_s, self.config.schedule.minor_frame_s
            )
            if stale or stamp_s is None:
                self.counts['joint_states_skipped'] += 1
            else:
                positions, velocities = self._vectors()
                positions = tuple(
                    position_at_stamp(stamp_s, self.joints[j].samples, v) if j in sampled else q
                    for j, (q, v) in enumerate(zip(positions, velocities, strict=True), start=1)
                )
                self._sample = JointStateSample(stamp_s, positions, velocities)

    def _apply(self, outcome: Outcome, now_s: float) -> None:
        transfer = outcome.transfer
        joint = transfer_joint(transfer)
        if joint is None:
            return
        record = self.joints[joint]
        if outcome.status is not None:  # the terminal's own health, on every answer
            if not outcome.status.terminal_flag:
                record.terminal_flag_since_s = None
            elif record.terminal_flag_since_s is None:
                record.terminal_flag_since_s = now_s
        if outcome.result is TransferResult.OK:
            if transfer.kind is TransferKind.TELEMETRY_POLL:
                try:
                    telemetry = JointTelemetry.from_words(outcome.data)
                except LinkError:
                    self.counts['bad_telemetry'] += 1
                    return
                sample_time_s = unwrap_sample_time_s(telemetry.sample_time_ticks, now_s)
                if not record.samples or sample_time_s > record.samples[-1][0]:
                    record.samples.append((sample_time_s, telemetry.position_rad))
                record.position_rad = telemetry.position_rad
                record.velocity_rad_s = telemetry.velocity_rad_s
                if not telemetry.faults & SERVO_FAULTS:
                    record.servo_fault_since_s = None
                elif record.servo_fault_since_s is None:
                    record.servo_fault_since_s = now_s
                record.faults = telemetry.faults
                record.sample_time_s = sample_time_s
                record.telemetry_time_s = now_s
                record.silent_frames = 0
                record.offline_since_s = None
            elif transfer.kind is TransferKind.HEALTH_BIT and outcome.data:
                record.bit_word = outcome.data[0]
        elif (
            outcome.result in (TransferResult.NO_RESPONSE, TransferResult.BAD_RESPONSE)
            and (transfer.kind in (TransferKind.JOINT_COMMAND, TransferKind.TELEMETRY_POLL))
            and (record.last_silent_frame != self._frame_index)
        ):
            record.last_silent_frame = self._frame_index
            record.silent_frames += 1
            if record.silent_frames == self.config.offline_after_frames:
                record.offline_since_s = now_s
