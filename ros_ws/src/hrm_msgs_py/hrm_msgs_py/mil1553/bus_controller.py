"""MIL-STD-1553B bus controller of a dual-redundant bus: one engine, two dispatch policies.

Answers travel over DDS, so "no response" is decided by a deadline in simulated time:
`response_timeout_s` after the command, or, with `response_timeout_s=None` (lockstep simulated
time, where every answer sent is delivered before time moves on), the 1553B timing model's: the
transfer's start + its command words + the 14 us no-response timeout. In free-running mode a high
real-time factor can make the simulated timeout shorter than the DDS round trip, so the deadline
can also require `response_timeout_wall_s` of wall (monotonic) time (0 disables the guard); a
host too slow for the frame then shows as frame overruns, not as a dead bus. A no-response, an
undecodable answer (parity, sync, word count, address) or a status word with message error is
retried once on the other bus (busy too with `retry_busy`); a retry that fails too is reported
with its result. Answers that match no transfer are counted and ignored.

`Dispatch` says when commands go out:

- `WHOLE_FRAME` (the central controller's joint bus, 15 transfers in a 50 ms frame): waiting
  for each DDS answer before the next command would make a frame take 15 DDS latencies, so every
  command of the frame goes out at the frame start (each on its RT's preferred bus, in schedule
  order), and each answer is matched to the oldest open transfer of its RT on its bus (an RT
  answers in order); an answer of no open transfer is a late answer. With the timing model the
  wave's transfers follow each other on each bus (words, response time, inter-message gaps). An
  answer whose status word is unreadable cannot name its RT: it is matched, at the deadline, to
  a transfer of its bus still without an answer (on a real bus it answers the one transfer in
  progress). At the next frame start every transfer still open is an overrun: counted and
  reported as a no-response without a further retry (a coarse clock can put the retry deadline
  past the frame).
- `ONE_AT_A_TIME` (the ground bus, as a real BC does and as the bus monitor expects: a new BC
  segment closes the open transfer): the next command goes out when the previous transfer is
  done. An answer on a bus with no transfer in flight is unexpected; one whose data word count
  fits the last failed transfer on that bus but not the one in flight is a late answer. A frame
  not done when the next one starts is cut: the transfer in flight (counted a no-response if past
  its deadline) and those not yet sent fail as overruns.

Aperiodic transfers (`send_aperiodic`): a 1553B BC may put event-driven messages into the idle
part of a minor frame instead of waiting for the next one. WHOLE_FRAME sends them at once, behind
what is already on each bus (the timing model's bus-free time); ONE_AT_A_TIME queues them after
the frame's transfers still waiting (in order: a newer command never overtakes an older one),
and sends at once on an idle bus. They are transfers of the current frame like the others:
retried, reported, and overruns when still open at the next frame start.

Preferred bus, per RT (A at start): with `switch_after_failures=None` a retry that succeeds on
the other bus makes that bus the RT's preferred one, so a dead bus costs one deadline once, not
every frame; with n, the other bus becomes preferred after n consecutive failed first attempts
(cut ones included, so a dead bus is left even when the wall guard hides it).

Bus time (`busy_us`) follows the timing model, not the emulation's DDS timing. Pure Python: the
node feeds segments and deadline checks and publishes the sends this returns.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import Enum

from hrm_msgs_py.errors import ConfigError, LinkError, ParityError, SyncError, WordCountMismatch
from hrm_msgs_py.mil1553.timing import BusTiming, transfer_time_us
from hrm_msgs_py.mil1553.transfers import BusSegment, bc_segment, decode_rt_segment
from hrm_msgs_py.mil1553.words import Bus, CommandWord, StatusWord, SyncType, decode_wire_word


class Dispatch(Enum):
    """When the bus controller puts a frame's commands on the bus (see the module docstring)."""

    WHOLE_FRAME = 'whole_frame'
    ONE_AT_A_TIME = 'one_at_a_time'


class TransferResult(Enum):
    """Final result of a planned transfer."""

    OK = 'ok'
    NO_RESPONSE = 'no_response'
    MESSAGE_ERROR = 'message_error'
    BAD_RESPONSE = 'bad_response'
    BUSY = 'busy'
    OVERRUN = 'overrun'


@dataclass(frozen=True)
class PlannedTransfer:
    """One transfer of a frame: what it is for (the caller's label), command word, BC data."""

    kind: str
    command: CommandWord
    data: tuple[int, ...] = ()

    @property
    def rt_address(self) -> int:
        """RT address the command goes to (31 for broadcast)."""
        return self.command.rt_address

    @property
    def rt_data_words(self) -> int:
        """Data words the RT must send back (transmit commands)."""
        return self.command.data_word_count if self.command.transmit else 0


@dataclass(frozen=True)
class Send:
    """A BC segment to put on a bus."""

    bus: Bus
    segment: BusSegment


@dataclass(frozen=True)
class Outcome:
    """What came of one planned transfer: the bus of its last attempt (None: never sent), the
    attempts made, the RT's status and data, or why it failed."""

    transfer: PlannedTransfer
    result: TransferResult
    bus: Bus | None
    attempts: int
    status: StatusWord | None = None
    data: tuple[int, ...] = ()
    error: str = ''

    @property
    def ok(self) -> bool:
        """The transfer completed without error."""
        return self.result is TransferResult.OK

    @property
    def retried(self) -> bool:
        """The transfer was sent again on the other bus."""
        return self.attempts > 1


@dataclass(frozen=True)
class BcStep:
    """What one input produced: segments to send and the transfers it finished."""

    sends: tuple[Send, ...] = ()
    outcomes: tuple[Outcome, ...] = ()


@dataclass
class _Attempt:
    transfer: PlannedTransfer
    bus: Bus
    attempt: int
    sent_s: float
    sent_wall_s: float
    deadline_s: float = 0.0
    first_failure: str = ''


@dataclass
class _StepOut:
    sends: list[Send] = field(default_factory=list)
    outcomes: list[Outcome] = field(default_factory=list)

    def step(self) -> BcStep:
        return BcStep(tuple(self.sends), tuple(self.outcomes))


class BusController:
    """BC of one dual-redundant bus; see the module docstring for its behaviour."""

    def __init__(
        self,
        rt_addresses: Sequence[int],
        dispatch: Dispatch,
        response_timeout_s: float | None = 0.02,
        response_timeout_wall_s: float = 0.0,
        switch_after_failures: int | None = None,
        retry_busy: bool = False,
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
        if not 0.0 <= response_timeout_wall_s <= 1.0:
            raise ConfigError('response_timeout_wall_s', response_timeout_wall_s, 'in [0, 1.0] s')
        if switch_after_failures is not None and (
            isinstance(switch_after_failures, bool)
            or not isinstance(switch_after_failures, int)
            or switch_after_failures < 1
        ):
            raise ConfigError(
                'switch_after_failures', switch_after_failures, 'an int >= 1, or None'
            )
        self.dispatch = Dispatch(dispatch)
        self.response_timeout_s = response_timeout_s
        self.response_timeout_wall_s = response_timeout_wall_s
        self.switch_after_failures = switch_after_failures
        self.retry_busy = retry_busy
        self.timing = timing or BusTiming()
        self.preferred: dict[int, Bus] = dict.fromkeys(rt_addresses, Bus.A)
        self.counts: dict[Bus, Counter[str]] = {bus: Counter() for bus in Bus}
        """Per bus: transfers (attempts started there), no_responses, message_errors,
        bad_responses (of which parity_errors and sync_errors: invalid words in the answer),
        busy, retries (transfers retried there after failing on the other), late_answers,
        unexpected_answers, unmatched_unreadable_answers."""
        self.busy_us: dict[Bus, float] = dict.fromkeys(Bus, 0.0)
        """Bus time used so far per the timing model (transfers plus inter-message gaps)."""
        self.frames = 0
        self.aperiodic_transfers = 0
        self.overruns = 0
        self.bus_switches = 0
        self.last_error = ''
        self._open: list[_Attempt] = []
        self._waiting: list[PlannedTransfer] = []
        """ONE_AT_A_TIME: the frame's transfers not sent yet, in order."""
        self._first_failures: Counter[int] = Counter()
        """Per RT: consecutive failed first attempts on its preferred bus."""
        self._unreadable: dict[Bus, list[BusSegment]] = {bus: [] for bus in Bus}
        """WHOLE_FRAME: answers whose status word names no RT, waiting for a deadline."""
        self._bus_free_s: dict[Bus, float] = dict.fromkeys(Bus, 0.0)
        """WHOLE_FRAME, timing model: when each bus is free for the next transfer [s]."""
        self._last_expected_words: dict[Bus, int] = {}
        """Data words the last failed or cut transfer on each bus expected back."""

    # ---- inputs ------------------------------------------------------------------------------

    def start_frame(
        self, transfers: Sequence[PlannedTransfer], now_s: float, wall_s: float = 0.0
    ) -> BcStep:
        """Begin a frame (an unfinished previous one is closed first, see `end_frame`)."""
        out = _StepOut(outcomes=list(self.end_frame(now_s, wall_s).outcomes))
        self.frames += 1
        if self.dispatch is Dispatch.WHOLE_FRAME:
            for transfer in transfers:
                self._send_first(transfer, now_s, wall_s, out)
        else:
            self._waiting = list(transfers)
            self._send_next(now_s, wall_s, out)
        return out.step()

    def send_aperiodic(
        self, transfers: Sequence[PlannedTransfer], now_s: float, wall_s: float = 0.0
    ) -> BcStep:
        """Transfers that cannot wait for the next frame (see the module docstring)."""
        out = _StepOut()
        self.aperiodic_transfers += len(transfers)
        if self.dispatch is Dispatch.WHOLE_FRAME:
            for transfer in transfers:
                self._send_first(transfer, now_s, wall_s, out)
        else:
            self._waiting.extend(transfers)
            self._send_next(now_s, wall_s, out)
        return out.step()

    def end_frame(self, now_s: float = 0.0, wall_s: float = 0.0) -> BcStep:
        """Close the frame: what is still open or unsent is an overrun (module docstring)."""
        for bus in Bus:
            if self._unreadable[bus]:
                self.counts[bus]['unmatched_unreadable_answers'] += len(self._unreadable[bus])
                self._unreadable[bus].clear()
        if not self.busy:
            return BcStep()
        self.overruns += 1
        out = _StepOut()
        for attempt in self._open:
            self._last_expected_words[attempt.bus] = attempt.transfer.rt_data_words
            if self.dispatch is Dispatch.WHOLE_FRAME:
                self.counts[attempt.bus]['no_responses'] += 1
                self._account(attempt, responded=False)
                self._report(
                    attempt,
                    TransferResult.NO_RESPONSE,
                    out,
                    error='no answer by the end of the frame',
                )
                continue
            if self._expired(attempt, now_s, wall_s):
                self.counts[attempt.bus]['no_responses'] += 1
                self._account(attempt, responded=False)
            if attempt.attempt == 1:
                self._first_attempt_failed(attempt.transfer.rt_address)
            self._report(attempt, TransferResult.OVERRUN, out, error='frame overrun')
        out.outcomes += [
            Outcome(t, TransferResult.OVERRUN, None, 0, error='frame overrun')
            for t in self._waiting
        ]
        self._open, self._waiting = [], []
        return out.step()

    def on_rt_segment(
        self, bus: Bus, segment: BusSegment, now_s: float, wall_s: float = 0.0
    ) -> BcStep:
        """An RT answer seen on `bus`: completes or fails the transfer it answers, if any."""
        bus = Bus(bus)
        out = _StepOut()
        if segment.source != 'rt':
            return out.step()
        if self.dispatch is Dispatch.ONE_AT_A_TIME:
            attempt = next((a for a in self._open if a.bus is bus), None)
            if attempt is None:
                self.counts[bus]['unexpected_answers'] += 1
                return out.step()
        else:
            address = self._answer_address(segment)
            if address is None:
                # A status word too damaged to name its RT: on a real bus it answers the one
                # transfer in progress; here a whole wave is in flight, so it is kept and matched
                # at the deadline to a transfer of this bus left without a readable answer.
                self._unreadable[bus].append(segment)
                return out.step()
            attempt = next(
                (a for a in self._open if a.bus is bus and a.transfer.rt_address == address), None
            )
            if attempt is None:
                self.counts[bus]['late_answers'] += 1
                return out.step()
        self._answered(attempt, segment, now_s, wall_s, out)
        return out.step()

    def poll(self, now_s: float, wall_s: float = 0.0) -> BcStep:
        """Deadline check: every open transfer past its deadline is unanswered (or, WHOLE_FRAME,
        takes an unreadable answer of its bus); returns the retries and next sends."""
        out = _StepOut()
        for attempt in [a for a in self._open if self._expired(a, now_s, wall_s)]:
            if self._unreadable[attempt.bus]:
                self._answered(attempt, self._unreadable[attempt.bus].pop(0), now_s, wall_s, out)
                continue
            self._open.remove(attempt)
            self.counts[attempt.bus]['no_responses'] += 1
            self._failed(
                attempt,
                TransferResult.NO_RESPONSE,
                f'no response on bus {attempt.bus.name}',
                now_s,
                wall_s,
                out,
            )
        return out.step()

    # ---- outputs -----------------------------------------------------------------------------

    @property
    def busy(self) -> bool:
        """True while the frame has a transfer in flight or waiting to be sent."""
        return bool(self._open or self._waiting)

    @property
    def frame_done(self) -> bool:
        """True when the current frame's transfers have all completed."""
        return not self.busy

    def deadline_s(self) -> float | None:
        """Simulated time of the earliest open transfer's no-response deadline."""
        return min((a.deadline_s for a in self._open), default=None)

    def failed_answers(self, bus: Bus) -> int:
        """Answers on `bus` that failed their transfer's attempt: message error, undecodable,
        and busy when busy is retried."""
        counts = self.counts[bus]
        busy = counts['busy'] if self.retry_busy else 0
        return counts['message_errors'] + counts['bad_responses'] + busy

    # ---- engine ------------------------------------------------------------------------------

    @staticmethod
    def _answer_address(segment: BusSegment) -> int | None:
        """RT address of an answer's status word, None when the word itself is unreadable."""
        try:
            sync, bits = decode_wire_word(segment.words[0])
        except LinkError:
            return None
        return bits >> 11 if sync is SyncType.COMMAND_STATUS else None

    def _expired(self, attempt: _Attempt, now_s: float, wall_s: float) -> bool:
        return (
            now_s >= attempt.deadline_s - 1e-12
            and wall_s - attempt.sent_wall_s >= self.response_timeout_wall_s
        )

    def _send_first(
        self, transfer: PlannedTransfer, now_s: float, wall_s: float, out: _StepOut
    ) -> None:
        """First attempt of `transfer`; a broadcast (no RT answers) completes at once on A."""
        if transfer.command.is_broadcast:
            attempt = _Attempt(transfer, Bus.A, 1, now_s, wall_s)
            self.counts[Bus.A]['transfers'] += 1
            self._account(attempt, responded=True)
            self._report(attempt, TransferResult.OK, out)
            out.sends.append(Send(Bus.A, bc_segment(transfer.command, transfer.data)))
            return
        bus = self.preferred.get(transfer.rt_address, Bus.A)
        self._send(_Attempt(transfer, bus, 1, now_s, wall_s), out)

    def _send_next(self, now_s: float, wall_s: float, out: _StepOut) -> None:
        """ONE_AT_A_TIME: send the next waiting transfer (past any broadcasts, done at once)."""
        while self._waiting and not self._open:
            self._send_first(self._waiting.pop(0), now_s, wall_s, out)

    def _send(self, attempt: _Attempt, out: _StepOut) -> None:
        transfer = attempt.transfer
        if self.response_timeout_s is not None:
            attempt.deadline_s = attempt.sent_s + self.response_timeout_s
        elif self.dispatch is Dispatch.ONE_AT_A_TIME:  # the bus is free: it starts now
            attempt.deadline_s = attempt.sent_s + self._duration_us(transfer, False) * 1e-6
        else:  # behind the wave's earlier transfers on this bus
            start_s = max(attempt.sent_s, self._bus_free_s[attempt.bus])
            self._bus_free_s[attempt.bus] = (
                start_s
                + (self._duration_us(transfer, True) + self.timing.intermessage_gap_us) * 1e-6
            )
            attempt.deadline_s = start_s + self._duration_us(transfer, False) * 1e-6
        self._open.append(attempt)
        self.counts[attempt.bus]['transfers'] += 1
        out.sends.append(Send(attempt.bus, bc_segment(transfer.command, transfer.data)))

    def _answered(
        self, attempt: _Attempt, segment: BusSegment, now_s: float, wall_s: float, out: _StepOut
    ) -> None:
        """Decode the answer to `attempt` (still open) and complete, retry or fail it."""
        bus, transfer = attempt.bus, attempt.transfer
        try:
            content = decode_rt_segment(segment, transfer.rt_data_words, transfer.rt_address)
        except LinkError as error:
            if (
                self.dispatch is Dispatch.ONE_AT_A_TIME
                and isinstance(error, WordCountMismatch)
                and error.actual == self._last_expected_words.get(bus)
            ):
                self.counts[bus]['late_answers'] += 1
                return
            self._open.remove(attempt)
            self.counts[bus]['bad_responses'] += 1
            if isinstance(error, ParityError):
                self.counts[bus]['parity_errors'] += 1
            elif isinstance(error, SyncError):
                self.counts[bus]['sync_errors'] += 1
            reason = f'bad answer on bus {bus.name}: {type(error).__name__}: {error}'
            self._failed(attempt, TransferResult.BAD_RESPONSE, reason, now_s, wall_s, out)
            return
        self._open.remove(attempt)
        status = content.status
        if status.message_error:
            self.counts[bus]['message_errors'] += 1
            reason = f'status message error on bus {bus.name}'
            self._failed(attempt, TransferResult.MESSAGE_ERROR, reason, now_s, wall_s, out, status)
            return
        result = TransferResult.OK
        if status.busy:
            self.counts[bus]['busy'] += 1
            if self.retry_busy:
                reason = f'status busy on bus {bus.name}'
                self._failed(attempt, TransferResult.BUSY, reason, now_s, wall_s, out, status)
                return
            result = TransferResult.BUSY
        if attempt.attempt == 1:
            self._first_failures[transfer.rt_address] = 0
        elif self.switch_after_failures is None:
            self._prefer(transfer.rt_address, bus)
        self._account(attempt, responded=True)
        self._report(attempt, result, out, status, content.data)
        self._send_next(now_s, wall_s, out)

    def _failed(
        self,
        attempt: _Attempt,
        result: TransferResult,
        reason: str,
        now_s: float,
        wall_s: float,
        out: _StepOut,
        status: StatusWord | None = None,
    ) -> None:
        """A failed attempt (already closed): retried on the other bus once, then reported."""
        self.last_error = reason
        self._account(attempt, responded=result is not TransferResult.NO_RESPONSE)
        self._last_expected_words[attempt.bus] = attempt.transfer.rt_data_words
        if attempt.attempt == 1:
            self._first_attempt_failed(attempt.transfer.rt_address)
            retry_bus = attempt.bus.other
            self.counts[retry_bus]['retries'] += 1
            retry = _Attempt(attempt.transfer, retry_bus, 2, now_s, wall_s, first_failure=reason)
            self._send(retry, out)
            return
        self._report(attempt, result, out, status, error=f'{attempt.first_failure}; {reason}')
        self._send_next(now_s, wall_s, out)

    def _first_attempt_failed(self, rt_address: int) -> None:
        if self.switch_after_failures is None:
            return
        self._first_failures[rt_address] += 1
        if self._first_failures[rt_address] >= self.switch_after_failures:
            self._prefer(rt_address, self.preferred.get(rt_address, Bus.A).other)
            self._first_failures[rt_address] = 0

    def _prefer(self, rt_address: int, bus: Bus) -> None:
        if self.preferred.get(rt_address, Bus.A) is not bus:
            self.bus_switches += 1
        self.preferred[rt_address] = bus

    def _duration_us(self, transfer: PlannedTransfer, responded: bool) -> float:
        return transfer_time_us(transfer.command, responded=responded, timing=self.timing)

    def _account(self, attempt: _Attempt, responded: bool) -> None:
        self.busy_us[attempt.bus] += (
            self._duration_us(attempt.transfer, responded) + self.timing.intermessage_gap_us
        )

    def _report(
        self,
        attempt: _Attempt,
        result: TransferResult,
        out: _StepOut,
        status: StatusWord | None = None,
        data: tuple[int, ...] = (),
        error: str = '',
    ) -> None:
        out.outcomes.append(
            Outcome(attempt.transfer, result, attempt.bus, attempt.attempt, status, data, error)
        )
