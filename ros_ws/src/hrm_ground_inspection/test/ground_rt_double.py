"""Test double of the central controller's ground-bus RT 10 (the real one is hrm_joint_sim's).

It answers BC segments per the rig protocol from plain state: the last GroundJointCommands and
RigCommandMessage it received, the joint state it reports (positions follow the last command)
and a rig state. `silent_on` makes it ignore one bus (a dead channel).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hrm_msgs_py.mil1553 import Bus, BusSegment, StatusWord, decode_bc_segment, rt_segment
from hrm_msgs_py.protocol.ground_bus import (
    SA_GROUND_HEALTH,
    SA_GROUND_JOINT_COMMANDS,
    SA_GROUND_JOINT_STATE,
    SA_RIG_COMMAND,
    BusHealth,
    GroundHealth,
    GroundJointCommands,
    GroundJointState,
    RigCommandMessage,
)
from hrm_msgs_py.protocol.states import JointFault, RigCommand, RigState
from hrm_msgs_py.topics import CENTRAL_CONTROLLER_GROUND_RT_ADDRESS


@dataclass
class GroundRtDouble:
    """Answers ground-bus transfers like the central controller's RT 10."""

    positions_rad: tuple[float, ...] = (0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7)
    rig_state: RigState = RigState.HOLD
    silent_on: Bus | None = None
    commands: list[GroundJointCommands] = field(default_factory=list)
    rig_commands: list[RigCommandMessage] = field(default_factory=list)
    frame_counter: int = 0

    def answer(self, bus: Bus, segment: BusSegment) -> BusSegment | None:
        """The RT segment for a BC segment addressed to RT 10 on `bus`, or None (silent)."""
        head = decode_bc_segment(segment)
        if bus is self.silent_on or (
            head.command.rt_address != CENTRAL_CONTROLLER_GROUND_RT_ADDRESS
        ):
            return None
        status = StatusWord(CENTRAL_CONTROLLER_GROUND_RT_ADDRESS)
        sub = head.command.subaddress
        if not head.command.transmit and sub == SA_GROUND_JOINT_COMMANDS:
            command = GroundJointCommands.from_words(head.data)
            self.commands.append(command)
            self.positions_rad = command.positions_rad
            return rt_segment(status)
        if not head.command.transmit and sub == SA_RIG_COMMAND:
            rig = RigCommandMessage.from_words(head.data)
            self.rig_commands.append(rig)
            self.rig_state = {
                RigCommand.RUN: RigState.RUN,
                RigCommand.HOLD: RigState.HOLD,
                RigCommand.ESTOP: RigState.ESTOP,
            }[rig.command]
            return rt_segment(status)
        if head.command.transmit and sub == SA_GROUND_JOINT_STATE:
            self.frame_counter = (self.frame_counter + 1) & 0xFFFF
            applied = self.commands[-1].sequence if self.commands else 0
            state = GroundJointState(self.frame_counter, applied, self.positions_rad, (0.01,) * 7)
            return rt_segment(status, state.to_words())
        if head.command.transmit and sub == SA_GROUND_HEALTH:
            health = GroundHealth(
                self.rig_state,
                (JointFault.NONE,) * 6 + (JointFault.ENCODER,),
                0x7F,
                BusHealth(5, 1, 0, 1),
                BusHealth(2, 0, 0, 0),
            )
            return rt_segment(status, health.to_words())
        return rt_segment(StatusWord(CENTRAL_CONTROLLER_GROUND_RT_ADDRESS, message_error=True))
