"""Ground inspection relay core: UDP peer of the notebook and bus controller of the ground bus.

Notebook -> rig (datagrams on topics.UDP_NOTEBOOK_TO_INSPECTION):

- JOINT_COMMAND (JointCommandSet, untagged): queued and forwarded in the next ground-bus frame as
  GroundJointCommands (SA 1) with sequence = datagram sequence mod 2**16, so the central
  controller's applied_sequence names the notebook datagram it applied, and the notebook's
  isolated mask (the joints it gave up after a failure) copied. Every command is sent
  once: up to `max_commands_per_frame` queued commands go out in one frame (older ones are
  superseded and counted), commands older than `command_max_age_s` are dropped as stale (a dead
  notebook must not keep the rig moving: the central controller's watchdog then holds the arm).
  A command whose sequence is not newer than the last one accepted from its sender is dropped
  and counted (`commands_duplicate` for the same sequence, `commands_out_of_order` for an older
  one): an older command set never reaches the joints after a newer one.
  A command stream implies RUN: RigCommand RUN (SA 2) is sent before the first command, and again
  when the polled health still reports HOLD or WATCHDOG_HOLD while commands flow, or FAULT while
  the last command forwarded isolates joints (the notebook has dealt with a failed joint: the
  central controller clears the fault if the isolated joints are the ones that caused it); at
  most once per health report.
  A command that finds the rig waiting for RUN (the first of a stream, e.g. after the operator's
  START, or while the health reports a hold) does not wait for the next frame: the node calls
  `forward_now`, and RUN and the command go out at once as aperiodic transfers (see
  hrm_msgs_py.mil1553.bus_controller), so the response to START is the links' latency, not a
  frame of each bus. While the rig runs, commands take the periodic frames.
- ESTOP (operator type, HMAC tag checked with the operator key, replay-guarded: each tagged
  datagram must be newer than the last one accepted from its sender, so an older START or RESUME
  delivered late never clears a newer e-stop): RigCommand ESTOP
  in the next frame (repeated each frame until the central controller has answered it) and the
  relay latches the e-stop: joint commands are refused until a tagged START or RESUME from the
  notebook clears the latch (RUN is then sent again with the next command). Answered with ACK.
- Other operator types are refused with a NAK; other types, malformed or CRC-bad datagrams,
  wrong tags and replays are counted and dropped and change no state.

Rig -> notebook: every frame polls GroundJointState (SA 3) and, every `health_every_frames`
frames, GroundHealth (SA 4). When the frame's state poll succeeded (and a health report exists),
a JointTelemetrySet datagram stamped with the poll's sim time goes to the notebook
(topics.UDP_INSPECTION_TO_NOTEBOOK), and the decoded telemetry is returned for viewing.

Times: `now_s` is simulated time, `wall_s` monotonic wall time (only for the BC's wall guard
on no-response deadlines, see hrm_msgs_py.mil1553.bus_controller: this relay dispatches one
transfer at a time). Frames: the node calls `on_tick` twice per frame period (node clock,
simulated time); a frame starts on the first tick at or after each multiple of
`frame_period_s`, the other ticks check the BC's no-response deadline. Pure Python (no rclpy).
"""

from __future__ import annotations

import math
from collections import Counter, deque
from dataclasses import dataclass, field

from hrm_msgs_py.errors import ConfigError, EncodeRangeError, LinkError, ReplayError, TagError
from hrm_msgs_py.mil1553 import (
    BcStep,
    Bus,
    BusController,
    BusSegment,
    Dispatch,
    FrameLoad,
    Outcome,
    PlannedTransfer,
    Send,
    frame_load,
    transfer_time_us,
)
from hrm_msgs_py.protocol.ground_bus import (
    SA_GROUND_HEALTH,
    SA_GROUND_JOINT_COMMANDS,
    SA_GROUND_JOINT_STATE,
    SA_RIG_COMMAND,
    GroundHealth,
    GroundJointCommands,
    GroundJointState,
    RigCommandMessage,
    ground_command_word,
)
from hrm_msgs_py.protocol.states import RigCommand, RigState
from hrm_msgs_py.protocol.udp import (
    Ack,
    EStop,
    JointCommandSet,
    JointTelemetrySet,
    MessageType,
    Nak,
    Resume,
    Start,
)
from hrm_msgs_py.topics import CENTRAL_CONTROLLER_GROUND_RT_ADDRESS
from hrm_msgs_py.udp_link import Datagram, DatagramWriter, ReplayGuard, decode_datagram

JOINT_COMMANDS = 'joint_commands'
RIG_COMMAND = 'rig_command'
JOINT_STATE = 'joint_state'
HEALTH = 'health'


@dataclass(frozen=True)
class RelayConfig:
    """Validated settings of the relay (the node's parameters)."""

    frame_period_s: float = 0.05
    health_every_frames: int = 4
    response_timeout_s: float | None = 0.02  # None: the 1553B timing model (lockstep)
    command_max_age_s: float = 0.25
    max_commands_per_frame: int = 2
    switch_after_failures: int = 3
    response_timeout_wall_s: float = 0.0

    def __post_init__(self) -> None:
        if not 0.005 <= self.frame_period_s <= 1.0:
            raise ConfigError('frame_period_s', self.frame_period_s, '0.005 .. 1.0 s')
        if self.response_timeout_s is not None and not (
            0.0001 <= self.response_timeout_s < self.frame_period_s
        ):
            raise ConfigError(
                'response_timeout_s',
                self.response_timeout_s,
                f'1e-4 s .. below frame_period_s ({self.frame_period_s} s)',
            )
        if not 0.0 <= self.response_timeout_wall_s <= 1.0:
            raise ConfigError(
                'response_timeout_wall_s', self.response_timeout_wall_s, '0 .. 1.0 s'
            )
        if not self.frame_period_s <= self.command_max_age_s <= 10.0:
            raise ConfigError(
                'command_max_age_s',
                self.command_max_age_s,
                f'frame_period_s ({self.frame_period_s} s) .. 10 s',
            )
        for name, low, high in (
            ('health_every_frames', 1, 100),
            ('max_commands_per_frame', 1, 8),
            ('switch_after_failures', 1, 1000),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise ConfigError(name, value, f'int {low} .. {high}')


def worst_case_frame_load(config: RelayConfig, all_retried: bool = False) -> FrameLoad:
    """Bus load of the fullest frame: rig command, max joint command sets, state and health.

    With `all_retried` every transfer first times out on one bus and is repeated on the other
    (both attempts on one channel: an upper bound for either channel).
    """
    commands = [
        ground_command_word(False, SA_RIG_COMMAND),
        *[ground_command_word(False, SA_GROUND_JOINT_COMMANDS)] * config.max_commands_per_frame,
        ground_command_word(True, SA_GROUND_JOINT_STATE),
        ground_command_word(True, SA_GROUND_HEALTH),
    ]
    times_us = [transfer_time_us(command) for command in commands]
    if all_retried:
        times_us += [transfer_time_us(command, responded=False) for command in commands]
    return frame_load(times_us, config.frame_period_s)


@dataclass(frozen=True)
class GroundTelemetry:
    """Decoded telemetry of one frame: the poll's sim time, joint state and latest health."""

    stamp_s: float
    state: GroundJointState
    health: GroundHealth


@dataclass(frozen=True)
class DatagramOutcome:
    """What became of one received datagram: accepted or why not, and the replies to send."""

    accepted: bool
    kind: str
    reason: str = ''
    replies: tuple[bytes, ...] = ()


@dataclass(frozen=True)
class RelayStep:
    """Outputs of one input: bus segments, datagrams to the notebook, telemetry, warnings."""

    bus_sends: tuple[Send, ...] = ()
    datagrams: tuple[bytes, ...] = ()
    telemetry: GroundTelemetry | None = None
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True)
class _PendingCommand:
    received_s: float
    message: GroundJointCommands


@dataclass
class _Outputs:
    sends: list[Send] = field(default_factory=list)
    datagrams: list[bytes] = field(default_factory=list)
    telemetry: GroundTelemetry | None = None
    warnings: list[str] = field(default_factory=list)

    def step(self) -> RelayStep:
        return RelayStep(
            tuple(self.sends), tuple(self.datagrams), self.telemetry, tuple(self.warnings)
        )


def _stamp_ns(now_s: float) -> int:
    return max(0, round(now_s * 1e9))


class GroundInspectionRelay:
    """The relay: feed it datagrams, ground-bus segments and ticks; publish what it returns."""

    def __init__(
        self, config: RelayConfig, key: bytes | None = None, writer: DatagramWriter | None = None
    ) -> None:
        self.config = config
        self.bc = BusController(
            (CENTRAL_CONTROLLER_GROUND_RT_ADDRESS,),
            Dispatch.ONE_AT_A_TIME,
            config.response_timeout_s,
            config.response_timeout_wall_s,
            config.switch_after_failures,
            retry_busy=True,
        )
        self.counters: Counter[str] = Counter()
        """datagrams_in/out, bad:<error class>, commands_*, estops, rig_command:<name>, ..."""
        self._key = key
        self._writer = writer or DatagramWriter()
        self._guard = ReplayGuard(window=1)  # strictly increasing: no older command applies
        self._last_command_sequence: dict[int, int] = {}
        self._pending: deque[_PendingCommand] = deque()
        self._frame_index: int | None = None
        self._frame_state_fresh = False
        self.estop_latched = False
        self._estop_pending = False
        self._rig_sent: RigCommand | None = None
        self._run_queued = False  # a RUN transfer planned and not yet answered or failed
        self._rig_sequence = 0
        self._run_sent_frame = -1
        self.state: GroundJointState | None = None
        self.state_stamp_s = math.nan
        self.health: GroundHealth | None = None
        self._health_frame = -1
        self.last_forwarded_sequence: int | None = None
        self.last_forwarded_isolated_mask = 0

    # ---- UDP side ---------------------------------------------------------------------------

    def set_sender_id(self, sender_id: int) -> None:
        """The sender id of the relay's datagrams (see udp_link.session_sender_id)."""
        self._writer.sender_id = sender_id

    def on_datagram(self, data: bytes, now_s: float) -> DatagramOutcome:
        """Check and act on one datagram from the notebook (bad ones change no state)."""
        self.counters['datagrams_in'] += 1
        try:
            datagram = decode_datagram(data, key=self._key)
        except TagError as error:
            refused = (
                MessageType[error.type_name] if error.type_name in MessageType.__members__ else 0
            )
            return self._bad(error, [self._nak(error.sequence, int(refused), str(error), now_s)])
        except LinkError as error:
            return self._bad(error)
        kind = datagram.message_type.name
        payload = datagram.payload
        if isinstance(payload, JointCommandSet):
            return self._on_joint_command(datagram.sender_id, datagram.sequence, payload, now_s)
        if datagram.tag_verified:
            try:
                self._guard.accept(datagram.sender_id, datagram.sequence)
            except ReplayError as error:
                return self._bad(
                    error,
                    [self._nak(datagram.sequence, int(datagram.message_type), str(error), now_s)],
                )
            if isinstance(payload, EStop):
                self.counters['estops'] += 1
                self.estop_latched = True
                self._estop_pending = True
                self._pending.clear()
                return DatagramOutcome(True, kind, 'e-stop latched', (self._ack(datagram, now_s),))
            if isinstance(payload, Start | Resume):
                self.counters['estop_clears'] += int(self.estop_latched)
                self.estop_latched = False
                self._rig_sent = None
                return DatagramOutcome(
                    True, kind, 'e-stop latch cleared', (self._ack(datagram, now_s),)
                )
            reason = f'{kind} is not handled by ground inspection (send it to the notebook)'
            self.counters['refused'] += 1
            return DatagramOutcome(
                False,
                kind,
                reason,
                (self._nak(datagram.sequence, int(datagram.message_type), reason, now_s),),
            )
        self.counters['unexpected_type'] += 1
        return DatagramOutcome(False, kind, f'{kind} datagram is not expected from the notebook')

    def _on_joint_command(
        self, sender_id: int, sequence: int, payload: JointCommandSet, now_s: float
    ) -> DatagramOutcome:
        last = self._last_command_sequence.get(sender_id)
        if last is not None and sequence <= last:
            self.counters[
                'commands_duplicate' if sequence == last else 'commands_out_of_order'
            ] += 1
            return DatagramOutcome(
                False,
                'JOINT_COMMAND',
                f'sequence {sequence} not after {last} (replay or reordered)',
            )
        try:
            message = GroundJointCommands(
                sequence & 0xFFFF,
                payload.positions_rad,
                payload.velocities_rad_s,
                payload.isolated_mask,
            )
        except EncodeRangeError as error:  # a decoded set the ground bus cannot carry
            return self._bad(error)
        self._last_command_sequence[sender_id] = sequence
        if self.estop_latched:
            self.counters['commands_refused_estop'] += 1
            return DatagramOutcome(False, 'JOINT_COMMAND', 'e-stop latched')
        self.counters['commands_received'] += 1
        self._pending.append(_PendingCommand(now_s, message))
        return DatagramOutcome(True, 'JOINT_COMMAND')

    def _bad(self, error: LinkError, replies: list[bytes] | None = None) -> DatagramOutcome:
        self.counters['datagrams_bad'] += 1
        self.counters[f'bad:{type(error).__name__}'] += 1
        return DatagramOutcome(
            False, 'malformed', f'{type(error).__name__}: {error}', tuple(replies or ())
        )

    def _ack(self, datagram: Datagram, now_s: float) -> bytes:
        self.counters['datagrams_out'] += 1
        return self._writer.encode(
            Ack(datagram.sequence, int(datagram.message_type)), _stamp_ns(now_s)
        )

    def _nak(self, sequence: int, refused_type: int, reason: str, now_s: float) -> bytes:
        self.counters['datagrams_out'] += 1
        return self._writer.encode(Nak(sequence, refused_type, reason[:400]), _stamp_ns(now_s))

    # ---- ground bus side --------------------------------------------------------------------

    def on_tick(self, now_s: float, wall_s: float = 0.0) -> RelayStep:
        """Start a frame at each frame boundary; otherwise check the BC's response deadline."""
        out = _Outputs()
        frame_index = math.floor(now_s / self.config.frame_period_s + 1e-9)
        if self._frame_index is None or frame_index > self._frame_index:
            if self._frame_index is not None and frame_index > self._frame_index + 1:
                self.counters['frames_skipped'] += frame_index - self._frame_index - 1
            if self._frame_state_fresh:
                self._finish_frame(out, now_s)
            self._frame_index = frame_index
            self._absorb(
                self.bc.start_frame(self._plan_frame(now_s, frame_index), now_s, wall_s),
                now_s,
                out,
            )
        else:
            self._absorb(self.bc.poll(now_s, wall_s), now_s, out)
        return out.step()

    def on_bus_segment(
        self, bus: Bus, segment: BusSegment, now_s: float, wall_s: float = 0.0
    ) -> RelayStep:
        """A segment seen on the ground bus; BC segments (our own echo) are ignored."""
        out = _Outputs()
        if segment.source == 'rt':
            self._absorb(self.bc.on_rt_segment(bus, segment, now_s, wall_s), now_s, out)
        return out.step()

    def forward_now(self, now_s: float, wall_s: float = 0.0) -> RelayStep:
        """Queued commands that find the rig waiting for RUN (or its RUN still on the way) go
        out at once, RUN first, as aperiodic transfers (module docstring); nothing otherwise."""
        out = _Outputs()
        starting = self._run_queued or self._rig_command(True, count=False) is RigCommand.RUN
        if self._pending and not self._estop_pending and starting:
            self.counters['commands_forwarded_at_once'] += len(self._pending)
            transfers = self._command_transfers(now_s)
            self._absorb(self.bc.send_aperiodic(transfers, now_s, wall_s), now_s, out)
        return out.step()

    def _command_transfers(self, now_s: float) -> list[PlannedTransfer]:
        """The rig command due and the queued commands (up to the per-frame limit; stale and
        superseded ones counted), as transfers; the queue is emptied."""
        fresh = [c for c in self._pending if now_s - c.received_s <= self.config.command_max_age_s]
        self.counters['commands_stale'] += len(self._pending) - len(fresh)
        self._pending.clear()
        excess = max(0, len(fresh) - self.config.max_commands_per_frame)
        self.counters['commands_superseded'] += excess
        fresh = fresh[excess:]
        transfers: list[PlannedTransfer] = []
        rig = self._rig_command(bool(fresh))
        if rig is not None:
            self._run_queued = self._run_queued or rig is RigCommand.RUN
            self._rig_sequence = (self._rig_sequence + 1) & 0xFFFF
            words = RigCommandMessage(rig, self._rig_sequence).to_words()
            transfers.append(
                PlannedTransfer(
                    RIG_COMMAND, ground_command_word(False, SA_RIG_COMMAND), tuple(words)
                )
            )
        for command in fresh:
            transfers.append(
                PlannedTransfer(
                    JOINT_COMMANDS,
                    ground_command_word(False, SA_GROUND_JOINT_COMMANDS),
                    tuple(command.message.to_words()),
                )
            )
        return transfers

    def _plan_frame(self, now_s: float, frame_index: int) -> list[PlannedTransfer]:
        transfers = self._command_transfers(now_s)
        transfers.append(
            PlannedTransfer(JOINT_STATE, ground_command_word(True, SA_GROUND_JOINT_STATE))
        )
        if self.health is None or frame_index % self.config.health_every_frames == 0:
            transfers.append(PlannedTransfer(HEALTH, ground_command_word(True, SA_GROUND_HEALTH)))
        return transfers

    def _rig_command(self, commands_flowing: bool, count: bool = True) -> RigCommand | None:
        if self._estop_pending:
            return RigCommand.ESTOP
        if self.estop_latched or not commands_flowing:
            return None
        if self._run_queued:
            return None
        if self._rig_sent is not RigCommand.RUN:
            return RigCommand.RUN
        if self.health is None or self._health_frame <= self._run_sent_frame:
            return None
        held = self.health.rig_state in (RigState.HOLD, RigState.WATCHDOG_HOLD)
        isolated = (
            self.health.rig_state is RigState.FAULT and self.last_forwarded_isolated_mask != 0
        )
        if isolated and count:
            self.counters['run_for_isolated_fault'] += 1
        return RigCommand.RUN if held or isolated else None

    def _absorb(self, step: BcStep, now_s: float, out: _Outputs) -> None:
        out.sends.extend(step.sends)
        for result in step.outcomes:
            self._on_result(result, now_s, out)
        if self.bc.frame_done and self._frame_state_fresh:
            self._finish_frame(out, now_s)

    def _on_result(self, result: Outcome, now_s: float, out: _Outputs) -> None:
        name = result.transfer.kind
        if name == RIG_COMMAND and RigCommand(result.transfer.data[0]) is RigCommand.RUN:
            self._run_queued = False
        if not result.ok:
            self.counters[f'failed:{name}'] += 1
            out.warnings.append(f'{name} transfer failed: {result.error}')
            return
        try:
            if name == JOINT_STATE:
                self.state = GroundJointState.from_words(result.data)
                self.state_stamp_s = now_s
                self._frame_state_fresh = True
            elif name == HEALTH:
                self.health = GroundHealth.from_words(result.data)
                self._health_frame = self._frame_index
        except LinkError as error:
            self.counters['bad_rt_data'] += 1
            out.warnings.append(f'{name} data rejected: {type(error).__name__}: {error}')
            return
        if name == JOINT_COMMANDS:
            self.counters['commands_forwarded'] += 1
            self.last_forwarded_sequence = result.transfer.data[0]
            self.last_forwarded_isolated_mask = result.transfer.data[-1]
        elif name == RIG_COMMAND:
            command = RigCommand(result.transfer.data[0])
            self.counters[f'rig_command:{command.name}'] += 1
            self._rig_sent = command
            if command is RigCommand.ESTOP:
                self._estop_pending = False
            elif command is RigCommand.RUN:
                self._run_sent_frame = self._frame_index

    def _finish_frame(self, out: _Outputs, now_s: float) -> None:
        """Telemetry to the notebook: the payload carries when the state was polled, the header
        when the datagram is sent (the link's timestamp)."""
        self._frame_state_fresh = False
        if self.state is None or self.health is None:
            return
        telemetry = GroundTelemetry(self.state_stamp_s, self.state, self.health)
        payload = JointTelemetrySet(
            self.state_stamp_s,
            self.state.positions_rad,
            self.state.velocities_rad_s,
            self.health.joint_faults,
            self.health.rig_state,
        )
        out.datagrams.append(self._writer.encode(payload, _stamp_ns(now_s)))
        out.telemetry = telemetry
        self.counters['telemetry_out'] += 1
        self.counters['datagrams_out'] += 1
