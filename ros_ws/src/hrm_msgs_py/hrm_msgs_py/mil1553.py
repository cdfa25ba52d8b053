"""MIL-STD-1553B as the emulated joint and ground buses use it: words, message formats, timing.

Wire word (one element of the carrier array), as an int:

    bit 0-15   the 16 data bits (bit 15 is the first bit on the wire, MSB first)
    bit 16     parity bit: odd parity over bits 0-15 plus this bit, as the standard defines it
    bit 17     first half of the 3-bit-time sync waveform: 1 = command/status sync, 0 = data sync
    bit 18     second half of the sync waveform: always the complement of bit 17
    bit 19-31  zero

On the wire the sync is a Manchester-invalid waveform (high then low for command/status, low then
high for data); bits 17/18 are those two halves, so any single corrupted bit of a word is caught at
word level, as on the real bus: bits 0-16 by parity, bit 17 or 18 by an invalid sync pattern, bits
19-31 as out-of-range.

A bus segment is what one terminal transmits in one go (bus controller: command word(s) and, for
BC->RT, data words; remote terminal: status word and, when it transmits, data words). A transfer
(one message format of the standard) is the ordered list of segments on the bus, built by
`transfer_segments` and parsed back, with every consistency check, by `parse_transfer`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum, IntEnum, StrEnum
from typing import Literal

from hrm_msgs_py.errors import (
    AddressMismatch,
    EncodeRangeError,
    LengthError,
    ParityError,
    SegmentOrderError,
    SyncError,
    WordCountMismatch,
    WordFormatError,
)

BROADCAST_ADDRESS = 31
MAX_RT_ADDRESS = 30
MODE_SUBADDRESSES = (0, 31)
MAX_DATA_WORDS = 32
_WORD_MASK = 0xFFFF
_PARITY_BIT = 1 << 16
_SYNC_FIRST_HALF = 1 << 17
_SYNC_SECOND_HALF = 1 << 18
PARITY_BIT = _PARITY_BIT
"""The parity bit of a wire word (flipping it makes a parity error)."""
SYNC_BITS = _SYNC_FIRST_HALF | _SYNC_SECOND_HALF
"""Both sync halves (flipping them turns a command/status sync into a data sync and back)."""
_VALID_BITS = (1 << 19) - 1

SegmentSource = Literal['bc', 'rt']


class SyncType(IntEnum):
    """The two sync waveforms: data words vs command and status words."""

    DATA = 0
    COMMAND_STATUS = 1


class Bus(StrEnum):
    """The dual-redundant buses; every bus has one topic per channel (see topics.py)."""

    A = 'a'
    B = 'b'


class ModeCode(IntEnum):
    """Mode codes defined by MIL-STD-1553B; codes 16-31 carry one data word."""

    DYNAMIC_BUS_CONTROL = 0
    SYNCHRONIZE = 1
    TRANSMIT_STATUS_WORD = 2
    INITIATE_SELF_TEST = 3
    TRANSMITTER_SHUTDOWN = 4
    OVERRIDE_TRANSMITTER_SHUTDOWN = 5
    INHIBIT_TERMINAL_FLAG = 6
    OVERRIDE_INHIBIT_TERMINAL_FLAG = 7
    RESET_REMOTE_TERMINAL = 8
    TRANSMIT_VECTOR_WORD = 16
    SYNCHRONIZE_WITH_DATA_WORD = 17
    TRANSMIT_LAST_COMMAND = 18
    TRANSMIT_BIT_WORD = 19
    SELECTED_TRANSMITTER_SHUTDOWN = 20
    OVERRIDE_SELECTED_TRANSMITTER_SHUTDOWN = 21


@dataclass(frozen=True)
class ModeCodeSpec:
    """What the standard requires of a defined mode code: its T/R bit, broadcast legality."""

    transmit: bool
    broadcast_allowed: bool


MODE_CODE_SPECS: dict[ModeCode, ModeCodeSpec] = {
    ModeCode.DYNAMIC_BUS_CONTROL: ModeCodeSpec(True, False),
    ModeCode.SYNCHRONIZE: ModeCodeSpec(True, True),
    ModeCode.TRANSMIT_STATUS_WORD: ModeCodeSpec(True, False),
    ModeCode.INITIATE_SELF_TEST: ModeCodeSpec(True, True),
    ModeCode.TRANSMITTER_SHUTDOWN: ModeCodeSpec(True, True),
    ModeCode.OVERRIDE_TRANSMITTER_SHUTDOWN: ModeCodeSpec(True, True),
    ModeCode.INHIBIT_TERMINAL_FLAG: ModeCodeSpec(True, True),
    ModeCode.OVERRIDE_INHIBIT_TERMINAL_FLAG: ModeCodeSpec(True, True),
    ModeCode.RESET_REMOTE_TERMINAL: ModeCodeSpec(True, True),
    ModeCode.TRANSMIT_VECTOR_WORD: ModeCodeSpec(True, False),
    ModeCode.SYNCHRONIZE_WITH_DATA_WORD: ModeCodeSpec(False, True),
    ModeCode.TRANSMIT_LAST_COMMAND: ModeCodeSpec(True, False),
    ModeCode.TRANSMIT_BIT_WORD: ModeCodeSpec(True, False),
    ModeCode.SELECTED_TRANSMITTER_SHUTDOWN: ModeCodeSpec(False, True),
    ModeCode.OVERRIDE_SELECTED_TRANSMITTER_SHUTDOWN: ModeCodeSpec(False, True),
}


def mode_code_has_data(mode_code: int) -> bool:
    """Mode codes 16-31 carry one data word (its direction is the command's T/R bit)."""
    return mode_code >= 16


def mode_code_spec(mode_code: int) -> ModeCodeSpec | None:
    """The standard's requirements for a defined mode code; None for a reserved one."""
    try:
        return MODE_CODE_SPECS[ModeCode(mode_code)]
    except ValueError:
        return None


def _check_int(name: str, value: object, minimum: int, maximum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not minimum <= value <= maximum:
        raise EncodeRangeError(name, value, minimum, maximum)
    return value


def odd_parity_bit(value16: int) -> int:
    """The parity bit that makes the count of ones over the 16 bits plus parity odd."""
    return 0 if (value16 & _WORD_MASK).bit_count() % 2 else 1


def encode_wire_word(sync: SyncType, value16: int) -> int:
    """Wire word for 16 data bits with the given sync (layout in the module docstring)."""
    _check_int('value16', value16, 0, _WORD_MASK)
    sync = SyncType(sync)
    sync_bits = _SYNC_FIRST_HALF if sync is SyncType.COMMAND_STATUS else _SYNC_SECOND_HALF
    return sync_bits | (odd_parity_bit(value16) << 16) | value16


def decode_wire_word(raw: int) -> tuple[SyncType, int]:
    """(sync, 16 data bits) of a wire word; raises WordFormatError or ParityError when invalid."""
    if isinstance(raw, bool) or not isinstance(raw, int) or raw < 0:
        raise WordFormatError(raw, 'a wire word is a non-negative int')
    if raw & ~_VALID_BITS:
        raise WordFormatError(raw, 'bits above 18 set')
    first, second = bool(raw & _SYNC_FIRST_HALF), bool(raw & _SYNC_SECOND_HALF)
    if first == second:
        raise WordFormatError(raw, 'invalid sync waveform (both halves equal)')
    value16 = raw & _WORD_MASK
    parity = (raw >> 16) & 1
    expected = odd_parity_bit(value16)
    if parity != expected:
        raise ParityError(raw, parity, expected)
    return (SyncType.COMMAND_STATUS if first else SyncType.DATA), value16


def data_word(value16: int) -> int:
    """Wire word of one data word (data sync)."""
    return encode_wire_word(SyncType.DATA, value16)


@dataclass(frozen=True)
class CommandWord:
    """A command word: address 15-11, T/R 10, subaddress/mode 9-5, word count/mode code 4-0.

    For a data transfer (subaddress 1-30) `word_count` is 1-32 (encoded 0 for 32) and `mode_code`
    is None; for a mode command (subaddress 0 or 31) `mode_code` is 0-31 and `word_count` is None.
    Use `CommandWord.data_transfer(...)` and `CommandWord.mode(...)` to build one.
    """

    rt_address: int
    transmit: bool
    subaddress: int
    word_count: int | None = None
    mode_code: int | None = None

    def __post_init__(self) -> None:
        _check_int('rt_address', self.rt_address, 0, BROADCAST_ADDRESS)
        if not isinstance(self.transmit, bool):
            raise EncodeRangeError('transmit', self.transmit, False, True)
        _check_int('subaddress', self.subaddress, 0, 31)
        if self.subaddress in MODE_SUBADDRESSES:
            if self.word_count is not None:
                raise EncodeRangeError('word_count (mode command)', self.word_count, None, None)
            _check_int('mode_code', self.mode_code, 0, 31)
            spec = mode_code_spec(self.mode_code)
            if spec is not None and spec.transmit != self.transmit:
                raise WordFormatError(
                    self.to_bits(), f'mode code {self.mode_code} requires T/R={int(spec.transmit)}'
                )
        else:
            if self.mode_code is not None:
                raise EncodeRangeError('mode_code (data transfer)', self.mode_code, None, None)
            _check_int('word_count', self.word_count, 1, MAX_DATA_WORDS)

    @classmethod
    def data_transfer(
        cls, rt_address: int, transmit: bool, subaddress: int, word_count: int
    ) -> CommandWord:
        """Command for a data transfer of `word_count` words to (transmit=False) or from an RT."""
        return cls(rt_address, transmit, subaddress, word_count=word_count)

    @classmethod
    def mode(
        cls, rt_address: int, mode_code: int, transmit: bool | None = None, subaddress: int = 0
    ) -> CommandWord:
        """Mode command; T/R defaults to the one the standard requires (transmit for reserved)."""
        if transmit is None:
            spec = mode_code_spec(mode_code)
            transmit = True if spec is None else spec.transmit
        return cls(rt_address, transmit, subaddress, mode_code=mode_code)

    @property
    def is_mode_command(self) -> bool:
        """True for subaddress 0 or 31."""
        return self.subaddress in MODE_SUBADDRESSES

    @property
    def is_broadcast(self) -> bool:
        """True when addressed to RT 31 (every RT receives, none answers with status)."""
        return self.rt_address == BROADCAST_ADDRESS

    @property
    def data_word_count(self) -> int:
        """Number of data words this command moves (1 for a mode code with data, 0 without)."""
        if self.is_mode_command:
            return 1 if mode_code_has_data(self.mode_code) else 0
        return self.word_count

    def to_bits(self) -> int:
        """The 16 data bits of this command word."""
        low = self.mode_code if self.is_mode_command else self.word_count % MAX_DATA_WORDS
        return (self.rt_address << 11) | (int(self.transmit) << 10) | (self.subaddress << 5) | low

    @classmethod
    def from_bits(cls, value16: int) -> CommandWord:
        """Command word from its 16 data bits (word count 0 means 32)."""
        _check_int('value16', value16, 0, _WORD_MASK)
        rt_address, transmit = value16 >> 11, bool((value16 >> 10) & 1)
        subaddress, low = (value16 >> 5) & 0x1F, value16 & 0x1F
        if subaddress in MODE_SUBADDRESSES:
            return cls(rt_address, transmit, subaddress, mode_code=low)
        return cls(rt_address, transmit, subaddress, word_count=low or MAX_DATA_WORDS)

    def to_wire(self) -> int:
        """Wire word (command/status sync)."""
        return encode_wire_word(SyncType.COMMAND_STATUS, self.to_bits())

    def describe(self) -> str:
        """Short text such as 'RT05 R SA01 WC5' or 'RT31 T MC1(SYNCHRONIZE)' for monitor lines."""
        direction = 'T' if self.transmit else 'R'
        if self.is_mode_command:
            name = ModeCode(self.mode_code).name if mode_code_spec(self.mode_code) else 'RESERVED'
            return f'RT{self.rt_address:02d} {direction} MC{self.mode_code}({name})'
        return f'RT{self.rt_address:02d} {direction} SA{self.subaddress:02d} WC{self.word_count}'


@dataclass(frozen=True)
class StatusWord:
    """A status word: address 15-11, ME 10, instr 9, SR 8, reserved 7-5 (zero), BCR 4, busy 3,
    SSF 2, DBCA 1, TF 0."""

    rt_address: int
    message_error: bool = False
    instrumentation: bool = False
    service_request: bool = False
    broadcast_received: bool = False
    busy: bool = False
    subsystem_flag: bool = False
    dynamic_bus_control_acceptance: bool = False
    terminal_flag: bool = False

    _FLAG_BITS = (
        ('message_error', 10),
        ('instrumentation', 9),
        ('service_request', 8),
        ('broadcast_received', 4),
        ('busy', 3),
        ('subsystem_flag', 2),
        ('dynamic_bus_control_acceptance', 1),
        ('terminal_flag', 0),
    )
    _RESERVED_MASK = 0b111 << 5

    def __post_init__(self) -> None:
        _check_int('rt_address', self.rt_address, 0, MAX_RT_ADDRESS)
        for name, _bit in self._FLAG_BITS:
            if not isinstance(getattr(self, name), bool):
                raise EncodeRangeError(name, getattr(self, name), False, True)

    def to_bits(self) -> int:
        """The 16 data bits of this status word."""
        bits = self.rt_address << 11
        for name, bit in self._FLAG_BITS:
            bits |= int(getattr(self, name)) << bit
        return bits

    @classmethod
    def from_bits(cls, value16: int) -> StatusWord:
        """Status word from its 16 data bits; reserved bits 7-5 set raise WordFormatError."""
        _check_int('value16', value16, 0, _WORD_MASK)
        if value16 & cls._RESERVED_MASK:
            raise WordFormatError(value16, 'status word reserved bits 7-5 set')
        if value16 >> 11 == BROADCAST_ADDRESS:
            raise WordFormatError(value16, 'status word from broadcast address 31')
        flags = {name: bool((value16 >> bit) & 1) for name, bit in cls._FLAG_BITS}
        return cls(value16 >> 11, **flags)

    def to_wire(self) -> int:
        """Wire word (command/status sync)."""
        return encode_wire_word(SyncType.COMMAND_STATUS, self.to_bits())

    @property
    def suppresses_data(self) -> bool:
        """Busy or message error: the RT sends its status word without data words."""
        return self.busy or self.message_error

    def describe(self) -> str:
        """Short text such as 'RT05 ok' or 'RT05 ME,BUSY' for monitor lines."""
        short = {
            'message_error': 'ME',
            'instrumentation': 'INSTR',
            'service_request': 'SR',
            'broadcast_received': 'BCR',
            'busy': 'BUSY',
            'subsystem_flag': 'SSF',
            'dynamic_bus_control_acceptance': 'DBCA',
            'terminal_flag': 'TF',
        }
        flags = [short[name] for name, _bit in self._FLAG_BITS if getattr(self, name)]
        return f'RT{self.rt_address:02d} {",".join(flags) if flags else "ok"}'


@dataclass(frozen=True)
class BusSegment:
    """The wire words one terminal transmits in one go; `source` is 'bc' or 'rt'.

    Words are kept raw (ints in the wire layout) so a terminal can inject a corrupted word; they
    are validated when decoded.
    """

    source: SegmentSource
    words: tuple[int, ...] = field(default=())

    def __post_init__(self) -> None:
        if self.source not in ('bc', 'rt'):
            raise WordFormatError(self.source, "segment source must be 'bc' or 'rt'")
        object.__setattr__(self, 'words', tuple(self.words))
        limit = 2 + MAX_DATA_WORDS if self.source == 'bc' else 1 + MAX_DATA_WORDS
        if not 1 <= len(self.words) <= limit:
            raise LengthError(len(self.words), f'1..{limit} words', f'{self.source} segment')


class TransferFormat(Enum):
    """The information transfer formats of MIL-STD-1553B."""

    BC_TO_RT = 'BC->RT'
    RT_TO_BC = 'RT->BC'
    RT_TO_RT = 'RT->RT'
    MODE_NO_DATA = 'MODE'
    MODE_DATA_TRANSMIT = 'MODE+DATA(T)'
    MODE_DATA_RECEIVE = 'MODE+DATA(R)'
    BROADCAST_BC_TO_RT = 'BCAST BC->RT'
    BROADCAST_RT_TO_RT = 'BCAST RT->RT'
    BROADCAST_MODE_NO_DATA = 'BCAST MODE'
    BROADCAST_MODE_DATA = 'BCAST MODE+DATA'


def transfer_format(command: CommandWord, tx_command: CommandWord | None = None) -> TransferFormat:
    """Format of the transfer started by `command` (and, for RT->RT, the transmit command)."""
    if tx_command is not None:
        return (
            TransferFormat.BROADCAST_RT_TO_RT
            if command.is_broadcast
            else (TransferFormat.RT_TO_RT)
        )
    if command.is_mode_command:
        has_data = mode_code_has_data(command.mode_code)
        if command.is_broadcast:
            return (
                TransferFormat.BROADCAST_MODE_DATA
                if has_data
                else TransferFormat.BROADCAST_MODE_NO_DATA
            )
        if not has_data:
            return TransferFormat.MODE_NO_DATA
        return (
            TransferFormat.MODE_DATA_TRANSMIT
            if command.transmit
            else TransferFormat.MODE_DATA_RECEIVE
        )
    if command.transmit:
        return TransferFormat.RT_TO_BC
    return TransferFormat.BROADCAST_BC_TO_RT if command.is_broadcast else TransferFormat.BC_TO_RT


def _check_rt_to_rt(command: CommandWord, tx_command: CommandWord) -> None:
    """Receive command + transmit command of an RT->RT transfer must agree."""
    if command.transmit or command.is_mode_command:
        raise WordFormatError(command.to_bits(), 'RT->RT first command must be a data receive')
    if not tx_command.transmit or tx_command.is_mode_command or tx_command.is_broadcast:
        raise WordFormatError(
            tx_command.to_bits(), 'RT->RT second command must be a data transmit to one RT'
        )
    if tx_command.word_count != command.word_count:
        raise WordCountMismatch(
            command.word_count, tx_command.word_count, 'RT->RT receive vs transmit command'
        )
    if tx_command.rt_address == command.rt_address:
        raise AddressMismatch(
            command.rt_address,
            tx_command.rt_address,
            'RT->RT transmitter must differ from receiver',
        )


def _check_broadcast_mode(command: CommandWord) -> None:
    if command.is_broadcast and command.is_mode_command:
        if command.transmit and mode_code_has_data(command.mode_code):
            raise WordFormatError(command.to_bits(), 'broadcast mode code cannot ask for data')
        spec = mode_code_spec(command.mode_code)
        if spec is not None and not spec.broadcast_allowed:
            raise WordFormatError(
                command.to_bits(), f'mode code {command.mode_code} is not legal as broadcast'
            )
    if command.is_broadcast and command.transmit and not command.is_mode_command:
        raise WordFormatError(command.to_bits(), 'broadcast transmit (RT->BC) is not a format')


@dataclass(frozen=True)
class Transfer:
    """One complete (or timed-out) 1553B message: commands, data values and status words.

    `command` is the first command word (the receive command of an RT->RT transfer),
    `tx_command` the transmit command of RT->RT, `data` the 16-bit data values in bus order,
    `statuses` the status words in bus order (RT->RT: transmitter then receiver). When
    `no_response` is True the expected RT answer(s) did not come: `statuses` holds those that did
    and `data` only what the BC sent.
    """

    command: CommandWord
    data: tuple[int, ...] = ()
    tx_command: CommandWord | None = None
    statuses: tuple[StatusWord, ...] = ()
    no_response: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, 'data', tuple(self.data))
        object.__setattr__(self, 'statuses', tuple(self.statuses))
        for index, value in enumerate(self.data):
            _check_int(f'data[{index}]', value, 0, _WORD_MASK)
        if self.tx_command is not None:
            _check_rt_to_rt(self.command, self.tx_command)
        _check_broadcast_mode(self.command)
        expected = expected_statuses(self.command, self.tx_command)
        if len(self.statuses) > len(expected) or (
            not self.no_response and len(self.statuses) != len(expected)
        ):
            raise WordCountMismatch(
                len(expected), len(self.statuses), f'{self.format.value} status words'
            )
        for status, address in zip(self.statuses, expected, strict=False):
            if status.rt_address != address:
                raise AddressMismatch(
                    address, status.rt_address, f'{self.format.value} status word'
                )
        if self.no_response and len(self.statuses) == len(expected):
            raise SegmentOrderError((), (), 'no_response set but every status word is present')
        allowed = self._allowed_data_counts()
        if len(self.data) not in allowed:
            raise WordCountMismatch(max(allowed), len(self.data), f'{self.format.value} data')

    def _allowed_data_counts(self) -> set[int]:
        """Data counts that are legal: a silent or busy/ME RT may leave its data out."""
        count = self.command.data_word_count
        if not _data_from_rt(self.command, self.tx_command):
            return {count}
        if not self.statuses:
            return {0}
        return {0, count} if self.statuses[0].suppresses_data else {count}

    @property
    def format(self) -> TransferFormat:
        """The message format (derived from the command words)."""
        return transfer_format(self.command, self.tx_command)


def _data_from_rt(command: CommandWord, tx_command: CommandWord | None) -> bool:
    """True when the data words come from an RT (RT->BC, RT->RT, transmit mode code with data)."""
    return tx_command is not None or command.transmit


def expected_statuses(
    command: CommandWord, tx_command: CommandWord | None = None
) -> tuple[int, ...]:
    """RT addresses of the status words the transfer expects, in bus order."""
    if tx_command is not None:
        if command.is_broadcast:
            return (tx_command.rt_address,)
        return (tx_command.rt_address, command.rt_address)
    return () if command.is_broadcast else (command.rt_address,)


def bc_segment(
    command: CommandWord, data: Sequence[int] = (), tx_command: CommandWord | None = None
) -> BusSegment:
    """Segment the BC transmits: command word(s), then its data words (BC->RT, mode receive)."""
    words = [command.to_wire()]
    if tx_command is not None:
        _check_rt_to_rt(command, tx_command)
        words.append(tx_command.to_wire())
    elif not command.transmit:
        if len(data) != command.data_word_count:
            raise WordCountMismatch(command.data_word_count, len(data), 'BC segment data')
        words.extend(data_word(value) for value in data)
    if (tx_command is not None or command.transmit) and data:
        raise WordCountMismatch(0, len(data), 'BC segment data of a transmit command')
    _check_broadcast_mode(command)
    return BusSegment('bc', tuple(words))


def rt_segment(status: StatusWord, data: Sequence[int] = ()) -> BusSegment:
    """Segment an RT transmits: its status word, then its data words when it transmits."""
    return BusSegment('rt', (status.to_wire(), *(data_word(value) for value in data)))


@dataclass(frozen=True)
class BcSegmentContent:
    """Decoded BC segment: command, RT->RT transmit command (or None) and the BC's data values."""

    command: CommandWord
    tx_command: CommandWord | None
    data: tuple[int, ...]

    @property
    def format(self) -> TransferFormat:
        """Format of the transfer this segment starts."""
        return transfer_format(self.command, self.tx_command)

    @property
    def rt_data_words(self) -> int:
        """Data words the (transmitting) RT must send in its answer."""
        return self.command.data_word_count if _data_from_rt(self.command, self.tx_command) else 0

    @property
    def expected_status_addresses(self) -> tuple[int, ...]:
        """RT addresses of the status words that must follow, in bus order."""
        return expected_statuses(self.command, self.tx_command)


@dataclass(frozen=True)
class RtSegmentContent:
    """Decoded RT segment: the status word and the data values that followed it."""

    status: StatusWord
    data: tuple[int, ...]


def decode_bc_segment(segment: BusSegment) -> BcSegmentContent:
    """Check and decode what a BC transmitted (every word valid, syncs and counts consistent)."""
    if segment.source != 'bc':
        raise SegmentOrderError((segment.source,), ('bc',), 'expected a BC segment')
    decoded = [decode_wire_word(raw) for raw in segment.words]
    if decoded[0][0] is not SyncType.COMMAND_STATUS:
        raise SyncError(0, 'command', 'data', 'BC segment')
    command = CommandWord.from_bits(decoded[0][1])
    tx_command = None
    rest = decoded[1:]
    if rest and rest[0][0] is SyncType.COMMAND_STATUS:
        tx_command = CommandWord.from_bits(rest[0][1])
        _check_rt_to_rt(command, tx_command)
        rest = rest[1:]
    _check_broadcast_mode(command)
    for index, (sync, _value) in enumerate(rest, start=len(decoded) - len(rest)):
        if sync is not SyncType.DATA:
            raise SyncError(index, 'data', 'command/status', 'BC segment')
    expected = 0 if _data_from_rt(command, tx_command) else command.data_word_count
    if len(rest) != expected:
        raise WordCountMismatch(expected, len(rest), f'BC segment ({command.describe()})')
    return BcSegmentContent(command, tx_command, tuple(value for _sync, value in rest))


def decode_rt_segment(
    segment: BusSegment,
    expected_data_words: int | None = None,
    expected_address: int | None = None,
) -> RtSegmentContent:
    """Check and decode what an RT transmitted.

    With `expected_data_words` the data count is checked (zero is also accepted when the status
    says busy or message error, as the standard lets the RT suppress its data); with
    `expected_address` the status word's address is checked.
    """
    if segment.source != 'rt':
        raise SegmentOrderError((segment.source,), ('rt',), 'expected an RT segment')
    decoded = [decode_wire_word(raw) for raw in segment.words]
    if decoded[0][0] is not SyncType.COMMAND_STATUS:
        raise SyncError(0, 'status', 'data', 'RT segment')
    status = StatusWord.from_bits(decoded[0][1])
    for index, (sync, _value) in enumerate(decoded[1:], start=1):
        if sync is not SyncType.DATA:
            raise SyncError(index, 'data', 'command/status', 'RT segment')
    data = tuple(value for _sync, value in decoded[1:])
    if expected_address is not None and status.rt_address != expected_address:
        raise AddressMismatch(expected_address, status.rt_address, 'RT segment status word')
    if (
        expected_data_words is not None
        and len(data) != expected_data_words
        and not (status.suppresses_data and not data)
    ):
        raise WordCountMismatch(
            expected_data_words, len(data), f'RT segment ({status.describe()})'
        )
    return RtSegmentContent(status, data)


def transfer_segments(transfer: Transfer) -> list[BusSegment]:
    """The ordered segments each terminal puts on the bus for `transfer`."""
    command, tx_command = transfer.command, transfer.tx_command
    from_rt = _data_from_rt(command, tx_command)
    segments = [bc_segment(command, () if from_rt else transfer.data, tx_command)]
    for index, status in enumerate(transfer.statuses):
        segments.append(rt_segment(status, transfer.data if from_rt and index == 0 else ()))
    return segments


def parse_transfer(segments: Sequence[BusSegment], timed_out: bool = False) -> Transfer:
    """Reconstruct the transfer from the segments seen on the bus, checking every field.

    Raises SegmentOrderError (wrong or extra segments), SyncError, WordCountMismatch,
    AddressMismatch, ParityError, WordFormatError. With `timed_out` True, missing trailing RT
    segments are accepted and the result has `no_response` set.
    """
    sources = tuple(segment.source for segment in segments)
    if not segments or segments[0].source != 'bc':
        raise SegmentOrderError(sources, ('bc', '...'), 'a transfer starts with a BC segment')
    head = decode_bc_segment(segments[0])
    addresses = head.expected_status_addresses
    answers = segments[1:]
    expected_sources = ('bc',) + ('rt',) * len(addresses)
    if len(answers) > len(addresses) or any(s.source != 'rt' for s in answers):
        raise SegmentOrderError(sources, expected_sources, 'unexpected segment')
    if len(answers) < len(addresses) and not timed_out:
        raise SegmentOrderError(sources, expected_sources, 'missing RT answer')
    statuses: list[StatusWord] = []
    data = head.data
    for index, (segment, address) in enumerate(zip(answers, addresses, strict=False)):
        wants = head.rt_data_words if index == 0 else 0
        content = decode_rt_segment(segment, wants, address)
        statuses.append(content.status)
        if index == 0 and head.rt_data_words:
            data = content.data
    return Transfer(
        head.command,
        data,
        head.tx_command,
        tuple(statuses),
        no_response=len(answers) < len(addresses),
    )


@dataclass(frozen=True)
class BusTiming:
    """Bus timing model (microseconds): word time at 1 Mbit/s, RT response, timeout, gap.

    The standard allows an RT response time of 4-12 us (measured here from the end of the last
    word received to the start of the status word); a BC declares no response after 14 us.
    """

    word_time_us: float = 20.0
    response_time_us: float = 8.0
    no_response_timeout_us: float = 14.0
    intermessage_gap_us: float = 4.0

    def __post_init__(self) -> None:
        if not 4.0 <= self.response_time_us <= 12.0:
            raise EncodeRangeError('response_time_us', self.response_time_us, 4.0, 12.0)
        if self.intermessage_gap_us < 4.0:
            raise EncodeRangeError('intermessage_gap_us', self.intermessage_gap_us, 4.0, 'inf')
        if self.word_time_us <= 0 or self.no_response_timeout_us < self.response_time_us:
            raise EncodeRangeError(
                'word_time_us/no_response_timeout_us',
                (self.word_time_us, self.no_response_timeout_us),
                'word > 0',
                'timeout >= response time',
            )


def transfer_time_us(
    command: CommandWord,
    tx_command: CommandWord | None = None,
    responded: bool = True,
    timing: BusTiming | None = None,
) -> float:
    """Bus time of one transfer, gap excluded.

    Formula: (words on the bus) * word_time + (RT responses) * response_time; e.g. BC->RT with 4
    data words = (1 + 4 + 1) * 20 + 8 = 128 us; RT->RT with n words = (2 + 1 + n + 1) * 20 + 2 * 8.
    With `responded` False the first expected RT never answers: the BC's words plus the
    no-response timeout, e.g. BC->RT with 4 words = 5 * 20 + 14 = 114 us.
    """
    timing = timing or BusTiming()
    if tx_command is not None:
        _check_rt_to_rt(command, tx_command)
    n = command.data_word_count
    from_rt = _data_from_rt(command, tx_command)
    bc_words = (2 if tx_command is not None else 1) + (0 if from_rt else n)
    statuses = len(expected_statuses(command, tx_command))
    if not responded and statuses:
        return bc_words * timing.word_time_us + timing.no_response_timeout_us
    rt_words = statuses + (n if from_rt else 0)
    return (bc_words + rt_words) * timing.word_time_us + statuses * timing.response_time_us


@dataclass(frozen=True)
class FrameLoad:
    """Busy time of a frame's transfers (gaps included) and its share of the frame period."""

    busy_us: float
    frame_period_us: float
    utilization: float

    @property
    def fits(self) -> bool:
        """True when the transfers fit in the frame period."""
        return self.busy_us <= self.frame_period_us


def frame_load(
    transfer_times_us: Sequence[float], frame_period_s: float, timing: BusTiming | None = None
) -> FrameLoad:
    """Sum transfer times plus one inter-message gap each into a frame's busy time."""
    timing = timing or BusTiming()
    if not frame_period_s > 0:
        raise EncodeRangeError('frame_period_s', frame_period_s, '>0', 'inf')
    busy_us = sum(t + timing.intermessage_gap_us for t in transfer_times_us)
    period_us = frame_period_s * 1e6
    return FrameLoad(busy_us, period_us, busy_us / period_us)
