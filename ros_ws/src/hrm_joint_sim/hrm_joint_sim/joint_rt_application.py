"""The joint controller's application behind its MIL-STD-1553B remote terminal.

SA 1 receives the joint command (set-point), SA 2 transmits telemetry; the BIT word is the servo's
fault word. The terminal itself (hrm_msgs_py.mil1553.RemoteTerminal) is the same engine the
central controller uses on the ground bus.
"""

from __future__ import annotations

from typing import ClassVar

from hrm_joint_sim.servo import Servo
from hrm_msgs_py.errors import LinkError
from hrm_msgs_py.protocol.joint_bus import (
    JOINT_COMMAND_WORDS,
    JOINT_TELEMETRY_WORDS,
    SA_JOINT_COMMAND,
    SA_JOINT_TELEMETRY,
    JointCommand,
    JointTelemetry,
    sample_time_word,
)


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
            command = JointCommand.from_words(data)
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
        return JointTelemetry(
            state.measured_rad,
            state.velocity_rad_s,
            state.faults,
            sample_time_word(state.time_s),
        ).to_words()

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
