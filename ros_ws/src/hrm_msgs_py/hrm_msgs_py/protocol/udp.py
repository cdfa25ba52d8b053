"""UDP payloads: one class per datagram type, its fields in wire order (little-endian).

Each class declares its type `code`, its `name` and whether it is an operator command (which
must carry the HMAC tag); `MessageType`, `PAYLOAD_CLASSES` and `OPERATOR_COMMAND_TYPES` are built
from those declarations. The datagram framing is in udp_link. HEARTBEAT is an operator command
(signed and replay-guarded like the others): `console run` sends it for its task every
`heartbeat_period_s` from START to the end, and the notebook's deadman pauses the task when they
stop (notebook_session); it is not ACKed, a refused one is NAKed.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import Any, ClassVar

from hrm_msgs_py.errors import EncodeRangeError, UnknownTypeError
from hrm_msgs_py.protocol.fields import (
    F64,
    U8,
    U16,
    U32,
    BytePayload,
    Bytes,
    Enum,
    Flags,
    Float64,
    JointMask,
    Text,
    Unsigned,
    Vector,
    wire,
)
from hrm_msgs_py.protocol.states import JointFault, RigState, TaskState
from hrm_msgs_py.topics import JOINT_COUNT

_REGISTRY: dict[int, type[Payload]] = {}
"""Payload classes by type code, in the order they are defined."""


class Payload(BytePayload):
    """Base of every UDP payload; a subclass with a `code` is a datagram type."""

    TYPE: ClassVar[MessageType]
    OPERATOR_COMMAND: ClassVar[bool] = False

    def __init_subclass__(
        cls, *, code: int | None = None, operator_command: bool = False, **kwargs: Any
    ) -> None:
        super().__init_subclass__(**kwargs)
        if code is not None:
            if code in _REGISTRY:
                raise TypeError(f'{cls.__name__}: type code {code} is {_REGISTRY[code]}')
            cls.OPERATOR_COMMAND = operator_command
            _REGISTRY[code] = cls


class TaskChunk(Payload, code=1, name='TASK_CHUNK', operator_command=True):
    """One chunk of a scenario YAML text: task id, chunk index, chunk count, bytes."""

    task_id: int = wire(U32)
    index: int = wire(U16)
    count: int = wire(Unsigned(16, minimum=1))
    data: bytes = wire(Bytes)

    def check(self) -> None:
        if self.index >= self.count:
            raise EncodeRangeError('index', self.index, 0, self.count - 1)


class _TaskControl(Payload):
    """Common layout of START/PAUSE/RESUME/STOP/HEARTBEAT: task id."""

    task_id: int = wire(U32)


class Start(_TaskControl, code=2, name='START', operator_command=True):
    """Start the loaded task."""


class Pause(_TaskControl, code=3, name='PAUSE', operator_command=True):
    """Pause the running task (the arm holds)."""


class Resume(_TaskControl, code=4, name='RESUME', operator_command=True):
    """Resume a paused task."""


class Stop(_TaskControl, code=5, name='STOP', operator_command=True):
    """Stop the task (controlled stop, the arm holds)."""


class Heartbeat(_TaskControl, code=13, name='HEARTBEAT', operator_command=True):
    """The operator console is there, following the task (the notebook's deadman; no ACK)."""


class EStop(Payload, code=6, name='ESTOP', operator_command=True):
    """Emergency stop of the whole rig (empty payload)."""


class ObstacleUpdate(Payload, code=7, name='OBSTACLE_UPDATE', operator_command=True):
    """New position [m] and velocity [m/s] (world frame) of obstacle `index` of the task."""

    task_id: int = wire(U32)
    index: int = wire(U16)
    position_m: tuple[float, float, float] = wire(Vector(F64, 3))
    velocity_m_s: tuple[float, float, float] = wire(Vector(F64, 3))


class Ack(Payload, code=8, name='ACK'):
    """Acceptance of datagram `sequence` of type `acked_type`."""

    sequence: int = wire(U32)
    acked_type: int = wire(U8)


class Nak(Payload, code=9, name='NAK'):
    """Refusal of datagram `sequence` (type code `refused_type`, 0 if unknown) with a reason."""

    sequence: int = wire(U32)
    refused_type: int = wire(U8)
    reason: str = wire(Text)


class JointCommandSet(Payload, code=10, name='JOINT_COMMAND'):
    """Notebook -> ground inspection: 7 position [rad] and 7 velocity [rad/s] commands, and the
    joints the notebook has given up after a failure (`isolated_mask`, bit j-1 = joint j)."""

    sim_time_s: float = wire(F64)
    positions_rad: tuple[float, ...] = wire(Vector(F64, JOINT_COUNT))
    velocities_rad_s: tuple[float, ...] = wire(Vector(F64, JOINT_COUNT))
    isolated_mask: int = wire(JointMask(JOINT_COUNT, bits=8), default=0)


class JointTelemetrySet(Payload, code=11, name='JOINT_TELEMETRY'):
    """Ground inspection -> notebook -> console: measured joints, faults and rig state."""

    sim_time_s: float = wire(F64)
    positions_rad: tuple[float, ...] = wire(Vector(F64, JOINT_COUNT))
    velocities_rad_s: tuple[float, ...] = wire(Vector(F64, JOINT_COUNT))
    joint_faults: tuple[JointFault, ...] = wire(Vector(Flags(JointFault), JOINT_COUNT))
    rig_state: RigState = wire(Enum(RigState, bits=8))


class Status(Payload, code=12, name='STATUS'):
    """Notebook -> console: task state, progress 0..1, min clearance [m], end error [m], fault."""

    task_id: int = wire(U32)
    state: TaskState = wire(Enum(TaskState, bits=8))
    progress: float = wire(Float64(0.0, 1.0))
    min_clearance_m: float = wire(F64)
    end_error_m: float = wire(Float64(0.0, math.inf))
    fault: str = wire(Text, default='')


MessageType = IntEnum('MessageType', [(cls.NAME, code) for code, cls in sorted(_REGISTRY.items())])
MessageType.__doc__ = 'UDP datagram type codes, from the payload classes.'

for _code, _cls in _REGISTRY.items():
    _cls.TYPE = MessageType(_code)

PAYLOAD_CLASSES: dict[MessageType, type[Payload]] = {cls.TYPE: cls for cls in _REGISTRY.values()}
"""Payload class of each type (in the order the classes are defined)."""

OPERATOR_COMMAND_TYPES: frozenset[MessageType] = frozenset(
    cls.TYPE for cls in _REGISTRY.values() if cls.OPERATOR_COMMAND
)
"""Types that must carry the HMAC-SHA256 tag (the operator's commands)."""


def decode_payload(type_code: int, data: bytes) -> Payload:
    """Payload from its type code and bytes; UnknownTypeError for undefined codes."""
    try:
        cls = PAYLOAD_CLASSES[MessageType(type_code)]
    except ValueError:
        raise UnknownTypeError(type_code, tuple(t.name for t in MessageType)) from None
    return cls.from_bytes(bytes(data))
