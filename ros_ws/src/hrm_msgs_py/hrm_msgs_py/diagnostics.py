"""The /diagnostics of the rig: one status builder, and the subjects of the statuses it publishes.

Every node names a status `<node name>: <subject>` (`status_name`); the subjects below are the
ones a tool may look for (the demo reads the lockstep clock's and the central controller's), so
a reader matches `subject_of(status.name)` against a constant instead of a name suffix.
Levels are diagnostic_msgs' OK, WARN and ERROR. No rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from hrm_msgs_py.mil1553 import Bus

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR

LOCKSTEP_CLOCK_STATUS = 'lockstep clock'
"""sim_clock: instant, real-time factor, participants, who is waited on."""
RIG_STATUS = 'rig'
"""central_controller: rig state, joints online, frame counters."""
JOINT_BUS_STATUS: dict[Bus, str] = {bus: f'joint bus {bus.name}' for bus in Bus}
"""central_controller: per joint bus, its BC's counters and utilization."""
GROUND_BUS_RT_STATUS: dict[Bus, str] = {bus: f'ground bus {bus.name} (RT 10)' for bus in Bus}
"""central_controller: per ground bus, its RT's counters and utilization."""
SERVO_AND_TERMINAL_STATUS = 'servo and remote terminal'
"""joint_controller_<i>: the servo and its remote terminal."""
GROUND_BUS_STATUS = 'ground bus'
UDP_LINK_TO_NOTEBOOK_STATUS = 'UDP link to notebook'
RELAY_STATUS = 'relay'
RECORDER_STATUS = 'recorder'
"""ground_inspection: the ground bus BC, the UDP link, the relay, the bag recorder."""
UDP_LINK_FROM_NOTEBOOK_STATUS = 'UDP link from notebook'
"""operator_console: its incoming link."""
TASK_SESSION_STATUS = 'task session'
"""notebook_planner: the task session."""
END_CAMERA_STATUS = 'end camera'
VR_OVERLAY_STATUS = 'VR overlay'
LIVE_VIEWER_STATUS = 'live viewer'
"""The VR nodes."""


def joint_subject(joint: int) -> str:
    """central_controller's status of one joint (`joint3`)."""
    return f'joint{joint}'


def bus_channel_subject(channel: str, topic: str) -> str:
    """bus_monitor's status of one bus channel."""
    return f'{channel} bus ({topic})'


def status_name(node_name: str, subject: str) -> str:
    """The name of a node's status about `subject`."""
    return f'{node_name}: {subject}'


def subject_of(name: str) -> str:
    """The subject of a status name ('' when it has none)."""
    return name.partition(': ')[2]


def diagnostic_status(
    name: str, hardware_id: str, level: bytes, message: str, values: Mapping[str, object]
) -> DiagnosticStatus:
    """One DiagnosticStatus; `values` in their mapping's order, each shown with str()."""
    return DiagnosticStatus(
        level=level,
        name=name,
        hardware_id=hardware_id,
        message=message,
        values=[KeyValue(key=str(key), value=str(value)) for key, value in values.items()],
    )


def diagnostic_array(stamp: Time, statuses: Sequence[DiagnosticStatus]) -> DiagnosticArray:
    """DiagnosticArray of statuses stamped with the node's (simulated) time."""
    array = DiagnosticArray()
    array.header.stamp = stamp
    array.status = list(statuses)
    return array


def sorted_values(values: Mapping[str, object]) -> dict[str, object]:
    """`values` sorted by key (the order of the bus and rig statuses)."""
    return dict(sorted(values.items(), key=lambda item: str(item[0])))


def compact_values(values: Mapping[str, object]) -> dict[str, object]:
    """`values` sorted by key, floats shown with 6 significant digits (the joint statuses)."""
    return {
        key: f'{value:.6g}' if isinstance(value, float) else value
        for key, value in sorted_values(values).items()
    }
