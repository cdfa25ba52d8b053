"""Joint bus messages: central controller = BC, joint controller of joint i = RT
`topics.JOINT_RT_ADDRESS[i]`; SA 1 receive (the command), SA 2 transmit (the telemetry).
Angles and velocities use joint_codec (two words each).
"""

from __future__ import annotations

from hrm_msgs_py.mil1553 import CommandWord
from hrm_msgs_py.protocol.buses import BusMessage
from hrm_msgs_py.protocol.fields import U16, Angle, Enum, Flags, Velocity, wire
from hrm_msgs_py.protocol.states import JointFault, JointMode

SA_JOINT_COMMAND = 1
SA_JOINT_TELEMETRY = 2


class JointCommand(
    BusMessage, bus='joint', subaddress=SA_JOINT_COMMAND, transmit=False, name='joint command'
):
    """BC->RT joint set-point: mode, position [rad] and feed-forward velocity [rad/s]."""

    mode: JointMode = wire(Enum(JointMode))
    position_rad: float = wire(Angle)
    velocity_rad_s: float = wire(Velocity)


class JointTelemetry(
    BusMessage, bus='joint', subaddress=SA_JOINT_TELEMETRY, transmit=True, name='joint telemetry'
):
    """RT->BC joint telemetry: measured position [rad], velocity [rad/s], faults, and the
    simulated time of the sample in ticks of SAMPLE_TIME_TICK_S modulo 2**16 (the joint's own
    clock, so the bus controller can stamp joint states with when they were measured, not when
    they arrived; 0.1 ms keeps a 50 ms finite-difference speed within 0.2 %)."""

    position_rad: float = wire(Angle)
    velocity_rad_s: float = wire(Velocity)
    faults: JointFault = wire(Flags(JointFault), default=JointFault.NONE)
    sample_time_ticks: int = wire(U16, default=0)


JOINT_COMMAND_WORDS = JointCommand.WORDS
JOINT_TELEMETRY_WORDS = JointTelemetry.WORDS

SAMPLE_TIME_TICK_S = 1e-4


def sample_time_word(time_s: float) -> int:
    """A simulated time as the 16-bit tick count of the telemetry (modulo 2**16)."""
    return round(time_s / SAMPLE_TIME_TICK_S) & 0xFFFF


def unwrap_sample_time_s(sample_time_ticks: int, near_s: float) -> float:
    """The time [s] whose tick count is `sample_time_ticks`, nearest to `near_s` (valid while
    the two clocks are within 3.2 s of each other: the count wraps every 6.55 s)."""
    near_ticks = round(near_s / SAMPLE_TIME_TICK_S)
    difference = ((near_ticks - sample_time_ticks + 0x8000) & 0xFFFF) - 0x8000
    return (near_ticks - difference) * SAMPLE_TIME_TICK_S


def joint_command_word(rt_address: int) -> CommandWord:
    """Command word of a joint command to one joint controller."""
    return JointCommand.command_word(rt_address)


def joint_telemetry_word(rt_address: int) -> CommandWord:
    """Command word polling one joint controller's telemetry."""
    return JointTelemetry.command_word(rt_address)
