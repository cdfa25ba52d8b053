"""Application layer of the rig's links: what every 1553B message and UDP payload carries.

Each layout is written once, as a field table (fields.py); one module per link:

    states.py      enums and fault bits shared by the links
    joint_codec.py joint angle and velocity in two 1553B data words
    fields.py      the field-table machinery: wire types, checks, words and bytes
    buses.py       which message a 1553B transfer carries (bus, subaddress)
    joint_bus.py   central controller <-> joint controllers
    ground_bus.py  ground inspection <-> central controller
    udp.py         UDP payloads and their type codes (framing: udp_link)

The names below are the package's public API.
"""

from hrm_msgs_py.protocol.buses import BusMessage, decode_bus_message
from hrm_msgs_py.protocol.ground_bus import (
    GROUND_HEALTH_WORDS,
    GROUND_JOINT_COMMANDS_WORDS,
    GROUND_JOINT_STATE_WORDS,
    RIG_COMMAND_WORDS,
    SA_GROUND_HEALTH,
    SA_GROUND_JOINT_COMMANDS,
    SA_GROUND_JOINT_STATE,
    SA_RIG_COMMAND,
    BusHealth,
    GroundHealth,
    GroundJointCommands,
    GroundJointState,
    RigCommandMessage,
    ground_command_word,
    saturate_u16,
)
from hrm_msgs_py.protocol.joint_bus import (
    JOINT_COMMAND_WORDS,
    JOINT_TELEMETRY_WORDS,
    SA_JOINT_COMMAND,
    SA_JOINT_TELEMETRY,
    SAMPLE_TIME_TICK_S,
    JointCommand,
    JointTelemetry,
    joint_command_word,
    joint_telemetry_word,
    sample_time_word,
    unwrap_sample_time_s,
)
from hrm_msgs_py.protocol.states import JointFault, JointMode, RigCommand, RigState, TaskState
from hrm_msgs_py.protocol.udp import (
    OPERATOR_COMMAND_TYPES,
    PAYLOAD_CLASSES,
    Ack,
    EStop,
    Heartbeat,
    JointCommandSet,
    JointTelemetrySet,
    MessageType,
    Nak,
    ObstacleUpdate,
    Pause,
    Payload,
    Resume,
    Start,
    Status,
    Stop,
    TaskChunk,
    decode_payload,
)

__all__ = [
    'GROUND_HEALTH_WORDS',
    'GROUND_JOINT_COMMANDS_WORDS',
    'GROUND_JOINT_STATE_WORDS',
    'JOINT_COMMAND_WORDS',
    'JOINT_TELEMETRY_WORDS',
    'OPERATOR_COMMAND_TYPES',
    'PAYLOAD_CLASSES',
    'RIG_COMMAND_WORDS',
    'SAMPLE_TIME_TICK_S',
    'SA_GROUND_HEALTH',
    'SA_GROUND_JOINT_COMMANDS',
    'SA_GROUND_JOINT_STATE',
    'SA_JOINT_COMMAND',
    'SA_JOINT_TELEMETRY',
    'SA_RIG_COMMAND',
    'Ack',
    'BusHealth',
    'BusMessage',
    'EStop',
    'GroundHealth',
    'GroundJointCommands',
    'GroundJointState',
    'Heartbeat',
    'JointCommand',
    'JointCommandSet',
    'JointFault',
    'JointMode',
    'JointTelemetry',
    'JointTelemetrySet',
    'MessageType',
    'Nak',
    'ObstacleUpdate',
    'Pause',
    'Payload',
    'Resume',
    'RigCommand',
    'RigCommandMessage',
    'RigState',
    'Start',
    'Status',
    'Stop',
    'TaskChunk',
    'TaskState',
    'decode_bus_message',
    'decode_payload',
    'ground_command_word',
    'joint_command_word',
    'joint_telemetry_word',
    'sample_time_word',
    'saturate_u16',
    'unwrap_sample_time_s',
]
