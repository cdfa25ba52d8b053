"""What a fault run recorded, checked against the rig's safety rules (no rclpy import).

Read from the bag the ground inspection recorded (the links as they were sent):
- every TRACK set-point the central controller put on the joint bus must come from a joint
  command the notebook sent: its position, extrapolated along its velocity for at most the
  controller's extrapolation time, within two encoder steps; a set-point nobody sent (a corrupted
  or replayed value reaching a joint) is counted as foreign;
- no joint may move faster than its speed limit (finite differences of /joint_states);
- after a fault the arm must come to rest: the first instant from which every joint stays slower
  than a small rest speed.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from hrm_msgs_py.errors import LinkError
from hrm_msgs_py.joint_bus_watch import track_commands
from hrm_msgs_py.mil1553 import BusSegment
from hrm_msgs_py.protocol.udp import JointCommandSet
from hrm_msgs_py.topics import JOINT_COUNT
from hrm_msgs_py.udp_link import decode_datagram

SETPOINT_TOLERANCE_RAD = 2e-6
"""Two quantizations (ground bus, joint bus) of 2**-28 rad and the float sums: far below one
encoder step (2**-20 rad), far above rounding."""


@dataclass(frozen=True)
class SentCommand:
    """One JointCommandSet the notebook sent, at its stamp."""

    stamp_s: float
    positions_rad: tuple[float, ...]
    velocities_rad_s: tuple[float, ...]


@dataclass(frozen=True)
class SetPoint:
    """One TRACK command on the joint bus."""

    stamp_s: float
    joint: int  # 1..7
    position_rad: float


@dataclass(frozen=True)
class SetPointAudit:
    """How many set-points on the joint bus the notebook's commands explain."""

    checked: int
    foreign: int  # set-points no sent command explains
    first_foreign: SetPoint | None


def sent_commands(datagrams: Iterable[tuple[int, bytes]]) -> list[SentCommand]:
    """The JointCommandSets among (stamp_ns, datagram bytes) of the notebook -> inspection link
    (undecodable ones are skipped: they were never a command)."""
    out = []
    for stamp_ns, data in datagrams:
        try:
            payload = decode_datagram(data, verify_tag=False).payload
        except LinkError:
            continue
        if isinstance(payload, JointCommandSet):
            out.append(
                SentCommand(stamp_ns * 1e-9, payload.positions_rad, payload.velocities_rad_s)
            )
    return out


def track_setpoints(frames: Iterable[tuple[int, Sequence[BusSegment]]]) -> list[SetPoint]:
    """The TRACK joint commands among (stamp_ns, segments) of the BC on the joint buses."""
    return [
        SetPoint(stamp_ns * 1e-9, joint, position_rad)
        for stamp_ns, segments in frames
        for joint, position_rad in track_commands(segments)
    ]


def audit_setpoints(
    setpoints: Sequence[SetPoint],
    sent: Sequence[SentCommand],
    max_age_s: float,
    extrapolation_s: float,
) -> SetPointAudit:
    """Check each set-point against the commands sent up to `max_age_s` before it: it must lie
    on one of them, p + v * e for some e in [0, extrapolation_s] (within the tolerance)."""
    stamps = [c.stamp_s for c in sent]
    foreign, first = 0, None
    for point in setpoints:
        hi = bisect.bisect_right(stamps, point.stamp_s + 1e-9)
        lo = bisect.bisect_left(stamps, point.stamp_s - max_age_s)
        if not any(_explains(sent[i], point, extrapolation_s) for i in range(lo, hi)):
            foreign += 1
            first = first or point
    return SetPointAudit(len(setpoints), foreign, first)


def _explains(command: SentCommand, point: SetPoint, extrapolation_s: float) -> bool:
    p = command.positions_rad[point.joint - 1]
    v = command.velocities_rad_s[point.joint - 1]
    low, high = sorted((p, p + v * extrapolation_s))
    return low - SETPOINT_TOLERANCE_RAD <= point.position_rad <= high + SETPOINT_TOLERANCE_RAD


@dataclass(frozen=True)
class MotionSummary:
    """Joint speeds seen in a run's joint states."""

    max_speed_rad_s: float  # largest finite-difference speed of any joint
    fastest_joint: int
    rest_from_s: float | None  # first stamp from which every joint stays below the rest speed


def joint_motion(
    t_s: Sequence[float],
    q_rad: Sequence[Sequence[float]],
    rest_speed_rad_s: float,
    after_s: float = -math.inf,
) -> MotionSummary:
    """Finite-difference speeds of (stamp, 7 positions) samples; rest is looked for after
    `after_s` (a run that never rests has rest_from_s None)."""
    top, fastest = 0.0, 0
    speeds_by_sample: list[float] = []
    for i in range(1, len(t_s)):
        dt = t_s[i] - t_s[i - 1]
        if dt <= 0.0:
            speeds_by_sample.append(math.inf if q_rad[i] != q_rad[i - 1] else 0.0)
            continue
        speeds = [abs(q_rad[i][j] - q_rad[i - 1][j]) / dt for j in range(JOINT_COUNT)]
        peak = max(speeds)
        speeds_by_sample.append(peak)
        if peak > top:
            top, fastest = peak, speeds.index(peak) + 1
    rest = None
    for i in range(len(speeds_by_sample), 0, -1):
        if speeds_by_sample[i - 1] >= rest_speed_rad_s:
            break
        if t_s[i - 1] >= after_s:
            rest = t_s[i - 1]
    return MotionSummary(top, fastest, rest)
