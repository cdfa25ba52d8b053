"""States and fault bits shared by the links: the 1553B buses and the UDP payloads carry them."""

from __future__ import annotations

from enum import IntEnum, IntFlag


class JointMode(IntEnum):
    """Joint controller mode: hold the current position or track the commanded set-point."""

    HOLD = 0
    TRACK = 1


class JointFault(IntFlag):
    """Fault bits a joint controller reports in its telemetry (0 = healthy); OFFLINE is added by
    the central controller."""

    NONE = 0
    POSITION_LIMIT = 0x0001
    """At a hard joint limit; commands beyond it are clipped."""
    SPEED_LIMIT = 0x0002
    """The commanded motion was clipped to the speed or acceleration limit."""
    TRACKING_ERROR = 0x0004
    """Measured position far from the command (stuck or drifting joint)."""
    ENCODER = 0x0008
    """Encoder reading invalid."""
    WATCHDOG_HOLD = 0x0010
    """No valid command within the watchdog period: holding position."""
    COMMAND_REJECTED = 0x0020
    """The last command was refused (out of range)."""
    OFFLINE = 0x0040
    """Set by the central controller in GroundHealth (never by a joint): the joint was declared
    offline (silent on both buses for `offline_after_frames` frames)."""


class RigCommand(IntEnum):
    """Rig command from ground inspection to the central controller."""

    HOLD = 0
    RUN = 1
    ESTOP = 2


class RigState(IntEnum):
    """State of the central controller reported on the ground bus and over UDP."""

    HOLD = 0
    RUN = 1
    WATCHDOG_HOLD = 2
    ESTOP = 3
    FAULT = 4


class TaskState(IntEnum):
    """State of the notebook's task, reported to the console in STATUS."""

    IDLE = 0
    LOADING = 1
    READY = 2
    RUNNING = 3
    PAUSED = 4
    SUCCEEDED = 5
    FAILED = 6
    STOPPED = 7
    ESTOPPED = 8


FINAL_STATES = frozenset(
    {TaskState.SUCCEEDED, TaskState.FAILED, TaskState.STOPPED, TaskState.ESTOPPED}
)
"""The states a task ends in: the notebook holds the arm there, the console's run stops."""
