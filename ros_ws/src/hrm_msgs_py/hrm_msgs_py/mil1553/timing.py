"""MIL-STD-1553B timing model: word and response times, the 14 us no-response timeout, loads.

Bus time of a transfer from its words (20 us each at 1 Mbit/s), the RT response time and the
inter-message gap: what the bus controllers account as bus use and, in lockstep, their
no-response deadlines.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from hrm_msgs_py.errors import EncodeRangeError
from hrm_msgs_py.mil1553.transfers import check_rt_to_rt, data_from_rt, expected_statuses
from hrm_msgs_py.mil1553.words import CommandWord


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
        check_rt_to_rt(command, tx_command)
    n = command.data_word_count
    from_rt = data_from_rt(command, tx_command)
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
