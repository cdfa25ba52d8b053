"""Application layer of the rig's links: what every 1553B message and UDP payload carries.

Joint bus (central controller = BC, joint controller of joint i = RT `topics.JOINT_RT_ADDRESS[i]`):

    SA 1 receive  (BC->RT) JOINT_COMMAND    5 words: mode, position (2), velocity (2)
    SA 2 transmit (RT->BC) JOINT_TELEMETRY  6 words: position (2), velocity (2), faults,
                                                     frame counter

Ground bus (ground inspection = BC, central controller = RT
`topics.CENTRAL_CONTROLLER_GROUND_RT_ADDRESS`):

    SA 1 receive  GROUND_JOINT_COMMANDS  30 words: sequence, 7 positions (14), 7 velocities (14),
                                                   isolated-joints bit mask
    SA 2 receive  RIG_COMMAND             2 words: command (hold/run/e-stop), sequence
    SA 3 transmit GROUND_JOINT_STATE     30 words: frame counter, applied command sequence,
                                                   7 positions (14), 7 velocities (14)
    SA 4 transmit GROUND_HEALTH          17 words: rig state, 7 joint fault words (OFFLINE set by
                                                   the central controller), joints-online bit
                                                   mask, 4 counters for each of bus A and B

Bit masks of joints: bit j-1 = joint j (0..127). The isolated mask names the joints the notebook
has given up (locked after a failure): the central controller holds them and no longer faults
the rig for them.

Angles and velocities use joint_codec (two words each); counters and sequences are u16 (senders
saturate counters with `saturate_u16`; sequences wrap). The telemetry of all joints does not fit
in one 32-word message with its health data, hence the split over SA 3 and SA 4.

UDP payloads (little-endian `struct` formats, one dataclass per type, `to_bytes`/`from_bytes`);
the datagram framing is in udp_link. Operator commands (`OPERATOR_COMMAND_TYPES`) must carry the
HMAC tag. HEARTBEAT is one of them (signed and replay-guarded like the others): `console run` sends
it for its task every `heartbeat_period_s` from START to the end, and the notebook's deadman
pauses the task when they stop (notebook_session); it is not ACKed, a refused one is NAKed.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum, IntFlag
from typing import ClassVar

from hrm_msgs_py.errors import (
    EncodeRangeError,
    LengthError,
    PayloadError,
    UnknownTypeError,
    WordCountMismatch,
    WordFormatError,
)
from hrm_msgs_py.joint_codec import (
    decode_angle_rad,
    decode_velocity_rad_s,
    encode_angle_rad,
    encode_velocity_rad_s,
)
from hrm_msgs_py.mil1553 import CommandWord
from hrm_msgs_py.topics import CENTRAL_CONTROLLER_GROUND_RT_ADDRESS, JOINT_COUNT

SA_JOINT_COMMAND = 1
SA_JOINT_TELEMETRY = 2
SA_GROUND_JOINT_COMMANDS = 1
SA_RIG_COMMAND = 2
SA_GROUND_JOINT_STATE = 3
SA_GROUND_HEALTH = 4

JOINT_COMMAND_WORDS = 5
JOINT_TELEMETRY_WORDS = 6
GROUND_JOINT_COMMANDS_WORDS = 1 + 4 * JOINT_COUNT + 1
RIG_COMMAND_WORDS = 2
GROUND_JOINT_STATE_WORDS = 2 + 4 * JOINT_COUNT
GROUND_HEALTH_WORDS = 1 + JOINT_COUNT + 1 + 2 * 4


class JointMode(IntEnum):
    """Joint controller mode: hold the current position or track the commanded set-point."""

    HOLD = 0
    TRACK = 1


class JointFault(IntFlag):
    """Fault bits a joint controller reports in its telemetry (0 = healthy); OFFLINE is added by
    the central controller."""

    NONE = 0
    POSITION_LIMIT = 0x0001
    """At a hard joint limit; commands beyond it are clipped."""
    SPEED_LIMIT = 0x0002
    """The commanded motion was clipped to the speed or acceleration limit."""
    TRACKING_ERROR = 0x0004
    """Measured position far from the command (stuck or drifting joint)."""
    ENCODER = 0x0008
    """Encoder reading invalid."""
    WATCHDOG_HOLD = 0x0010
    """No valid command within the watchdog period: holding position."""
    COMMAND_REJECTED = 0x0020
    """The last command was refused (out of range)."""
    OFFLINE = 0x0040
    """Set by the central controller in GroundHealth (never by a joint): the joint was declared
    offline (silent on both buses for `offline_after_frames` frames)."""


class RigCommand(IntEnum):
    """Rig command from ground inspection to the central controller."""

    HOLD = 0
    RUN = 1
    ESTOP = 2


class RigState(IntEnum):
    """State of the central controller reported on the ground bus and over UDP."""

    HOLD = 0
    RUN = 1
    WATCHDOG_HOLD = 2
    ESTOP = 3
    FAULT = 4


class TaskState(IntEnum):
    """State of the notebook's task, reported to the console in STATUS."""

    IDLE = 0
    LOADING = 1
    READY = 2
    RUNNING = 3
    PAUSED = 4
    SUCCEEDED = 5
    FAILED = 6
    STOPPED = 7
    ESTOPPED = 8


FINAL_STATES = frozenset(
    {TaskState.SUCCEEDED, TaskState.FAILED, TaskState.STOPPED, TaskState.ESTOPPED}
)
"""The states a task ends in: the notebook holds the arm there, the console's run stops."""


def saturate_u16(count: int) -> int:
    """Clamp a non-negative counter to the u16 range of a data word."""
    return max(0, min(int(count), 0xFFFF))


def _u16(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 0xFFFF:
        raise EncodeRangeError(name, value, 0, 0xFFFF)
    return value


def _joint_mask(name: str, value: object) -> int:
    """A bit mask of joints (bit j-1 = joint j)."""
    if isinstance(value, bool) or not isinstance(value, int) or not (0 <= value < 2**JOINT_COUNT):
        raise EncodeRangeError(name, value, 0, 2**JOINT_COUNT - 1)
    return value


def _enum(enum_type: type[IntEnum], name: str, value: object) -> IntEnum:
    try:
        return enum_type(value)
    except ValueError:
        raise EncodeRangeError(name, value, min(enum_type), max(enum_type)) from None


def _floats(name: str, values: Sequence[float], count: int = JOINT_COUNT) -> tuple[float, ...]:
    values = tuple(values)
    if len(values) != count:
        raise EncodeRangeError(f'len({name})', len(values), count, count)
    for index, value in enumerate(values):
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise EncodeRangeError(f'{name}[{index}]', value, '-inf', 'inf (finite)')
    return tuple(float(value) for value in values)


def _check_words(words: Sequence[int], expected: int, context: str) -> tuple[int, ...]:
    words = tuple(words)
    if len(words) != expected:
        raise WordCountMismatch(expected, len(words), context)
    for word in words:
        if isinstance(word, bool) or not isinstance(word, int) or not 0 <= word <= 0xFFFF:
            raise WordFormatError(word, f'{context}: data word value must be 0..0xFFFF')
    return words


def _decode_enum(enum_type: type[IntEnum], value: int, context: str) -> IntEnum:
    try:
        return enum_type(value)
    except ValueError:
        raise WordFormatError(value, f'{context}: not a {enum_type.__name__}') from None


# ---- joint bus -----------------------------------------------------------------------------


@dataclass(frozen=True)
class JointCommand:
    """BC->RT joint set-point: mode, position [rad] and feed-forward velocity [rad/s]."""

    mode: JointMode
    position_rad: float
    velocity_rad_s: float

    def __post_init__(self) -> None:
        object.__setattr__(self, 'mode', _enum(JointMode, 'mode', self.mode))
        encode_angle_rad(self.position_rad)
        encode_velocity_rad_s(self.velocity_rad_s)


@dataclass(frozen=True)
class JointTelemetry:
    """RT->BC joint telemetry: measured position [rad], velocity [rad/s], faults, and the
    simulated time of the sample in ticks of SAMPLE_TIME_TICK_S modulo 2**16 (the joint's own
    clock, so the bus controller can stamp joint states with when they were measured, not when
    they arrived; 0.1 ms keeps a 50 ms finite-difference speed within 0.2 %)."""

    position_rad: float
    velocity_rad_s: float
    faults: JointFault = JointFault.NONE
    sample_time_ticks: int = 0

    def __post_init__(self) -> None:
        encode_angle_rad(self.position_rad)
        encode_velocity_rad_s(self.velocity_rad_s)
        object.__setattr__(self, 'faults', JointFault(_u16('faults', int(self.faults))))
        _u16('sample_time_ticks', self.sample_time_ticks)


def encode_joint_command(command: JointCommand) -> list[int]:
    """The 5 data words of a joint command (SA 1, receive)."""
    return [
        int(command.mode),
        *encode_angle_rad(command.position_rad),
        *encode_velocity_rad_s(command.velocity_rad_s),
    ]


def decode_joint_command(words: Sequence[int]) -> JointCommand:
    """Joint command from its 5 data words."""
    words = _check_words(words, JOINT_COMMAND_WORDS, 'joint command')
    mode = _decode_enum(JointMode, words[0], 'joint command mode')
    return JointCommand(mode, decode_angle_rad(words[1:3]), decode_velocity_rad_s(words[3:5]))


def encode_joint_telemetry(telemetry: JointTelemetry) -> list[int]:
    """The 6 data words of a joint telemetry message (SA 2, transmit)."""
    return [
        *encode_angle_rad(telemetry.position_rad),
        *encode_velocity_rad_s(telemetry.velocity_rad_s),
        int(telemetry.faults),
        telemetry.sample_time_ticks,
    ]


def decode_joint_telemetry(words: Sequence[int]) -> JointTelemetry:
    """Joint telemetry from its 6 data words."""
    words = _check_words(words, JOINT_TELEMETRY_WORDS, 'joint telemetry')
    return JointTelemetry(
        decode_angle_rad(words[0:2]),
        decode_velocity_rad_s(words[2:4]),
        JointFault(words[4]),
        words[5],
    )


SAMPLE_TIME_TICK_S = 1e-4


def sample_time_word(time_s: float) -> int:
    """A simulated time as the 16-bit tick count of the telemetry (modulo 2**16)."""
    return round(time_s / SAMPLE_TIME_TICK_S) & 0xFFFF


def unwrap_sample_time_s(sample_time_ticks: int, near_s: float) -> float:
    """The time [s] whose tick count is `sample_time_ticks`, nearest to `near_s` (valid while
    the two clocks are within 3.2 s of each other: the count wraps every 6.55 s)."""
    near_ticks = round(near_s / SAMPLE_TIME_TICK_S)
    difference = ((near_ticks - sample_time_ticks + 0x8000) & 0xFFFF) - 0x8000
    return (near_ticks - difference) * SAMPLE_TIME_TICK_S


def joint_command_word(rt_address: int) -> CommandWord:
    """Command word of a joint command to one joint controller."""
    return CommandWord.data_transfer(rt_address, False, SA_JOINT_COMMAND, JOINT_COMMAND_WORDS)


def joint_telemetry_word(rt_address: int) -> CommandWord:
    """Command word polling one joint controller's telemetry."""
    return CommandWord.data_transfer(rt_address, True, SA_JOINT_TELEMETRY, JOINT_TELEMETRY_WORDS)


# ---- ground bus ----------------------------------------------------------------------------


@dataclass(frozen=True)
class GroundJointCommands:
    """BC->RT set-points of all 7 joints from the notebook, with the notebook's sequence (u16)
    and the joints it has given up (`isolated_mask`, bit j-1 = joint j)."""

    sequence: int
    positions_rad: tuple[float, ...]
    velocities_rad_s: tuple[float, ...]
    isolated_mask: int = 0

    def __post_init__(self) -> None:
        _u16('sequence', self.sequence)
        _joint_mask('isolated_mask', self.isolated_mask)
        object.__setattr__(self, 'positions_rad', _floats('positions_rad', self.positions_rad))
        object.__setattr__(
            self, 'velocities_rad_s', _floats('velocities_rad_s', self.velocities_rad_s)
        )
        for value in self.positions_rad:
            encode_angle_rad(value)
        for value in self.velocities_rad_s:
            encode_velocity_rad_s(value)


@dataclass(frozen=True)
class RigCommandMessage:
    """BC->RT rig command (hold / run / e-stop) with a sequence number (u16)."""

    command: RigCommand
    sequence: int

    def __post_init__(self) -> None:
        object.__setattr__(self, 'command', _enum(RigCommand, 'command', self.command))
        _u16('sequence', self.sequence)


@dataclass(frozen=True)
class GroundJointState:
    """RT->BC measured state of all joints, the frame counter and the last applied sequence."""

    frame_counter: int
    applied_sequence: int
    positions_rad: tuple[float, ...]
    velocities_rad_s: tuple[float, ...]

    def __post_init__(self) -> None:
        _u16('frame_counter', self.frame_counter)
        _u16('applied_sequence', self.applied_sequence)
        object.__setattr__(self, 'positions_rad', _floats('positions_rad', self.positions_rad))
        object.__setattr__(
            self, 'velocities_rad_s', _floats('velocities_rad_s', self.velocities_rad_s)
        )
        for value in self.positions_rad:
            encode_angle_rad(value)
        for value in self.velocities_rad_s:
            encode_velocity_rad_s(value)


@dataclass(frozen=True)
class BusHealth:
    """Counters of one joint-bus channel as seen by the central controller (u16, saturating)."""

    transfers: int = 0
    no_responses: int = 0
    message_errors: int = 0
    retries: int = 0

    def __post_init__(self) -> None:
        for name in ('transfers', 'no_responses', 'message_errors', 'retries'):
            _u16(name, getattr(self, name))

    def words(self) -> list[int]:
        """The 4 data words, in field order."""
        return [self.transfers, self.no_responses, self.message_errors, self.retries]


@dataclass(frozen=True)
class GroundHealth:
    """RT->BC health: rig state, per-joint faults, joints answering (bit i-1 = joint i), buses."""

    rig_state: RigState
    joint_faults: tuple[JointFault, ...]
    joints_online_mask: int
    bus_a: BusHealth
    bus_b: BusHealth

    def __post_init__(self) -> None:
        object.__setattr__(self, 'rig_state', _enum(RigState, 'rig_state', self.rig_state))
        faults = tuple(self.joint_faults)
        if len(faults) != JOINT_COUNT:
            raise EncodeRangeError('len(joint_faults)', len(faults), JOINT_COUNT, JOINT_COUNT)
        object.__setattr__(
            self, 'joint_faults', tuple(JointFault(_u16('joint_faults', int(f))) for f in faults)
        )
        if not 0 <= _u16('joints_online_mask', self.joints_online_mask) < 2**JOINT_COUNT:
            raise EncodeRangeError(
                'joints_online_mask', self.joints_online_mask, 0, 2**JOINT_COUNT - 1
            )


def _encode_joint_vectors(
    positions_rad: Sequence[float], velocities_rad_s: Sequence[float]
) -> list[int]:
    words: list[int] = []
    for value in positions_rad:
        words.extend(encode_angle_rad(value))
    for value in velocities_rad_s:
        words.extend(encode_velocity_rad_s(value))
    return words


def _decode_joint_vectors(words: Sequence[int]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    positions = tuple(decode_angle_rad(words[2 * i : 2 * i + 2]) for i in range(JOINT_COUNT))
    base = 2 * JOINT_COUNT
    velocities = tuple(
        decode_velocity_rad_s(words[base + 2 * i : base + 2 * i + 2]) for i in range(JOINT_COUNT)
    )
    return positions, velocities


def encode_ground_joint_commands(message: GroundJointCommands) -> list[int]:
    """The 30 data words of the ground joint command set (SA 1, receive)."""
    return [
        message.sequence,
        *_encode_joint_vectors(message.positions_rad, message.velocities_rad_s),
        message.isolated_mask,
    ]


def decode_ground_joint_commands(words: Sequence[int]) -> GroundJointCommands:
    """Ground joint command set from its 30 data words."""
    words = _check_words(words, GROUND_JOINT_COMMANDS_WORDS, 'ground joint commands')
    positions, velocities = _decode_joint_vectors(words[1:-1])
    if words[-1] >= 2**JOINT_COUNT:
        raise WordFormatError(words[-1], 'ground joint commands: isolated mask beyond joint 7')
    return GroundJointCommands(words[0], positions, velocities, words[-1])


def encode_rig_command(message: RigCommandMessage) -> list[int]:
    """The 2 data words of a rig command (SA 2, receive)."""
    return [int(message.command), message.sequence]


def decode_rig_command(words: Sequence[int]) -> RigCommandMessage:
    """Rig command from its 2 data words."""
    words = _check_words(words, RIG_COMMAND_WORDS, 'rig command')
    return RigCommandMessage(_decode_enum(RigCommand, words[0], 'rig command'), words[1])


def encode_ground_joint_state(message: GroundJointState) -> list[int]:
    """The 30 data words of the ground joint state (SA 3, transmit)."""
    return [
        message.frame_counter,
        message.applied_sequence,
        *_encode_joint_vectors(message.positions_rad, message.velocities_rad_s),
    ]


def decode_ground_joint_state(words: Sequence[int]) -> GroundJointState:
    """Ground joint state from its 30 data words."""
    words = _check_words(words, GROUND_JOINT_STATE_WORDS, 'ground joint state')
    positions, velocities = _decode_joint_vectors(words[2:])
    return GroundJointState(words[0], words[1], positions, velocities)


def encode_ground_health(message: GroundHealth) -> list[int]:
    """The 17 data words of the ground health message (SA 4, transmit)."""
    return [
        int(message.rig_state),
        *(int(f) for f in message.joint_faults),
        message.joints_online_mask,
        *message.bus_a.words(),
        *message.bus_b.words(),
    ]


def decode_ground_health(words: Sequence[int]) -> GroundHealth:
    """Ground health from its 17 data words."""
    words = _check_words(words, GROUND_HEALTH_WORDS, 'ground health')
    state = _decode_enum(RigState, words[0], 'ground health rig state')
    faults = tuple(JointFault(word) for word in words[1 : 1 + JOINT_COUNT])
    mask = words[1 + JOINT_COUNT]
    if mask >= 2**JOINT_COUNT:
        raise WordFormatError(mask, 'ground health: joints-online mask beyond joint 7')
    base = 2 + JOINT_COUNT
    return GroundHealth(
        state,
        faults,
        mask,
        BusHealth(*words[base : base + 4]),
        BusHealth(*words[base + 4 : base + 8]),
    )


def ground_command_word(transmit: bool, subaddress: int) -> CommandWord:
    """Command word of a ground-bus message to the central controller (word count from SA)."""
    counts = {
        (False, SA_GROUND_JOINT_COMMANDS): GROUND_JOINT_COMMANDS_WORDS,
        (False, SA_RIG_COMMAND): RIG_COMMAND_WORDS,
        (True, SA_GROUND_JOINT_STATE): GROUND_JOINT_STATE_WORDS,
        (True, SA_GROUND_HEALTH): GROUND_HEALTH_WORDS,
    }
    if (transmit, subaddress) not in counts:
        raise EncodeRangeError(
            'ground (transmit, subaddress)', (transmit, subaddress), 'one of', sorted(counts)
        )
    return CommandWord.data_transfer(
        CENTRAL_CONTROLLER_GROUND_RT_ADDRESS, transmit, subaddress, counts[(transmit, subaddress)]
    )


_JOINT_BUS_DECODERS = {
    (False, SA_JOINT_COMMAND): decode_joint_command,
    (True, SA_JOINT_TELEMETRY): decode_joint_telemetry,
}
_GROUND_BUS_DECODERS = {
    (False, SA_GROUND_JOINT_COMMANDS): decode_ground_joint_commands,
    (False, SA_RIG_COMMAND): decode_rig_command,
    (True, SA_GROUND_JOINT_STATE): decode_ground_joint_state,
    (True, SA_GROUND_HEALTH): decode_ground_health,
}


def decode_bus_message(bus_kind: str, command: CommandWord, data: Sequence[int]) -> object | None:
    """Decode the data of a transfer on bus kind 'joint' or 'ground' (see topics.BUS_TOPICS).

    Returns the message dataclass, or None when the subaddress carries no rig message (mode
    commands, unknown subaddresses); raises a LinkError when it does but the data are bad.
    """
    decoders = {'joint': _JOINT_BUS_DECODERS, 'ground': _GROUND_BUS_DECODERS}.get(bus_kind)
    if decoders is None:
        raise UnknownTypeError(bus_kind, ('joint', 'ground'))
    if command.is_mode_command:
        return None
    decoder = decoders.get((command.transmit, command.subaddress))
    return None if decoder is None else decoder(data)


# ---- UDP payloads --------------------------------------------------------------------------


class MessageType(IntEnum):
    """UDP datagram type codes."""

    TASK_CHUNK = 1
    START = 2
    PAUSE = 3
    RESUME = 4
    STOP = 5
    ESTOP = 6
    OBSTACLE_UPDATE = 7
    ACK = 8
    NAK = 9
    JOINT_COMMAND = 10
    JOINT_TELEMETRY = 11
    STATUS = 12
    HEARTBEAT = 13


OPERATOR_COMMAND_TYPES: frozenset[MessageType] = frozenset(
    {
        MessageType.TASK_CHUNK,
        MessageType.START,
        MessageType.PAUSE,
        MessageType.RESUME,
        MessageType.STOP,
        MessageType.ESTOP,
        MessageType.OBSTACLE_UPDATE,
        MessageType.HEARTBEAT,
    }
)
"""Types that must carry the HMAC-SHA256 tag (the operator's commands)."""


def _unpack(fmt: struct.Struct, data: bytes, type_name: str) -> tuple:
    if len(data) != fmt.size:
        raise LengthError(len(data), f'{fmt.size}', f'{type_name} payload')
    return fmt.unpack(data)


def _text_field(data: bytes, offset: int, type_name: str, field: str) -> str:
    """A u16-length-prefixed UTF-8 string that must end the payload exactly."""
    if len(data) < offset + 2:
        raise LengthError(len(data), f'>= {offset + 2}', f'{type_name} payload')
    (length,) = struct.unpack_from('<H', data, offset)
    raw = data[offset + 2 :]
    if len(raw) != length:
        raise LengthError(len(data), f'{offset + 2 + length}', f'{type_name} payload')
    try:
        return raw.decode('utf-8')
    except UnicodeDecodeError as error:
        raise PayloadError(type_name, field, raw, f'not UTF-8: {error}') from None


def _pack_text(text: str) -> bytes:
    raw = text.encode('utf-8')
    if len(raw) > 0xFFFF:
        raise EncodeRangeError('text bytes', len(raw), 0, 0xFFFF)
    return struct.pack('<H', len(raw)) + raw


def _build(cls: type, type_name: str, *args: object) -> object:
    """Construct a payload from decoded fields; a field check failing is a PayloadError."""
    try:
        return cls(*args)
    except EncodeRangeError as error:
        raise PayloadError(type_name, error.name, error.value, str(error)) from None


def _u32(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 0xFFFFFFFF:
        raise EncodeRangeError(name, value, 0, 0xFFFFFFFF)
    return value


@dataclass(frozen=True)
class TaskChunk:
    """One chunk of a scenario YAML text: task id, chunk index, chunk count, bytes."""

    TYPE: ClassVar[MessageType] = MessageType.TASK_CHUNK
    _HEAD: ClassVar[struct.Struct] = struct.Struct('<IHH')
    task_id: int
    index: int
    count: int
    data: bytes

    def __post_init__(self) -> None:
        _u32('task_id', self.task_id)
        _u16('count', self.count)
        if self.count < 1:
            raise EncodeRangeError('count', self.count, 1, 0xFFFF)
        if (
            isinstance(self.index, bool)
            or not isinstance(self.index, int)
            or not (0 <= self.index < self.count)
        ):
            raise EncodeRangeError('index', self.index, 0, self.count - 1)
        if not isinstance(self.data, bytes):
            raise EncodeRangeError('data', type(self.data).__name__, 'bytes', 'bytes')

    def to_bytes(self) -> bytes:
        """Payload bytes: '<IHH' task_id, index, count, then the chunk bytes."""
        return self._HEAD.pack(self.task_id, self.index, self.count) + self.data

    @classmethod
    def from_bytes(cls, data: bytes) -> TaskChunk:
        """Decode; LengthError when shorter than the 8-byte head."""
        if len(data) < cls._HEAD.size:
            raise LengthError(len(data), f'>= {cls._HEAD.size}', 'TASK_CHUNK payload')
        task_id, index, count = cls._HEAD.unpack_from(data)
        return _build(cls, 'TASK_CHUNK', task_id, index, count, bytes(data[cls._HEAD.size :]))


@dataclass(frozen=True)
class _TaskControl:
    """Common layout of START/PAUSE/RESUME/STOP/HEARTBEAT: '<I' task id."""

    _FMT: ClassVar[struct.Struct] = struct.Struct('<I')
    task_id: int

    def __post_init__(self) -> None:
        _u32('task_id', self.task_id)

    def to_bytes(self) -> bytes:
        """Payload bytes: '<I' task id."""
        return self._FMT.pack(self.task_id)

    @classmethod
    def from_bytes(cls, data: bytes) -> _TaskControl:
        """Decode; LengthError unless exactly 4 bytes."""
        (task_id,) = _unpack(cls._FMT, data, cls.TYPE.name)
        return cls(task_id)


@dataclass(frozen=True)
class Start(_TaskControl):
    """Start the loaded task."""

    TYPE: ClassVar[MessageType] = MessageType.START


@dataclass(frozen=True)
class Pause(_TaskControl):
    """Pause the running task (the arm holds)."""

    TYPE: ClassVar[MessageType] = MessageType.PAUSE


@dataclass(frozen=True)
class Resume(_TaskControl):
    """Resume a paused task."""

    TYPE: ClassVar[MessageType] = MessageType.RESUME


@dataclass(frozen=True)
class Stop(_TaskControl):
    """Stop the task (controlled stop, the arm holds)."""

    TYPE: ClassVar[MessageType] = MessageType.STOP


@dataclass(frozen=True)
class Heartbeat(_TaskControl):
    """The operator console is there, following the task (the notebook's deadman; no ACK)."""

    TYPE: ClassVar[MessageType] = MessageType.HEARTBEAT


@dataclass(frozen=True)
class EStop:
    """Emergency stop of the whole rig (empty payload)."""

    TYPE: ClassVar[MessageType] = MessageType.ESTOP

    def to_bytes(self) -> bytes:
        """Payload bytes: none."""
        return b''

    @classmethod
    def from_bytes(cls, data: bytes) -> EStop:
        """Decode; LengthError unless empty."""
        if data:
            raise LengthError(len(data), '0', 'ESTOP payload')
        return cls()


@dataclass(frozen=True)
class ObstacleUpdate:
    """New position [m] and velocity [m/s] (world frame) of obstacle `index` of the task."""

    TYPE: ClassVar[MessageType] = MessageType.OBSTACLE_UPDATE
    _FMT: ClassVar[struct.Struct] = struct.Struct('<IH3d3d')
    task_id: int
    index: int
    position_m: tuple[float, float, float]
    velocity_m_s: tuple[float, float, float]

    def __post_init__(self) -> None:
        _u32('task_id', self.task_id)
        _u16('index', self.index)
        object.__setattr__(self, 'position_m', _floats('position_m', self.position_m, 3))
        object.__setattr__(self, 'velocity_m_s', _floats('velocity_m_s', self.velocity_m_s, 3))

    def to_bytes(self) -> bytes:
        """Payload bytes: '<IH3d3d' task id, index, position, velocity."""
        return self._FMT.pack(self.task_id, self.index, *self.position_m, *self.velocity_m_s)

    @classmethod
    def from_bytes(cls, data: bytes) -> ObstacleUpdate:
        """Decode; LengthError unless 54 bytes, PayloadError for non-finite values."""
        fields = _unpack(cls._FMT, data, 'OBSTACLE_UPDATE')
        return _build(cls, 'OBSTACLE_UPDATE', fields[0], fields[1], fields[2:5], fields[5:8])


@dataclass(frozen=True)
class Ack:
    """Acceptance of datagram `sequence` of type `acked_type`."""

    TYPE: ClassVar[MessageType] = MessageType.ACK
    _FMT: ClassVar[struct.Struct] = struct.Struct('<IB')
    sequence: int
    acked_type: int

    def __post_init__(self) -> None:
        _u32('sequence', self.sequence)
        if (
            isinstance(self.acked_type, bool)
            or not isinstance(self.acked_type, int)
            or not (0 <= self.acked_type <= 0xFF)
        ):
            raise EncodeRangeError('acked_type', self.acked_type, 0, 0xFF)

    def to_bytes(self) -> bytes:
        """Payload bytes: '<IB' acknowledged sequence, acknowledged type code."""
        return self._FMT.pack(self.sequence, self.acked_type)

    @classmethod
    def from_bytes(cls, data: bytes) -> Ack:
        """Decode; LengthError unless 5 bytes."""
        return cls(*_unpack(cls._FMT, data, 'ACK'))


@dataclass(frozen=True)
class Nak:
    """Refusal of datagram `sequence` (type code `refused_type`, 0 if unknown) with a reason."""

    TYPE: ClassVar[MessageType] = MessageType.NAK
    _HEAD: ClassVar[struct.Struct] = struct.Struct('<IB')
    sequence: int
    refused_type: int
    reason: str

    def __post_init__(self) -> None:
        _u32('sequence', self.sequence)
        if (
            isinstance(self.refused_type, bool)
            or not isinstance(self.refused_type, int)
            or not (0 <= self.refused_type <= 0xFF)
        ):
            raise EncodeRangeError('refused_type', self.refused_type, 0, 0xFF)
        if not isinstance(self.reason, str):
            raise EncodeRangeError('reason', self.reason, 'str', 'str')

    def to_bytes(self) -> bytes:
        """Payload bytes: '<IB' sequence, type, then '<H' length and the UTF-8 reason."""
        return self._HEAD.pack(self.sequence, self.refused_type) + _pack_text(self.reason)

    @classmethod
    def from_bytes(cls, data: bytes) -> Nak:
        """Decode; LengthError on a bad length, PayloadError on bad UTF-8."""
        if len(data) < cls._HEAD.size:
            raise LengthError(len(data), f'>= {cls._HEAD.size}', 'NAK payload')
        sequence, refused_type = cls._HEAD.unpack_from(data)
        return cls(sequence, refused_type, _text_field(data, cls._HEAD.size, 'NAK', 'reason'))


@dataclass(frozen=True)
class JointCommandSet:
    """Notebook -> ground inspection: 7 position [rad] and 7 velocity [rad/s] commands, and the
    joints the notebook has given up after a failure (`isolated_mask`, bit j-1 = joint j)."""

    TYPE: ClassVar[MessageType] = MessageType.JOINT_COMMAND
    _FMT: ClassVar[struct.Struct] = struct.Struct(f'<d{JOINT_COUNT}d{JOINT_COUNT}dB')
    sim_time_s: float
    positions_rad: tuple[float, ...]
    velocities_rad_s: tuple[float, ...]
    isolated_mask: int = 0

    def __post_init__(self) -> None:
        (sim_time,) = _floats('sim_time_s', (self.sim_time_s,), 1)
        object.__setattr__(self, 'sim_time_s', sim_time)
        object.__setattr__(self, 'positions_rad', _floats('positions_rad', self.positions_rad))
        object.__setattr__(
            self, 'velocities_rad_s', _floats('velocities_rad_s', self.velocities_rad_s)
        )
        _joint_mask('isolated_mask', self.isolated_mask)

    def to_bytes(self) -> bytes:
        """Payload bytes: '<d7d7dB' sim time [s], positions, velocities, isolated mask."""
        return self._FMT.pack(
            self.sim_time_s, *self.positions_rad, *self.velocities_rad_s, self.isolated_mask
        )

    @classmethod
    def from_bytes(cls, data: bytes) -> JointCommandSet:
        """Decode; LengthError unless 121 bytes, PayloadError for non-finite values or a mask
        beyond joint 7."""
        f = _unpack(cls._FMT, data, 'JOINT_COMMAND')
        n = JOINT_COUNT
        return _build(cls, 'JOINT_COMMAND', f[0], f[1 : 1 + n], f[1 + n : 1 + 2 * n], f[1 + 2 * n])


@dataclass(frozen=True)
class JointTelemetrySet:
    """Ground inspection -> notebook -> console: measured joints, faults and rig state."""

    TYPE: ClassVar[MessageType] = MessageType.JOINT_TELEMETRY
    _FMT: ClassVar[struct.Struct] = struct.Struct(f'<d{JOINT_COUNT}d{JOINT_COUNT}d{JOINT_COUNT}HB')
    sim_time_s: float
    positions_rad: tuple[float, ...]
    velocities_rad_s: tuple[float, ...]
    joint_faults: tuple[JointFault, ...]
    rig_state: RigState

    def __post_init__(self) -> None:
        (sim_time,) = _floats('sim_time_s', (self.sim_time_s,), 1)
        object.__setattr__(self, 'sim_time_s', sim_time)
        object.__setattr__(self, 'positions_rad', _floats('positions_rad', self.positions_rad))
        object.__setattr__(
            self, 'velocities_rad_s', _floats('velocities_rad_s', self.velocities_rad_s)
        )
        faults = tuple(self.joint_faults)
        if len(faults) != JOINT_COUNT:
            raise EncodeRangeError('len(joint_faults)', len(faults), JOINT_COUNT, JOINT_COUNT)
        object.__setattr__(
            self, 'joint_faults', tuple(JointFault(_u16('joint_faults', int(f))) for f in faults)
        )
        object.__setattr__(self, 'rig_state', _enum(RigState, 'rig_state', self.rig_state))

    def to_bytes(self) -> bytes:
        """Payload bytes: '<d7d7d7HB' sim time, positions, velocities, faults, rig state."""
        return self._FMT.pack(
            self.sim_time_s,
            *self.positions_rad,
            *self.velocities_rad_s,
            *(int(f) for f in self.joint_faults),
            int(self.rig_state),
        )

    @classmethod
    def from_bytes(cls, data: bytes) -> JointTelemetrySet:
        """Decode; LengthError unless 135 bytes, PayloadError for bad values."""
        f = _unpack(cls._FMT, data, 'JOINT_TELEMETRY')
        n = JOINT_COUNT
        return _build(
            cls,
            'JOINT_TELEMETRY',
            f[0],
            f[1 : 1 + n],
            f[1 + n : 1 + 2 * n],
            f[1 + 2 * n : 1 + 3 * n],
            f[1 + 3 * n],
        )


@dataclass(frozen=True)
class Status:
    """Notebook -> console: task state, progress 0..1, min clearance [m], end error [m], fault."""

    TYPE: ClassVar[MessageType] = MessageType.STATUS
    _HEAD: ClassVar[struct.Struct] = struct.Struct('<IBddd')
    task_id: int
    state: TaskState
    progress: float
    min_clearance_m: float
    end_error_m: float
    fault: str = ''

    def __post_init__(self) -> None:
        _u32('task_id', self.task_id)
        object.__setattr__(self, 'state', _enum(TaskState, 'state', self.state))
        progress, clearance, error = _floats(
            'progress/min_clearance_m/end_error_m',
            (self.progress, self.min_clearance_m, self.end_error_m),
            3,
        )
        if not 0.0 <= progress <= 1.0:
            raise EncodeRangeError('progress', progress, 0.0, 1.0)
        if error < 0.0:
            raise EncodeRangeError('end_error_m', error, 0.0, 'inf')
        object.__setattr__(self, 'progress', progress)
        object.__setattr__(self, 'min_clearance_m', clearance)
        object.__setattr__(self, 'end_error_m', error)
        if not isinstance(self.fault, str):
            raise EncodeRangeError('fault', self.fault, 'str', 'str')

    def to_bytes(self) -> bytes:
        """Payload bytes: '<IBddd' task id, state, progress, clearance, error, then the fault text
        as '<H' length + UTF-8."""
        return self._HEAD.pack(
            self.task_id, int(self.state), self.progress, self.min_clearance_m, self.end_error_m
        ) + _pack_text(self.fault)

    @classmethod
    def from_bytes(cls, data: bytes) -> Status:
        """Decode; LengthError on a bad length, PayloadError on bad values or UTF-8."""
        if len(data) < cls._HEAD.size:
            raise LengthError(len(data), f'>= {cls._HEAD.size}', 'STATUS payload')
        head = cls._HEAD.unpack_from(data)
        fault = _text_field(data, cls._HEAD.size, 'STATUS', 'fault')
        return _build(cls, 'STATUS', *head, fault)


Payload = (
    TaskChunk
    | Start
    | Pause
    | Resume
    | Stop
    | Heartbeat
    | EStop
    | ObstacleUpdate
    | Ack
    | Nak
    | JointCommandSet
    | JointTelemetrySet
    | Status
)
"""Any UDP payload dataclass."""

PAYLOAD_CLASSES: dict[MessageType, type] = {
    cls.TYPE: cls
    for cls in (
        TaskChunk,
        Start,
        Pause,
        Resume,
        Stop,
        Heartbeat,
        EStop,
        ObstacleUpdate,
        Ack,
        Nak,
        JointCommandSet,
        JointTelemetrySet,
        Status,
    )
}


def decode_payload(type_code: int, data: bytes) -> Payload:
    """Payload dataclass from its type code and bytes; UnknownTypeError for undefined codes."""
    try:
        cls = PAYLOAD_CLASSES[MessageType(type_code)]
    except ValueError:
        raise UnknownTypeError(type_code, tuple(t.name for t in MessageType)) from None
    return cls.from_bytes(bytes(data))
