"""Joint-bus frame schedule of the central controller and its load from the 1553B timing model.

Minor frame (default 50 ms, the 20 Hz control step), in bus order:

    frame 0 of each major frame only: broadcast SYNCHRONIZE WITH DATA WORD (major frame count)
    for each joint 1..7: JOINT COMMAND (SA 1 receive, 5 words), TELEMETRY POLL (SA 2 transmit,
                         6 words)
    frame j = 1..7 of each major frame: TRANSMIT BIT WORD mode code to joint j's RT (health)

Aperiodic, when a ground command takes the rig from a hold into RUN: JOINT COMMAND to each
joint, in the idle part of the frame (`aperiodic_commands`).

A major frame (default 1 s) is `major_frame_s / minor_frame_s` minor frames; the health mode
codes are spread over its first frames, one RT per frame, so every RT is checked once per major
frame without loading any one minor frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.mil1553 import (
    BROADCAST_ADDRESS,
    BusTiming,
    CommandWord,
    FrameLoad,
    ModeCode,
    PlannedTransfer,
    frame_load,
    transfer_time_us,
)
from hrm_msgs_py.protocol.joint_bus import joint_command_word, joint_telemetry_word
from hrm_msgs_py.topics import JOINT_COUNT, JOINT_RT_ADDRESS


class TransferKind(StrEnum):
    """What a scheduled transfer is for (its `PlannedTransfer.kind`)."""

    SYNC = 'sync'
    JOINT_COMMAND = 'joint_command'
    TELEMETRY_POLL = 'telemetry_poll'
    HEALTH_BIT = 'health_bit'


@dataclass(frozen=True)
class ScheduleConfig:
    """Frame periods [s] of the joint bus and the joints on it."""

    minor_frame_s: float = 0.05
    major_frame_s: float = 1.0
    joints: tuple[int, ...] = tuple(range(1, JOINT_COUNT + 1))

    def __post_init__(self) -> None:
        if not (math.isfinite(self.minor_frame_s) and 0.001 <= self.minor_frame_s <= 1.0):
            raise ConfigError('minor_frame_s', self.minor_frame_s, 'in [0.001, 1.0] s')
        ratio = self.major_frame_s / self.minor_frame_s
        if (
            not math.isfinite(ratio)
            or abs(ratio - round(ratio)) > 1e-9
            or round(ratio) < len(self.joints) + 1
        ):
            raise ConfigError(
                'major_frame_s',
                self.major_frame_s,
                f'a whole multiple (>= {len(self.joints) + 1}) of minor_frame_s',
            )
        if not self.joints or any(j not in JOINT_RT_ADDRESS for j in self.joints):
            raise ConfigError('joints', self.joints, f'joints among {sorted(JOINT_RT_ADDRESS)}')

    @property
    def frames_per_major(self) -> int:
        """Minor frames in one major frame."""
        return round(self.major_frame_s / self.minor_frame_s)


SYNC_COMMAND = CommandWord.mode(BROADCAST_ADDRESS, ModeCode.SYNCHRONIZE_WITH_DATA_WORD)
_JOINT_OF_RT = {rt: joint for joint, rt in JOINT_RT_ADDRESS.items()}


def transfer_joint(transfer: PlannedTransfer) -> int | None:
    """The joint a scheduled transfer is for (None for the broadcast sync)."""
    return _JOINT_OF_RT.get(transfer.rt_address)


def minor_frame(config: ScheduleConfig, frame_index: int) -> tuple[PlannedTransfer, ...]:
    """The transfers of minor frame `frame_index` (counted from 0 at start-up), in bus order;
    their data words (the sync word's major frame count, the joint commands) are the central
    controller's to fill in."""
    slot = frame_index % config.frames_per_major
    transfers: list[PlannedTransfer] = []
    if slot == 0:
        transfers.append(PlannedTransfer(TransferKind.SYNC, SYNC_COMMAND))
    for joint in config.joints:
        rt = JOINT_RT_ADDRESS[joint]
        transfers.append(PlannedTransfer(TransferKind.JOINT_COMMAND, joint_command_word(rt)))
        transfers.append(PlannedTransfer(TransferKind.TELEMETRY_POLL, joint_telemetry_word(rt)))
    if 1 <= slot <= len(config.joints):
        joint = config.joints[slot - 1]
        transfers.append(
            PlannedTransfer(
                TransferKind.HEALTH_BIT,
                CommandWord.mode(JOINT_RT_ADDRESS[joint], ModeCode.TRANSMIT_BIT_WORD),
            )
        )
    return tuple(transfers)


def aperiodic_commands(config: ScheduleConfig) -> tuple[PlannedTransfer, ...]:
    """The aperiodic transfers that start a motion at once: a JOINT COMMAND to every joint,
    in bus order (data words the central controller's to fill in)."""
    return tuple(
        PlannedTransfer(TransferKind.JOINT_COMMAND, joint_command_word(JOINT_RT_ADDRESS[joint]))
        for joint in config.joints
    )


@dataclass(frozen=True)
class ScheduleLoad:
    """Load of the busiest minor frame: nominal, and with every transfer failed then retried."""

    nominal: FrameLoad
    worst_case_retries: FrameLoad


def schedule_load(config: ScheduleConfig, timing: BusTiming | None = None) -> ScheduleLoad:
    """Busiest minor frame of a major frame: all answered, and each failed once then retried.

    The retry case is the BC's time budget (one transfer at a time over both buses): every
    transfer first times out on one bus, then succeeds on the other.
    """
    nominal: FrameLoad | None = None
    worst: FrameLoad | None = None
    for index in range(config.frames_per_major):
        transfers = minor_frame(config, index)
        times = [transfer_time_us(t.command, timing=timing) for t in transfers]
        load = frame_load(times, config.minor_frame_s, timing)
        retry_times = times + [
            transfer_time_us(t.command, responded=False, timing=timing)
            for t in transfers
            if t.rt_address != BROADCAST_ADDRESS
        ]
        retry_load = frame_load(retry_times, config.minor_frame_s, timing)
        if nominal is None or load.busy_us > nominal.busy_us:
            nominal = load
        if worst is None or retry_load.busy_us > worst.busy_us:
            worst = retry_load
    return ScheduleLoad(nominal, worst)


def major_frame_utilization(config: ScheduleConfig, timing: BusTiming | None = None) -> float:
    """Average bus utilization over a major frame with every transfer answered."""
    busy_us = 0.0
    for index in range(config.frames_per_major):
        times = [transfer_time_us(t.command, timing=timing) for t in minor_frame(config, index)]
        busy_us += frame_load(times, config.minor_frame_s, timing).busy_us
    return busy_us / (config.major_frame_s * 1e6)
