"""Bus controller engine of the joint bus: a frame's transfers in waves, retry on the other bus.

Answers travel over DDS, whose latency (a fraction of a millisecond to several milliseconds of
wall time, times the real-time factor in simulated time) is far longer than a 1553B transfer;
waiting for each answer before the next command would make a frame's 15 transfers take 15 such
latencies. So the BC puts the whole minor frame's commands on the buses at the frame start
(each on its RT's preferred bus, in schedule order), matches each answer to the oldest open
transfer of that RT on that bus (an RT answers in order), and decides "no response" at a
deadline in simulated time: `response_timeout_s` after the command (default 20 ms, so the first
wave and one retry wave fit in the 50 ms frame). Every transfer still open at the deadline, and
every one answered with the message error bit or an undecodable answer, is retried once on the
other bus; a retry that fails too is reported with its result. An answer whose status word is
unreadable (parity, sync) cannot name its RT: it is matched, at the deadline, to a transfer of
its bus still without an answer (on a real bus it answers the one transfer in progress). Each
RT has a preferred bus (A at start); a retry that succeeds on the other bus makes that bus its
preferred one, so a dead bus costs one deadline once, not every frame. Transfers still open when
the next frame starts (a coarse /clock can put the retry deadline past the frame) are an
overrun: counted and reported as no-responses without a further retry (the new frame sends
fresh commands).

With `response_timeout_s=None` (lockstep simulated time, where every answer sent is delivered
before time moves on) the deadline comes from the 1553B timing model instead: the wave's
transfers follow each other on each bus (words, RT response time, inter-message gaps), and a
transfer is a no-response when its RT has not answered by its start + command words + the
14 us no-response timeout.

Bus utilization uses the 1553B timing model (transfer_time_us: words, response time, the 14 us
no-response timeout), not the emulation's DDS timing. Answers matching no open transfer (late
answers, after their deadline) are counted and ignored.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from enum import Enum

from hrm_joint_sim.bus_schedule import ScheduledTransfer, transfer_duration_us
from hrm_msgs_py.errors import ConfigError, LinkError, ParityError, SyncError
from hrm_msgs_py.mil1553 import (
    Bus,
    BusSegment,
    BusTiming,
    StatusWord,
    SyncType,
    bc_segment,
    decode_rt_segment,
    decode_wire_word,
)


class TransferResult(Enum):
    """Final result of a scheduled transfer."""

    OK = 'ok'
    NO_RESPONSE = 'no_response'
    MESSAGE_ERROR = 'message_error'
    BAD_RESPONSE = 'bad_response'
    BUSY = 'busy'
    SKIPPED = 'skipped'


@dataclass(frozen=True)
class Send:
    """A BC segment to publish on a bus."""

    bus: Bus
    segment: BusSegment


@dataclass(frozen=True)
class Outcome:
    """What came of one scheduled transfer (bus of the last attempt, attempts made)."""

    transfer: ScheduledTransfer
    result: TransferResult
    bus: Bus | None
    attempts: int
    status: StatusWord | None = None
    data: tuple[int, ...] = ()
    error: str = ''


@dataclass
class _Open:
    transfer: ScheduledTransfer
    data: tuple[int, ...]
    bus: Bus
    attempt: int
    sent_s: float
    deadline_s: float = 0.0


def other_bus(bus: Bus) -> Bus:
    """The redundant partner of `bus`."""
    return Bus.B if bus is Bus.A else Bus.A


class BusController:
    """Frame-wave BC with per-RT preferred bus and one retry on the other bus."""

    def __init__(
        self,
        rt_addresses: tuple[int, ...],
        response_timeout_s: float | None = 0.02,
        timing: BusTiming | None = None,
    ) -> None:
        if response_timeout_s is not None and not (
            math.isfinite(response_timeout_s) and 1e-4 <= response_timeout_s <= 1.0
        ):
            raise ConfigError(
                'response_timeout_s',
                response_timeout_s,
                'in [1e-4, 1.0] s, or None (the 1553B timing model)',
            )
        self.response_timeout_s = response_timeout_s
        self.timing = timing or BusTiming()
        self.preferred: dict[int, Bus] = dict.fromkeys(rt_addresses, Bus.A)
        self.counts: dict[Bus, Counter[str]] = {bus: Counter() for bus in Bus}
        """Per bus: transfers, no_responses, message_errors, bad_responses (of which
        parity_errors and sync_errors: invalid words in the answer), busy, retries (transfers
        retried on this bus after failing on the other), late_answers."""
        self.busy_us: dict[Bus, float] = dict.fromkeys(Bus, 0.0)
        """Bus time used so far per the timing model (transfers plus inter-message gaps)."""
        self.frames_started = 0
        self.overruns = 0
        self._open: list[_Open] = []
        self._outcomes: list[Outcome] = []
        self._unreadable: dict[Bus, list[BusSegment]] = {bus: [] for bus in Bus}
        """Answers whose status word names no RT, waiting for a deadline to claim them."""
        self._bus_free_s: dict[Bus, float] = dict.fromkeys(Bus, 0.0)
        """Modeled deadlines: when each bus is free for the next transfer [s]."""

    # ---- inputs ------------------------------------------------------------------------------

    def start_frame(
        self, transfers: list[tuple[ScheduledTransfer, tuple[int, ...]]], now_s: float
    ) -> list[Send]:
        """Begin a minor frame with (transfer, BC data words) items; returns every first send."""
        self.end_frame()
        self.frames_started += 1
        sends = []
        for transfer, data in transfers:
            if transfer.command.is_broadcast:
                bus = Bus.A
                self.counts[bus]['transfers'] += 1
                self._account(bus, transfer, responded=True)
                self._outcomes.append(Outcome(transfer, TransferResult.OK, bus, 1))
                sends.append(Send(bus, bc_segment(transfer.command, data)))
                continue
            bus = self.preferred.get(transfer.rt_address, Bus.A)
            sends.append(self._send(_Open(transfer, tuple(data), bus, 1, now_s)))
        return sends

    def end_frame(self) -> None:
        """Close the frame: transfers still open are an overrun, reported as no-responses."""
        for bus in Bus:
            if self._unreadable[bus]:
                self.counts[bus]['unmatched_unreadable_answers'] += len(self._unreadable[bus])
                self._unreadable[bus].clear()
        if not self._open:
            return
        self.overruns += 1
        for pending in self._open:
            self.counts[pending.bus]['no_responses'] += 1
            self._account(pending.bus, pending.transfer, responded=False)
            self._report(
                pending, TransferResult.NO_RESPONSE, error='no answer by the end of the frame'
            )
        self._open = []

    def on_rt_segment(self, bus: Bus, segment: BusSegment, now_s: float) -> list[Send]:
        """An RT answer seen on `bus`; returns a retry to send when the answer is a failure."""
        bus = Bus(bus)
        if segment.source != 'rt':
            return []
        address = self._answer_address(segment)
        if address is None:
            # A status word too damaged to name its RT: on a real bus it answers the one
            # transfer in progress; here a whole wave is in flight, so it is kept and matched
            # at the deadline to a transfer of this bus left without a readable answer.
            self._unreadable[bus].append(segment)
            return []
        pending = next(
            (p for p in self._open if p.bus is bus and p.transfer.rt_address == address), None
        )
        if pending is None:
            self.counts[bus]['late_answers'] += 1
            return []
        self._open.remove(pending)
        return self._answered(pending, segment, now_s)

    def _answered(self, pending: _Open, segment: BusSegment, now_s: float) -> list[Send]:
        bus = pending.bus
        command = pending.transfer.command
        wanted = command.data_word_count if command.transmit else 0
        try:
            content = decode_rt_segment(segment, wanted, pending.transfer.rt_address)
        except LinkError as error:
            self.counts[bus]['bad_responses'] += 1
            if isinstance(error, ParityError):
                self.counts[bus]['parity_errors'] += 1
            elif isinstance(error, SyncError):
                self.counts[bus]['sync_errors'] += 1
            return self._failed(pending, TransferResult.BAD_RESPONSE, now_s, str(error))
        if content.status.message_error:
            self.counts[bus]['message_errors'] += 1
            return self._failed(
                pending,
                TransferResult.MESSAGE_ERROR,
                now_s,
                'status word message error',
                content.status,
            )
        result = TransferResult.OK
        if content.status.busy:
            self.counts[bus]['busy'] += 1
            result = TransferResult.BUSY
        if pending.attempt > 1:
            self.preferred[pending.transfer.rt_address] = bus
        self._account(bus, pending.transfer, responded=True)
        self._report(pending, result, content.status, content.data)
        return []

    def poll(self, now_s: float) -> list[Send]:
        """Declare every open transfer past its deadline unanswered; returns the retries."""
        expired = [p for p in self._open if now_s >= p.deadline_s - 1e-12]
        sends = []
        for pending in expired:
            self._open.remove(pending)
            if self._unreadable[pending.bus]:
                sends += self._answered(pending, self._unreadable[pending.bus].pop(0), now_s)
                continue
            self.counts[pending.bus]['no_responses'] += 1
            sends += self._failed(pending, TransferResult.NO_RESPONSE, now_s, 'no response')
        return sends

    # ---- outputs -----------------------------------------------------------------------------

    @property
    def awaiting_answer(self) -> bool:
        """True while a transfer waits for its RT's answer (the deadline timer must run)."""
        return bool(self._open)

    @property
    def frame_done(self) -> bool:
        """True when the current frame's transfers have all completed."""
        return not self._open

    def deadline_s(self) -> float | None:
        """Simulated time of the earliest open transfer's no-response deadline."""
        if not self._open:
            return None
        return min(p.deadline_s for p in self._open)

    def take_outcomes(self) -> list[Outcome]:
        """Outcomes completed since the last call, in completion order."""
        outcomes, self._outcomes = self._outcomes, []
        return outcomes

    # ---- engine ------------------------------------------------------------------------------

    @staticmethod
    def _answer_address(segment: BusSegment) -> int | None:
        """RT address of an answer's status word, None when the word itself is unreadable."""
        try:
            sync, bits = decode_wire_word(segment.words[0])
        except LinkError:
            return None
        return bits >> 11 if sync is SyncType.COMMAND_STATUS else None

    def _send(self, pending: _Open) -> Send:
        if self.response_timeout_s is not None:
            pending.deadline_s = pending.sent_s + self.response_timeout_s
        else:
            start_s = max(pending.sent_s, self._bus_free_s[pending.bus])
            duration_us = transfer_duration_us(pending.transfer, True, self.timing)
            self._bus_free_s[pending.bus] = (
                start_s + (duration_us + self.timing.intermessage_gap_us) * 1e-6
            )
            pending.deadline_s = (
                start_s + transfer_duration_us(pending.transfer, False, self.timing) * 1e-6
            )
        self._open.append(pending)
        self.counts[pending.bus]['transfers'] += 1
        return Send(pending.bus, bc_segment(pending.transfer.command, pending.data))

    def _failed(
        self,
        pending: _Open,
        result: TransferResult,
        now_s: float,
        error: str,
        status: StatusWord | None = None,
    ) -> list[Send]:
        self._account(
            pending.bus, pending.transfer, responded=result is not TransferResult.NO_RESPONSE
        )
        if pending.attempt == 1:
            retry_bus = other_bus(pending.bus)
            self.counts[retry_bus]['retries'] += 1
            return [self._send(_Open(pending.transfer, pending.data, retry_bus, 2, now_s))]
        self._report(pending, result, status, (), error)
        return []

    def _account(self, bus: Bus, transfer: ScheduledTransfer, responded: bool) -> None:
        self.busy_us[bus] += (
            transfer_duration_us(transfer, responded, self.timing)
            + self.timing.intermessage_gap_us
        )

    def _report(
        self,
        pending: _Open,
        result: TransferResult,
        status: StatusWord | None = None,
        data: tuple[int, ...] = (),
        error: str = '',
    ) -> None:
        self._outcomes.append(
            Outcome(
                pending.transfer, result, pending.bus, pending.attempt, status, tuple(data), error
            )
        )
