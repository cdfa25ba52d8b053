"""Bus monitor core: pairs the segments seen on one 1553B channel into transfers, describes them.

A BC segment opens a transfer; the RT segments it expects close it. Several transfers may be open
at once (the central controller puts a whole minor frame's commands on the bus back to back): an RT
segment closes the oldest open transfer waiting for a status from that RT address. A transfer ends
as "no response" when `poll` finds it open longer than the response timeout. A segment that fails
to decode gives an error event and changes nothing else (open transfers stay open, no counter but
the error count moves).
"""

from __future__ import annotations

import dataclasses
import enum
from collections import Counter
from dataclasses import dataclass

from hrm_msgs_py.errors import EncodeRangeError, LinkError, SegmentOrderError
from hrm_msgs_py.mil1553 import (
    BcSegmentContent,
    Bus,
    BusSegment,
    Transfer,
    decode_bc_segment,
    decode_rt_segment,
    parse_transfer,
)
from hrm_msgs_py.protocol.buses import decode_bus_message


@dataclass(frozen=True)
class MonitorEvent:
    """One monitor output: a transfer (possibly no-response) or an error, with its line."""

    channel: str
    time_s: float
    line: str
    transfer: Transfer | None = None
    decoded: object | None = None
    error: LinkError | None = None


def format_value(value: object) -> str:
    """Readable text of a decoded field (floats to 6 decimals, enums and flags by name)."""
    if isinstance(value, enum.Enum):
        return value.name if value.name is not None else str(int(value))
    if isinstance(value, float):
        return f'{value:.6f}'
    if isinstance(value, tuple):
        return '[' + ' '.join(format_value(item) for item in value) + ']'
    if dataclasses.is_dataclass(value):
        return format_message(value)
    return str(value)


def format_message(message: object) -> str:
    """'Name field=value ...' of a protocol message dataclass."""
    fields = ' '.join(
        f'{f.name}={format_value(getattr(message, f.name))}' for f in dataclasses.fields(message)
    )
    return f'{type(message).__name__}({fields})'


@dataclass
class _OpenTransfer:
    head: BcSegmentContent
    segments: list[BusSegment]
    start_time_s: float


class BusMonitor:
    """Monitor of one bus channel ('joint' or 'ground' kind, channel A or B)."""

    def __init__(self, bus_kind: str, bus: Bus, response_timeout_s: float) -> None:
        if bus_kind not in ('joint', 'ground'):
            raise EncodeRangeError('bus_kind', bus_kind, 'joint', 'ground')
        if not response_timeout_s > 0:
            raise EncodeRangeError('response_timeout_s', response_timeout_s, '>0', 'inf')
        self.bus_kind = bus_kind
        self.bus = Bus(bus)
        self.channel = f'{bus_kind} {self.bus.name}'
        self.response_timeout_s = response_timeout_s
        self.counts: Counter[str] = Counter()
        """transfers, no_responses, errors, error:<class>, flag:<status flag> counts."""
        self._open: list[_OpenTransfer] = []  # oldest first

    def on_segment(self, segment: BusSegment, time_s: float) -> list[MonitorEvent]:
        """Feed one segment seen on the bus at `time_s`; returns the events it completes."""
        if segment.source == 'bc':
            try:
                head = decode_bc_segment(segment)
            except LinkError as error:
                return [self.report_error(error, time_s, 'BC segment')]
            opened = _OpenTransfer(head, [segment], time_s)
            if not head.expected_status_addresses:
                return [self._finish(opened, time_s)]
            self._open.append(opened)
            return []
        try:
            address = decode_rt_segment(segment).status.rt_address
        except LinkError as error:
            return [self.report_error(error, time_s, 'RT segment')]
        waiting = [
            pending
            for pending in self._open
            if pending.head.expected_status_addresses[len(pending.segments) - 1] == address
        ]
        if not waiting:
            reason = f'RT segment from RT{address} without an open command to it'
            error = SegmentOrderError(('rt',), ('bc', 'rt'), reason)
            return [self.report_error(error, time_s, 'RT segment')]
        pending = waiting[0]
        answered = len(pending.segments) - 1
        addresses = pending.head.expected_status_addresses
        try:
            decode_rt_segment(
                segment, pending.head.rt_data_words if answered == 0 else 0, addresses[answered]
            )
        except LinkError as error:
            return [self.report_error(error, time_s, 'RT segment')]
        pending.segments.append(segment)
        if len(pending.segments) - 1 == len(addresses):
            self._open.remove(pending)
            return [self._finish(pending, time_s)]
        return []

    def poll(self, time_s: float) -> list[MonitorEvent]:
        """Close as no-response every open transfer that has waited the response timeout."""
        expired = [p for p in self._open if time_s - p.start_time_s >= self.response_timeout_s]
        for pending in expired:
            self._open.remove(pending)
        return [self._finish(pending, time_s, timed_out=True) for pending in expired]

    def _finish(
        self, pending: _OpenTransfer, time_s: float, timed_out: bool = False
    ) -> MonitorEvent:
        try:
            transfer = parse_transfer(pending.segments, timed_out=timed_out)
        except LinkError as error:
            return self.report_error(error, time_s, 'transfer')
        self.counts['transfers'] += 1
        parts = [
            f'[{self.channel}] t={pending.start_time_s:.6f}',
            transfer.format.value,
            transfer.command.describe(),
        ]
        if transfer.tx_command is not None:
            parts.append(transfer.tx_command.describe())
        for status in transfer.statuses:
            parts.append(f'| status {status.describe()}')
            for field in dataclasses.fields(status):
                if field.name != 'rt_address' and getattr(status, field.name):
                    self.counts[f'flag:{field.name}'] += 1
        decoded = None
        if transfer.no_response:
            self.counts['no_responses'] += 1
            parts.append('| NO RESPONSE')
        elif transfer.data:
            try:
                decoded = decode_bus_message(self.bus_kind, transfer.command, transfer.data)
            except LinkError as error:
                self._count_error(error)
                parts.append(f'| DATA ERROR {type(error).__name__}: {error}')
            else:
                parts.append(
                    '| '
                    + (
                        format_message(decoded)
                        if decoded is not None
                        else 'data=[' + ' '.join(f'0x{w:04X}' for w in transfer.data) + ']'
                    )
                )
        return MonitorEvent(self.channel, pending.start_time_s, ' '.join(parts), transfer, decoded)

    def _count_error(self, error: LinkError) -> None:
        self.counts['errors'] += 1
        self.counts[f'error:{type(error).__name__}'] += 1

    def report_error(self, error: LinkError, time_s: float, what: str) -> MonitorEvent:
        """Count an error found in `what` (also by the caller, e.g. a bad carrier message)."""
        self._count_error(error)
        line = f'[{self.channel}] t={time_s:.6f} ERROR in {what}: {type(error).__name__}: {error}'
        return MonitorEvent(self.channel, time_s, line, error=error)
