"""1553B bus controller of one dual-redundant bus: runs a frame's transfers one at a time.

The BC sends one transfer (a BC segment on the primary bus), waits for the RT's answer and only
then sends the next one, as a real BC does (and as the bus monitor expects: a new BC segment
closes the open transfer). Answers travel over DDS, so "no response" is decided by a deadline in
simulated time: `response_timeout_s` after the command was sent, checked on every `on_tick`; at
a high real-time factor that can be less than the DDS round trip, so the deadline also needs
`response_timeout_wall_s` of wall (monotonic) time to have passed (0 disables the guard); a host
too slow for the frame then shows as frame overruns, not as a dead bus. An answer whose shape
(data word count) fits the previous transfer on that bus but not the one in flight is a late
answer: counted and ignored. A
no-response, an answer that fails to decode (parity, sync, word count, address) or a status word
with message error or busy is retried once on the other bus. After `switch_after_failures`
consecutive failed first attempts on the primary bus (no success on it in between), the other bus
becomes the primary (a dead bus then costs no timeout per transfer). A frame that has not finished
when the next one starts is cut: its remaining transfers fail as 'frame overrun' (a transfer in
flight past its deadline is first counted as a no-response; a first attempt cut unanswered counts
as a primary-bus failure either way, so a dead bus is left even when the wall guard hides it).

With `response_timeout_s=None` (lockstep simulated time, where an answer sent is always
delivered before time moves on) the deadline is the 1553B timing model's instead: the command's
words plus the 14 us no-response timeout after the transfer started.

Pure Python (no rclpy): the node feeds segments and ticks and publishes what this returns.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from hrm_msgs_py.errors import ConfigError, LinkError, WordCountMismatch
from hrm_msgs_py.mil1553 import (
    Bus,
    BusSegment,
    BusTiming,
    CommandWord,
    StatusWord,
    bc_segment,
    decode_rt_segment,
    transfer_time_us,
)


def other_bus(bus: Bus) -> Bus:
    """The redundant channel of `bus`."""
    return Bus.B if bus is Bus.A else Bus.A


@dataclass(frozen=True)
class PlannedTransfer:
    """One transfer of a frame: a name for the caller, the command word and the BC's data."""

    name: str
    command: CommandWord
    data: tuple[int, ...] = ()

    @property
    def rt_data_words(self) -> int:
        """Data words the RT must send back (transmit commands)."""
        return self.command.data_word_count if self.command.transmit else 0


@dataclass(frozen=True)
class TransferResult:
    """Outcome of a planned transfer: the bus that completed it, status and RT data, or why not."""

    transfer: PlannedTransfer
    ok: bool
    bus: Bus | None
    status: StatusWord | None = None
    data: tuple[int, ...] = ()
    retried: bool = False
    failure: str = ''


@dataclass(frozen=True)
class SendSegment:
    """A BC segment to put on one bus channel."""

    bus: Bus
    segment: BusSegment


@dataclass(frozen=True)
class BcStep:
    """What one input produced: segments to send, finished transfers, whether the frame ended."""

    sends: tuple[SendSegment, ...] = ()
    results: tuple[TransferResult, ...] = ()
    frame_done: bool = False


@dataclass
class ChannelCounters:
    """Counters of one bus channel (attempts started there, failures, retries onto it)."""

    transfers: int = 0
    no_responses: int = 0
    message_errors: int = 0
    retries: int = 0
    unexpected_responses: int = 0
    late_responses: int = 0
    busy_us: float = 0.0
    """Bus time of the attempts on this channel from the timing model (gaps included) [us]."""


@dataclass
class _Attempt:
    index: int
    bus: Bus
    sent_s: float
    sent_wall_s: float
    retry: bool
    deadline_s: float
    first_failure: str = ''


@dataclass
class BusController:
    """BC of one bus (e.g. the ground bus) talking to RTs over channels A and B."""

    response_timeout_s: float | None = 0.02  # None: the 1553B timing model
    switch_after_failures: int = 3
    response_timeout_wall_s: float = 0.0
    primary: Bus = Bus.A
    timing: BusTiming = field(default_factory=BusTiming)

    def __post_init__(self) -> None:
        if self.response_timeout_s is not None and not 1e-4 <= self.response_timeout_s <= 1.0:
            raise ConfigError(
                'response_timeout_s',
                self.response_timeout_s,
                '1e-4 .. 1.0 s, or None (the 1553B timing model)',
            )
        if isinstance(self.switch_after_failures, bool) or not (
            isinstance(self.switch_after_failures, int) and self.switch_after_failures >= 1
        ):
            raise ConfigError('switch_after_failures', self.switch_after_failures, 'int >= 1')
        if not 0.0 <= self.response_timeout_wall_s <= 1.0:
            raise ConfigError(
                'response_timeout_wall_s', self.response_timeout_wall_s, '0 .. 1.0 s'
            )
        self.primary = Bus(self.primary)
        self.counters: dict[Bus, ChannelCounters] = {bus: ChannelCounters() for bus in Bus}
        self.bus_switches = 0
        self.frames = 0
        self.frame_overruns = 0
        self.last_error = ''
        self._frame: tuple[PlannedTransfer, ...] = ()
        self._next_index = 0
        self._attempt: _Attempt | None = None
        self._primary_failures = 0
        self._last_expected_words: dict[Bus, int] = {}
        """Data words the last timed-out or failed transfer on each bus expected back."""

    @property
    def busy(self) -> bool:
        """True while a frame still has a transfer in flight or waiting to be sent."""
        return self._attempt is not None or self._next_index < len(self._frame)

    def start_frame(
        self, transfers: Sequence[PlannedTransfer], now_s: float, wall_s: float = 0.0
    ) -> BcStep:
        """Begin a frame; an unfinished previous frame is cut (its rest fails as overrun)."""
        results: list[TransferResult] = []
        if self.busy:
            self.frame_overruns += 1
            attempt = self._attempt
            if attempt is not None:
                self._last_expected_words[attempt.bus] = self._frame[attempt.index].rt_data_words
            if attempt is not None and self._expired(attempt, now_s, wall_s):
                self.counters[attempt.bus].no_responses += 1
                self._account(attempt, responded=False)
            if attempt is not None and not attempt.retry:
                self._count_primary_failure()
            pending = range(
                self._attempt.index if self._attempt else self._next_index, len(self._frame)
            )
            results = [
                TransferResult(self._frame[i], False, None, failure='frame overrun')
                for i in pending
            ]
            self._attempt = None
        self.frames += 1
        self._frame = tuple(transfers)
        self._next_index = 0
        step = self._send_next(now_s, wall_s)
        return BcStep(step.sends, (*results, *step.results), step.frame_done)

    def _expired(self, attempt: _Attempt, now_s: float, wall_s: float) -> bool:
        return (
            now_s >= attempt.deadline_s - 1e-12
            and wall_s - attempt.sent_wall_s >= self.response_timeout_wall_s
        )

    def deadline_s(self) -> float | None:
        """No-response deadline of the transfer in flight (None: nothing in flight)."""
        return self._attempt.deadline_s if self._attempt is not None else None

    def _deadline(self, transfer: PlannedTransfer, now_s: float) -> float:
        if self.response_timeout_s is not None:
            return now_s + self.response_timeout_s
        return (
            now_s + transfer_time_us(transfer.command, responded=False, timing=self.timing) * 1e-6
        )

    def on_rt_segment(
        self, bus: Bus, segment: BusSegment, now_s: float, wall_s: float = 0.0
    ) -> BcStep:
        """An RT segment seen on `bus`: completes the transfer in flight there or is unexpected."""
        bus = Bus(bus)
        attempt = self._attempt
        if attempt is None or attempt.bus is not bus:
            self.counters[bus].unexpected_responses += 1
            return BcStep()
        transfer = self._frame[attempt.index]
        try:
            content = decode_rt_segment(
                segment, transfer.rt_data_words, transfer.command.rt_address
            )
        except WordCountMismatch as error:
            if error.actual == self._last_expected_words.get(bus):
                self.counters[bus].late_responses += 1
                return BcStep()
            return self._fail_attempt(
                f'bad answer on bus {bus.name}: {type(error).__name__}: {error}',
                now_s,
                wall_s,
                no_response=False,
            )
        except LinkError as error:
            return self._fail_attempt(
                f'bad answer on bus {bus.name}: {type(error).__name__}: {error}',
                now_s,
                wall_s,
                no_response=False,
            )
        status = content.status
        if status.message_error or status.busy:
            flag = 'message error' if status.message_error else 'busy'
            return self._fail_attempt(
                f'status {flag} on bus {bus.name}', now_s, wall_s, no_response=False
            )
        self._account(attempt, responded=True)
        if not attempt.retry:
            self._primary_failures = 0
        result = TransferResult(transfer, True, bus, status, content.data, attempt.retry)
        self._attempt = None
        self._next_index = attempt.index + 1
        step = self._send_next(now_s, wall_s)
        return BcStep(step.sends, (result, *step.results), step.frame_done)

    def on_tick(self, now_s: float, wall_s: float = 0.0) -> BcStep:
        """Deadline check: a transfer unanswered for response_timeout_s is a no-response."""
        attempt = self._attempt
        if attempt is None or not self._expired(attempt, now_s, wall_s):
            return BcStep()
        return self._fail_attempt(
            f'no response on bus {attempt.bus.name}', now_s, wall_s, no_response=True
        )

    def _count_primary_failure(self) -> None:
        self._primary_failures += 1
        if self._primary_failures >= self.switch_after_failures:
            self.primary = other_bus(self.primary)
            self.bus_switches += 1
            self._primary_failures = 0

    def _account(self, attempt: _Attempt, responded: bool) -> None:
        command = self._frame[attempt.index].command
        counters = self.counters[attempt.bus]
        counters.busy_us += (
            transfer_time_us(command, responded=responded, timing=self.timing)
            + self.timing.intermessage_gap_us
        )

    def _fail_attempt(self, reason: str, now_s: float, wall_s: float, no_response: bool) -> BcStep:
        attempt = self._attempt
        counters = self.counters[attempt.bus]
        if no_response:
            counters.no_responses += 1
        else:
            counters.message_errors += 1
        self.last_error = reason
        self._account(attempt, responded=not no_response)
        transfer = self._frame[attempt.index]
        if not attempt.retry:
            self._count_primary_failure()
            retry_bus = other_bus(attempt.bus)
            self._attempt = _Attempt(
                attempt.index,
                retry_bus,
                now_s,
                wall_s,
                True,
                self._deadline(transfer, now_s),
                reason,
            )
            self.counters[retry_bus].transfers += 1
            self.counters[retry_bus].retries += 1
            self._last_expected_words[attempt.bus] = transfer.rt_data_words
            send = SendSegment(retry_bus, bc_segment(transfer.command, transfer.data))
            return BcStep((send,))
        result = TransferResult(
            transfer, False, None, retried=True, failure=f'{attempt.first_failure}; {reason}'
        )
        self._attempt = None
        self._next_index = attempt.index + 1
        self._last_expected_words[attempt.bus] = transfer.rt_data_words
        step = self._send_next(now_s, wall_s)
        return BcStep(step.sends, (result, *step.results), step.frame_done)

    def _send_next(self, now_s: float, wall_s: float) -> BcStep:
        if self._next_index >= len(self._frame):
            return BcStep(frame_done=True)
        transfer = self._frame[self._next_index]
        self._attempt = _Attempt(
            self._next_index, self.primary, now_s, wall_s, False, self._deadline(transfer, now_s)
        )
        self.counters[self.primary].transfers += 1
        return BcStep((SendSegment(self.primary, bc_segment(transfer.command, transfer.data)),))
