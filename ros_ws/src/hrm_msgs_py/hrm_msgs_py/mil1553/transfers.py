"""MIL-STD-1553B transfers: segments, the message formats, and their checked encode/decode.

A bus segment is what one terminal transmits in one go (bus controller: command word(s) and, for
BC->RT, data words; remote terminal: status word and, when it transmits, data words). A transfer
(one message format of the standard) is the ordered list of segments on the bus, built by
`transfer_segments` and parsed back, with every consistency check, by `parse_transfer`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import Literal

from hrm_msgs_py.errors import (
    AddressMismatch,
    LengthError,
    SegmentOrderError,
    SyncError,
    WordCountMismatch,
    WordFormatError,
)
from hrm_msgs_py.mil1553.words import (
    MAX_DATA_WORDS,
    WORD_MASK,
    CommandWord,
    StatusWord,
    SyncType,
    check_int,
    data_word,
    decode_wire_word,
    mode_code_has_data,
    mode_code_spec,
)

SegmentSource = Literal['bc', 'rt']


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


def check_rt_to_rt(command: CommandWord, tx_command: CommandWord) -> None:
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
            check_int(f'data[{index}]', value, 0, WORD_MASK)
        if self.tx_command is not None:
            check_rt_to_rt(self.command, self.tx_command)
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
        if not data_from_rt(self.command, self.tx_command):
            return {count}
        if not self.statuses:
            return {0}
        return {0, count} if self.statuses[0].suppresses_data else {count}

    @property
    def format(self) -> TransferFormat:
        """The message format (derived from the command words)."""
        return transfer_format(self.command, self.tx_command)


def data_from_rt(command: CommandWord, tx_command: CommandWord | None) -> bool:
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
        check_rt_to_rt(command, tx_command)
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
        return self.command.data_word_count if data_from_rt(self.command, self.tx_command) else 0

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
        check_rt_to_rt(command, tx_command)
        rest = rest[1:]
    _check_broadcast_mode(command)
    for index, (sync, _value) in enumerate(rest, start=len(decoded) - len(rest)):
        if sync is not SyncType.DATA:
            raise SyncError(index, 'data', 'command/status', 'BC segment')
    expected = 0 if data_from_rt(command, tx_command) else command.data_word_count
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
    from_rt = data_from_rt(command, tx_command)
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
