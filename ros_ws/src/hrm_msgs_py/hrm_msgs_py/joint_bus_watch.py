"""What a passive observer reads off the joint bus: the TRACK set-points the bus controller sends.

Used by the fault audit (every set-point must come from a notebook command) and by the console's
response probe (the first joint command after an instruction, the paper's response time).
"""

from __future__ import annotations

from collections.abc import Sequence

from hrm_msgs_py.errors import LinkError
from hrm_msgs_py.mil1553 import BusSegment, decode_bc_segment
from hrm_msgs_py.protocol.joint_bus import SA_JOINT_COMMAND, JointCommand
from hrm_msgs_py.protocol.states import JointMode
from hrm_msgs_py.topics import JOINT_RT_ADDRESS

_JOINT_OF_RT = {rt: joint for joint, rt in JOINT_RT_ADDRESS.items()}


def track_commands(segments: Sequence[BusSegment]) -> list[tuple[int, float]]:
    """(joint 1..7, set-point [rad]) of each TRACK joint command among the segments; answers
    and segments that do not decode are skipped (they carry no command)."""
    out = []
    for segment in segments:
        if segment.source != 'bc':
            continue
        try:
            content = decode_bc_segment(segment)
        except LinkError:
            continue
        command = content.command
        if (
            command.transmit
            or command.is_mode_command
            or command.subaddress != SA_JOINT_COMMAND
            or command.rt_address not in _JOINT_OF_RT
        ):
            continue
        joint_command = JointCommand.from_words(content.data)
        if joint_command.mode is JointMode.TRACK:
            out.append((_JOINT_OF_RT[command.rt_address], joint_command.position_rad))
    return out
