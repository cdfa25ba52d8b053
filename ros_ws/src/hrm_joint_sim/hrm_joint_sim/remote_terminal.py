"""MIL-STD-1553B remote terminal state machine, and the joint controller's application behind it.

`RemoteTerminal.on_bc_segment(bus, segment, now_s)` returns the segment the terminal transmits in
answer (on the same bus) or None. What it does, per the standard:

- Not addressed to it (another RT address, or an RT segment): ignored, nothing changes.
- Command word itself invalid (parity, sync, bits): no response (the RT cannot know it was meant).
- Valid command addressed to it whose data words are invalid (parity, sync, word count): message
  error bit set, status word suppressed (no response); the set bit is returned by a following
  TRANSMIT STATUS WORD mode code.
- Illegal command (subaddress, word count or mode code it does not implement, RT->RT) and a
  receive message whose content the application refuses: status word with message error, no data.
- Data command while busy (for RESET_BUSY_S after RESET REMOTE TERMINAL): status with busy, data
  suppressed, a received message not applied.
- Broadcast (RT 31) mode codes it supports: executed, broadcast received bit set, no response.
- Status flags: subsystem flag while the application reports a fault of its own; terminal
  flag while one of its two transceivers is dead (the terminal's continuous built-in test wraps
  each transmitter back to its receiver, so it knows, and says so on the bus that works); broadcast
  received until the next valid non-broadcast command other than TRANSMIT STATUS WORD / TRANSMIT
  LAST COMMAND (which report the previous status and change nothing); message error likewise.
- Supported mode codes: SYNCHRONIZE (1, also broadcast), TRANSMIT STATUS WORD (2), TRANSMITTER
  SHUTDOWN (4) / OVERRIDE (5) of the other bus, RESET REMOTE TERMINAL (8), SYNCHRONIZE WITH DATA
  WORD (17), TRANSMIT LAST COMMAND (18), TRANSMIT BIT WORD (19; the application's fault word).

Injected link faults (`LinkFaults`): a silent terminal (no response on either bus), one dead
bus (the terminal's transceiver on it: it neither hears nor answers there, and raises the terminal
flag on the other) or both ('ab': silent as a dead terminal, seen by the BC only as silence), and
word errors on one bus (every `word_error_every`-th answer there goes out
with a parity error in its last word, or with the status word's sync inverted into a data sync:
what a noisy stub or a failing encoder puts on the wire; the bus controller must see it as an
invalid answer and retry on the other bus).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import ClassVar, Protocol

from hrm_joint_sim.servo import Servo
from hrm_msgs_py.errors import ConfigError, LinkError
from hrm_msgs_py.mil1553 import (
    BROADCAST_ADDRESS,
    PARITY_BIT,
    SYNC_BITS,
    Bus,
    BusSegment,
    CommandWord,
    ModeCode,
    StatusWord,
    SyncType,
    decode_bc_segment,
    decode_wire_word,
    rt_segment,
)
from hrm_msgs_py.rig_protocol import (
    JOINT_COMMAND_WORDS,
    JOINT_TELEMETRY_WORDS,
    SA_JOINT_COMMAND,
    SA_JOINT_TELEMETRY,
    JointTelemetry,
    decode_joint_command,
    encode_joint_telemetry,
    sample_time_word,
)

RESET_BUSY_S = 0.002
"""Time after RESET REMOTE TERMINAL during which the terminal answers busy."""
SUPPORTED_MODE_CODES: frozenset[int] = frozenset(
    {
        ModeCode.SYNCHRONIZE,
        ModeCode.TRANSMIT_STATUS_WORD,
        ModeCode.TRANSMITTER_SHUTDOWN,
        ModeCode.OVERRIDE_TRANSMITTER_SHUTDOWN,
        ModeCode.RESET_REMOTE_TERMINAL,
        ModeCode.SYNCHRONIZE_WITH_DATA_WORD,
        ModeCode.TRANSMIT_LAST_COMMAND,
        ModeCode.TRANSMIT_BIT_WORD,
    }
)
_STATUS_REPORTING_CODES = frozenset(
    {ModeCode.TRANSMIT_STATUS_WORD, ModeCode.TRANSMIT_LAST_COMMAND}
)


class RtApplication(Protocol):
    """What sits behind a remote terminal: its subaddresses and their data."""

    receive_word_counts: dict[int, int]
    """Receive subaddress -> the only legal word count."""
    transmit_word_counts: dict[int, int]
    """Transmit subaddress -> the only legal word count."""

    def receive(self, subaddress: int, data: tuple[int, ...], now_s: float) -> bool:
        """Take a received message; False refuses its content (answered with message error)."""

    def transmit(self, subaddress: int, now_s: float) -> list[int]:
        """The data words to transmit from `subaddress`."""

    def subsystem_fault(self) -> bool:
        """True while the subsystem behind the terminal has a fault (status subsystem flag)."""

    def bit_word(self) -> int:
        """The 16-bit built-in-test word (TRANSMIT BIT WORD)."""

    def synchronize(self, data: int | None, now_s: float) -> None:
        """SYNCHRONIZE (data None) or SYNCHRONIZE WITH DATA WORD."""

    def reset(self, now_s: float) -> None:
        """RESET REMOTE TERMINAL."""


@dataclass(frozen=True)
class LinkFaults:
    """Injected link faults: silent terminal, '' / 'a' / 'b' / 'ab' dead buses (transceivers),
    word errors in the answers on one bus."""

    no_response: bool = False
    dead_bus: str = ''
    word_error_bus: str = ''  # '' (none), 'a' or 'b'
    word_error_kind: str = 'parity'  # 'parity' or 'sync'
    word_error_every: int = 1  # every n-th answer on that bus is corrupted (1: all)

    def __post_init__(self) -> None:
        if not isinstance(self.no_response, bool):
            raise ConfigError('fault_no_response', self.no_response, 'a bool')
        if self.dead_bus not in ('', 'a', 'b', 'ab'):
            raise ConfigError('fault_dead_bus', self.dead_bus, "'' (none), 'a', 'b' or 'ab'")
        if self.word_error_bus not in ('', 'a', 'b'):
            raise ConfigError('fault_word_error_bus', self.word_error_bus, "'' (none), 'a' or 'b'")
        if self.word_error_kind not in WORD_ERROR_KINDS:
            raise ConfigError(
                'fault_word_error_kind',
                self.word_error_kind,
                ' or '.join(repr(k) for k in WORD_ERROR_KINDS),
            )
        if (
            isinstance(self.word_error_every, bool)
            or not isinstance(self.word_error_every, int)
            or not 1 <= self.word_error_every <= 1000
        ):
            raise ConfigError('fault_word_error_every', self.word_error_every, '1..1000')

    @property
    def injected(self) -> bool:
        """Any link fault is on."""
        return self.no_response or self.dead_bus != '' or self.word_error_bus != ''


WORD_ERROR_KINDS = ('parity', 'sync')


def corrupt_answer(segment: BusSegment, kind: str) -> BusSegment:
    """`segment` with one word error: the last word's parity bit flipped ('parity'), or the
    status word's sync turned into a data sync ('sync'); every other bit unchanged."""
    words = list(segment.words)
    if kind == 'parity':
        words[-1] ^= PARITY_BIT
    else:
        words[0] ^= SYNC_BITS
    return BusSegment(segment.source, tuple(words))


class RemoteTerminal:
    """One RT address on a dual-redundant bus; see the module docstring for its behaviour."""

    def __init__(self, rt_address: int, application: RtApplication) -> None:
        if not 0 <= rt_address <= 30:
            raise ConfigError('rt_address', rt_address, '0..30')
        self.rt_address = rt_address
        self.application = application
        self.faults = LinkFaults()
        self.counts: Counter[str] = Counter()
        """Per bus: '<bus>:commands', ':responses', ':message_errors', ':illegal', ':broadcasts',
        ':busy', ':silenced' (not answered because of an injected fault or shut-down transmitter),
        ':parity_errors_sent' / ':sync_errors_sent' (answers corrupted by an injected word error).
        """
        self._message_error = False
        self._broadcast_received = False
        self._busy_until_s = float('-inf')
        self._last_status = StatusWord(rt_address)
        self._last_command_bits = 0
        self._answers_on_noisy_bus = 0
        self._shut_down: set[Bus] = set()

    def set_faults(self, faults: LinkFaults) -> None:
        """Change the injected link faults."""
        self.faults = faults
        self._answers_on_noisy_bus = 0

    def on_bc_segment(self, bus: Bus, segment: BusSegment, now_s: float) -> BusSegment | None:
        """Handle what the BC put on `bus`; returns this terminal's answer on that bus or None."""
        bus = Bus(bus)
        if segment.source != 'bc' or self.faults.no_response or bus.value in self.faults.dead_bus:
            return None
        try:
            sync, bits = decode_wire_word(segment.words[0])
        except LinkError:
            return None
        if sync is not SyncType.COMMAND_STATUS:
            return None
        address = bits >> 11
        tx_address = self._rt_to_rt_transmitter(segment)
        if address not in (self.rt_address, BROADCAST_ADDRESS) and tx_address != self.rt_address:
            return None
        self.counts[f'{bus.value}:commands'] += 1
        try:
            content = decode_bc_segment(segment)
        except LinkError:
            return self._message_error_received(bus, address)
        command = content.command
        if content.tx_command is not None:
            return self._illegal(
                bus, answer=tx_address == self.rt_address and not command.is_broadcast
            )
        if command.is_broadcast:
            self._broadcast(bus, command, content.data, now_s)
            return None
        if command.is_mode_command:
            answer = self._mode_command(bus, command, content.data, now_s)
        else:
            answer = self._data_command(bus, command, content.data, now_s)
        return self._transmit(bus, answer)

    # ---- helpers -----------------------------------------------------------------------------

    @staticmethod
    def _rt_to_rt_transmitter(segment: BusSegment) -> int | None:
        """RT address of an RT->RT transmit command (second command word), if there is one."""
        if len(segment.words) < 2:
            return None
        try:
            sync, bits = decode_wire_word(segment.words[1])
        except LinkError:
            return None
        return bits >> 11 if sync is SyncType.COMMAND_STATUS else None

    def _status(self, message_error: bool = False, busy: bool = False) -> StatusWord:
        return StatusWord(
            self.rt_address,
            message_error=message_error,
            broadcast_received=self._broadcast_received,
            busy=busy,
            subsystem_flag=self.application.subsystem_fault(),
            terminal_flag=self.faults.dead_bus != '',
        )

    def _transmit(self, bus: Bus, answer: BusSegment | None) -> BusSegment | None:
        if answer is None:
            return None
        if bus in self._shut_down:
            self.counts[f'{bus.value}:silenced'] += 1
            return None
        self.counts[f'{bus.value}:responses'] += 1
        if self.faults.word_error_bus == bus.value:
            self._answers_on_noisy_bus += 1
            if self._answers_on_noisy_bus % self.faults.word_error_every == 0:
                self.counts[f'{bus.value}:{self.faults.word_error_kind}_errors_sent'] += 1
                return corrupt_answer(answer, self.faults.word_error_kind)
        return answer

    def _message_error_received(self, bus: Bus, address: int) -> None:
        """Invalid data words with a valid command: set ME, suppress the status word."""
        self.counts[f'{bus.value}:message_errors'] += 1
        if address != BROADCAST_ADDRESS:
            self._message_error = True
            self._last_status = self._status(message_error=True)
        return None

    def _illegal(self, bus: Bus, answer: bool) -> BusSegment | None:
        """A command this terminal does not implement: status with message error, no data."""
        self.counts[f'{bus.value}:illegal'] += 1
        self._broadcast_received = False
        status = self._status(message_error=True)
        self._last_status = status
        return self._transmit(bus, rt_segment(status)) if answer else None

    def _complete(self, command: CommandWord, status: StatusWord) -> None:
        """Bookkeeping after a valid command to this terminal (not a status-reporting one)."""
        self._last_status = status
        self._last_command_bits = command.to_bits()
        self._message_error = False

    def _broadcast(
        self, bus: Bus, command: CommandWord, data: tuple[int, ...], now_s: float
    ) -> None:
        self.counts[f'{bus.value}:broadcasts'] += 1
        legal = command.is_mode_command and command.mode_code in SUPPORTED_MODE_CODES
        if not legal:
            self.counts[f'{bus.value}:illegal'] += 1
            self._message_error = True
            self._broadcast_received = True
            self._last_status = self._status(message_error=True)
            return
        self._execute_mode(bus, command.mode_code, data, now_s)
        self._broadcast_received = True
        self._message_error = False
        self._last_command_bits = command.to_bits()
        self._last_status = self._status()

    def _execute_mode(self, bus: Bus, code: int, data: tuple[int, ...], now_s: float) -> None:
        other = Bus.B if bus is Bus.A else Bus.A
        if code == ModeCode.SYNCHRONIZE:
            self.application.synchronize(None, now_s)
        elif code == ModeCode.SYNCHRONIZE_WITH_DATA_WORD:
            self.application.synchronize(data[0], now_s)
        elif code == ModeCode.TRANSMITTER_SHUTDOWN:
            self._shut_down.add(other)
        elif code == ModeCode.OVERRIDE_TRANSMITTER_SHUTDOWN:
            self._shut_down.discard(other)
        elif code == ModeCode.RESET_REMOTE_TERMINAL:
            self._shut_down.clear()
            self._busy_until_s = now_s + RESET_BUSY_S
            self.application.reset(now_s)

    def _mode_command(
        self, bus: Bus, command: CommandWord, data: tuple[int, ...], now_s: float
    ) -> BusSegment | None:
        code = command.mode_code
        if code not in SUPPORTED_MODE_CODES:
            return self._illegal(bus, answer=True)
        if code == ModeCode.TRANSMIT_STATUS_WORD:
            return rt_segment(self._last_status)
        if code == ModeCode.TRANSMIT_LAST_COMMAND:
            return rt_segment(self._last_status, (self._last_command_bits,))
        self._broadcast_received = False
        status = self._status()
        reply = (self.application.bit_word(),) if code == ModeCode.TRANSMIT_BIT_WORD else ()
        self._complete(command, status)
        answer = rt_segment(status, reply)
        self._execute_mode(bus, code, data, now_s)
        if code == ModeCode.RESET_REMOTE_TERMINAL:
            self._last_status = self._status()
        return answer

    def _data_command(
        self, bus: Bus, command: CommandWord, data: tuple[int, ...], now_s: float
    ) -> BusSegment | None:
        counts = (
            self.application.transmit_word_counts
            if command.transmit
            else self.application.receive_word_counts
        )
        if counts.get(command.subaddress) != command.word_count:
            return self._illegal(bus, answer=True)
        self._broadcast_received = False
        if now_s < self._busy_until_s:
            self.counts[f'{bus.value}:busy'] += 1
            status = self._status(busy=True)
            self._complete(command, status)
            return rt_segment(status)
        if command.transmit:
            words = self.application.transmit(command.subaddress, now_s)
            status = self._status()
            self._complete(command, status)
            return rt_segment(status, words)
        if not self.application.receive(command.subaddress, data, now_s):
            self.counts[f'{bus.value}:message_errors'] += 1
            status = self._status(message_error=True)
            self._last_status = status
            self._last_command_bits = command.to_bits()
            return rt_segment(status)
        status = self._status()
        self._complete(command, status)
        return rt_segment(status)


class JointRtApplication:
    """Joint controller behind its RT: SA 1 receives the set-point, SA 2 transmits telemetry.

    The telemetry frame counter counts the telemetry messages sent (u16, wrapping), so the bus
    controller can tell fresh telemetry from a repeated one. The BIT word is the fault word.
    """

    receive_word_counts: ClassVar[dict[int, int]] = {SA_JOINT_COMMAND: JOINT_COMMAND_WORDS}
    transmit_word_counts: ClassVar[dict[int, int]] = {SA_JOINT_TELEMETRY: JOINT_TELEMETRY_WORDS}

    def __init__(self, servo: Servo) -> None:
        self.servo = servo
        self.frame_counter = 0
        self.sync_word: int | None = None
        self.sync_count = 0

    def receive(self, subaddress: int, data: tuple[int, ...], now_s: float) -> bool:
        """Decode and apply a joint command; an undecodable one is refused and recorded."""
        try:
            command = decode_joint_command(data)
        except LinkError:
            self.servo.reject_command()
            return False
        self.servo.command(command, now_s)
        return True

    def transmit(self, subaddress: int, now_s: float) -> list[int]:
        """Telemetry words: encoder position, velocity, faults, and the servo's own time of that
        state (0.1 ms ticks; the servo integrates whole 5 ms steps, so it is not the poll time)."""
        self.servo.advance_to(now_s)
        state = self.servo.state()
        self.frame_counter = (self.frame_counter + 1) & 0xFFFF
        return encode_joint_telemetry(
            JointTelemetry(
                state.measured_rad,
                state.velocity_rad_s,
                state.faults,
                sample_time_word(state.time_s),
            )
        )

    def subsystem_fault(self) -> bool:
        """Servo fault (tracking error, encoder)."""
        return self.servo.subsystem_fault()

    def bit_word(self) -> int:
        """The current fault word."""
        return int(self.servo.faults())

    def synchronize(self, data: int | None, now_s: float) -> None:
        """Record the BC's synchronize (with its data word, the major frame count)."""
        self.servo.advance_to(now_s)
        self.sync_count += 1
        if data is not None:
            self.sync_word = data

    def reset(self, now_s: float) -> None:
        """Reset: the servo holds and clears its latched flags."""
        self.servo.reset(now_s)
