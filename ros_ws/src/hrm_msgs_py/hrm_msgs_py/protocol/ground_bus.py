"""Ground bus messages: ground inspection = BC, central controller = RT
`topics.CENTRAL_CONTROLLER_GROUND_RT_ADDRESS`; SA 1 and 2 receive, SA 3 and 4 transmit.

Bit masks of joints: bit j-1 = joint j (0..127). The isolated mask names the joints the notebook
has given up (locked after a failure): the central controller holds them and no longer faults
the rig for them. In GroundHealth the central controller adds OFFLINE to the fault word of a
joint it declared offline. Counters and sequences are u16 (senders saturate counters with
`saturate_u16`; sequences wrap). The telemetry of all joints does not fit in one 32-word message
with its health data, hence the split over SA 3 and SA 4.
"""

from __future__ import annotations

from hrm_msgs_py.errors import EncodeRangeError
from hrm_msgs_py.mil1553 import CommandWord
from hrm_msgs_py.protocol.buses import BusMessage, bus_messages
from hrm_msgs_py.protocol.fields import (
    U16,
    Angle,
    Enum,
    Flags,
    JointMask,
    Nested,
    Vector,
    Velocity,
    WordMessage,
    wire,
)
from hrm_msgs_py.protocol.states import JointFault, RigCommand, RigState
from hrm_msgs_py.topics import CENTRAL_CONTROLLER_GROUND_RT_ADDRESS, JOINT_COUNT

SA_GROUND_JOINT_COMMANDS = 1
SA_RIG_COMMAND = 2
SA_GROUND_JOINT_STATE = 3
SA_GROUND_HEALTH = 4

_POSITIONS = Vector(Angle, JOINT_COUNT)
_VELOCITIES = Vector(Velocity, JOINT_COUNT)


def saturate_u16(count: int) -> int:
    """Clamp a non-negative counter to the u16 range of a data word."""
    return max(0, min(int(count), 0xFFFF))


class GroundJointCommands(
    BusMessage,
    bus='ground',
    subaddress=SA_GROUND_JOINT_COMMANDS,
    transmit=False,
    name='ground joint commands',
):
    """BC->RT set-points of all 7 joints from the notebook, with the notebook's sequence (u16)
    and the joints it has given up (`isolated_mask`, bit j-1 = joint j)."""

    sequence: int = wire(U16)
    positions_rad: tuple[float, ...] = wire(_POSITIONS)
    velocities_rad_s: tuple[float, ...] = wire(_VELOCITIES)
    isolated_mask: int = wire(JointMask(JOINT_COUNT), default=0)


class RigCommandMessage(
    BusMessage, bus='ground', subaddress=SA_RIG_COMMAND, transmit=False, name='rig command'
):
    """BC->RT rig command (hold / run / e-stop) with a sequence number (u16)."""

    command: RigCommand = wire(Enum(RigCommand))
    sequence: int = wire(U16)


class GroundJointState(
    BusMessage,
    bus='ground',
    subaddress=SA_GROUND_JOINT_STATE,
    transmit=True,
    name='ground joint state',
):
    """RT->BC measured state of all joints, the frame counter and the last applied sequence."""

    frame_counter: int = wire(U16)
    applied_sequence: int = wire(U16)
    positions_rad: tuple[float, ...] = wire(_POSITIONS)
    velocities_rad_s: tuple[float, ...] = wire(_VELOCITIES)


class BusHealth(WordMessage, name='bus health'):
    """Counters of one joint-bus channel as seen by the central controller (u16, saturating)."""

    transfers: int = wire(U16, default=0)
    no_responses: int = wire(U16, default=0)
    message_errors: int = wire(U16, default=0)
    retries: int = wire(U16, default=0)


class GroundHealth(
    BusMessage, bus='ground', subaddress=SA_GROUND_HEALTH, transmit=True, name='ground health'
):
    """RT->BC health: rig state, per-joint faults, joints answering (bit i-1 = joint i), buses."""

    rig_state: RigState = wire(Enum(RigState))
    joint_faults: tuple[JointFault, ...] = wire(Vector(Flags(JointFault), JOINT_COUNT))
    joints_online_mask: int = wire(JointMask(JOINT_COUNT), label='joints-online mask')
    bus_a: BusHealth = wire(Nested(BusHealth))
    bus_b: BusHealth = wire(Nested(BusHealth))


GROUND_JOINT_COMMANDS_WORDS = GroundJointCommands.WORDS
RIG_COMMAND_WORDS = RigCommandMessage.WORDS
GROUND_JOINT_STATE_WORDS = GroundJointState.WORDS
GROUND_HEALTH_WORDS = GroundHealth.WORDS


def ground_command_word(transmit: bool, subaddress: int) -> CommandWord:
    """Command word of a ground-bus message to the central controller (word count from SA)."""
    messages = bus_messages('ground')
    if (transmit, subaddress) not in messages:
        raise EncodeRangeError(
            'ground (transmit, subaddress)', (transmit, subaddress), 'one of', sorted(messages)
        )
    return messages[(transmit, subaddress)].command_word(CENTRAL_CONTROLLER_GROUND_RT_ADDRESS)
