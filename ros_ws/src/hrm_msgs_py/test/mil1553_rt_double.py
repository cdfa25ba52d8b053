"""A remote-terminal application double for the 1553B engine tests (no servo, no ROS).

It has a joint's subaddress layout (SA 1 receives 5 words, SA 2 transmits 6) and records what the
terminal hands it; `refuse` makes it refuse received content (answered with message error).
"""

from __future__ import annotations

from typing import ClassVar

from hrm_msgs_py.mil1553 import CommandWord, RemoteTerminal

SA_RECEIVE, RECEIVE_WORDS = 1, 5
SA_TRANSMIT, TRANSMIT_WORDS = 2, 6


def receive_command(rt_address: int) -> CommandWord:
    """The double's receive message (SA 1, 5 words)."""
    return CommandWord.data_transfer(rt_address, False, SA_RECEIVE, RECEIVE_WORDS)


def transmit_command(rt_address: int) -> CommandWord:
    """The double's transmit message (SA 2, 6 words)."""
    return CommandWord.data_transfer(rt_address, True, SA_TRANSMIT, TRANSMIT_WORDS)


class RecordingApplication:
    """Records received messages, synchronizes and resets; transmits 1..6."""

    receive_word_counts: ClassVar[dict[int, int]] = {SA_RECEIVE: RECEIVE_WORDS}
    transmit_word_counts: ClassVar[dict[int, int]] = {SA_TRANSMIT: TRANSMIT_WORDS}

    def __init__(self, refuse: bool = False) -> None:
        self.refuse = refuse
        self.received: list[tuple[int, tuple[int, ...], float]] = []
        self.transmitted = 0
        self.fault = False
        self.fault_word = 0
        self.sync_word: int | None = None
        self.sync_count = 0
        self.resets = 0

    def receive(self, subaddress: int, data: tuple[int, ...], now_s: float) -> bool:
        """Record the message; False when told to refuse it."""
        if self.refuse:
            return False
        self.received.append((subaddress, data, now_s))
        return True

    def transmit(self, subaddress: int, now_s: float) -> list[int]:
        """Words 1..6."""
        self.transmitted += 1
        return list(range(1, TRANSMIT_WORDS + 1))

    def subsystem_fault(self) -> bool:
        """The fault flag set by the test."""
        return self.fault

    def bit_word(self) -> int:
        """The fault word set by the test."""
        return self.fault_word

    def synchronize(self, data: int | None, now_s: float) -> None:
        """Count the synchronize and keep its data word."""
        self.sync_count += 1
        if data is not None:
            self.sync_word = data

    def reset(self, now_s: float) -> None:
        """Count the reset."""
        self.resets += 1


def terminal(rt_address: int, refuse: bool = False) -> RemoteTerminal:
    """A remote terminal at `rt_address` with a recording application."""
    return RemoteTerminal(rt_address, RecordingApplication(refuse))
