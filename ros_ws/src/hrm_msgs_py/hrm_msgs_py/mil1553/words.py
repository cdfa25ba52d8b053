"""MIL-STD-1553B words: command, status and data words, odd parity and the sync waveform.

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
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum, StrEnum

from hrm_msgs_py.errors import EncodeRangeError, ParityError, WordFormatError

BROADCAST_ADDRESS = 31
MAX_RT_ADDRESS = 30
MODE_SUBADDRESSES = (0, 31)
MAX_DATA_WORDS = 32
WORD_MASK = 0xFFFF
_PARITY_BIT = 1 << 16
_SYNC_FIRST_HALF = 1 << 17
_SYNC_SECOND_HALF = 1 << 18
PARITY_BIT = _PARITY_BIT
"""The parity bit of a wire word (flipping it makes a parity error)."""
SYNC_BITS = _SYNC_FIRST_HALF | _SYNC_SECOND_HALF
"""Both sync halves (flipping them turns a command/status sync into a data sync and back)."""
_VALID_BITS = (1 << 19) - 1


class SyncType(IntEnum):
    """The two sync waveforms: data words vs command and status words."""

    DATA = 0
    COMMAND_STATUS = 1


class Bus(StrEnum):
    """The dual-redundant buses; every bus has one topic per channel (see topics.py)."""

    A = 'a'
    B = 'b'

    @property
    def other(self) -> Bus:
        """The redundant partner of this bus."""
        return Bus.B if self is Bus.A else Bus.A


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


def check_int(name: str, value: object, minimum: int, maximum: int) -> int:
    """`value` when it is an int (not a bool) in [minimum, maximum]; else EncodeRangeError."""
    if isinstance(value, bool) or not isinstance(value, int) or not minimum <= value <= maximum:
        raise EncodeRangeError(name, value, minimum, maximum)
    return value


def odd_parity_bit(value16: int) -> int:
    """The parity bit that makes the count of ones over the 16 bits plus parity odd."""
    return 0 if (value16 & WORD_MASK).bit_count() % 2 else 1


def encode_wire_word(sync: SyncType, value16: int) -> int:
    """Wire word for 16 data bits with the given sync (layout in the module docstring)."""
    check_int('value16', value16, 0, WORD_MASK)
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
    value16 = raw & WORD_MASK
    parity = (raw >> 16) & 1
    expected = odd_parity_bit(value16)
    if parity != expected:
        raise ParityError(raw, parity, expected)
    return (SyncType.COMMAND_STATUS if first else SyncType.DATA), value16


def _check_data_bits(value16: object) -> None:
    """Bits taken off the link that are not 16 data bits are a bad word (a LinkError, as
    decode_wire_word's), not a usage error: a decoder raises only the link's errors."""
    if isinstance(value16, bool) or not isinstance(value16, int) or not 0 <= value16 <= WORD_MASK:
        raise WordFormatError(value16, 'data bits are an int in 0..0xFFFF')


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
        check_int('rt_address', self.rt_address, 0, BROADCAST_ADDRESS)
        if not isinstance(self.transmit, bool):
            raise EncodeRangeError('transmit', self.transmit, False, True)
        check_int('subaddress', self.subaddress, 0, 31)
        if self.subaddress in MODE_SUBADDRESSES:
            if self.word_count is not None:
                raise EncodeRangeError('word_count (mode command)', self.word_count, None, None)
            check_int('mode_code', self.mode_code, 0, 31)
            spec = mode_code_spec(self.mode_code)
            if spec is not None and spec.transmit != self.transmit:
                raise WordFormatError(
                    self.to_bits(), f'mode code {self.mode_code} requires T/R={int(spec.transmit)}'
                )
        else:
            if self.mode_code is not None:
                raise EncodeRangeError('mode_code (data transfer)', self.mode_code, None, None)
            check_int('word_count', self.word_count, 1, MAX_DATA_WORDS)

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
        _check_data_bits(value16)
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
        check_int('rt_address', self.rt_address, 0, MAX_RT_ADDRESS)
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
        _check_data_bits(value16)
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
