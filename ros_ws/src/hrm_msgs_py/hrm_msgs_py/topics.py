"""The one place that names every link topic, its message type, its QoS and the link it mirrors.

QoS is plain data here (`QosSpec`); `conversions.qos_profile` turns it into an rclpy QoSProfile.
Bus and UDP topics are reliable with a deep queue: the emulated links lose nothing by accident;
losses, silence and corruption are injected on purpose by the nodes (fault injection), and the
protocols detect them (timeouts, parity, CRC, sequence numbers).
"""

from __future__ import annotations

from dataclasses import dataclass

from hrm_msgs_py.errors import UnknownTopicError
from hrm_msgs_py.mil1553 import Bus

JOINT_COUNT = 7
JOINT_RT_ADDRESS: dict[int, int] = {joint: joint for joint in range(1, JOINT_COUNT + 1)}
"""Joint index (1-7, as in the paper) -> RT address of its joint controller on the joint bus."""
CENTRAL_CONTROLLER_GROUND_RT_ADDRESS = 10
"""RT address of the central controller on the ground bus (ground inspection is the BC)."""


@dataclass(frozen=True)
class QosSpec:
    """QoS of a topic as plain data: history depth, reliability and durability."""

    depth: int
    reliable: bool = True
    transient_local: bool = False


BUS_QOS = QosSpec(depth=200, reliable=True)
UDP_QOS = QosSpec(depth=200, reliable=True)
STATE_QOS = QosSpec(depth=10, reliable=True)
LATCHED_QOS = QosSpec(depth=1, reliable=True, transient_local=True)
CLOCK_QOS = QosSpec(depth=10, reliable=True)
"""/clock carries the lockstep grants: reliable (rclpy's own best-effort time source matches)."""
LOCKSTEP_QOS = QosSpec(depth=100, reliable=True)
IMAGE_QOS = QosSpec(depth=30, reliable=True, transient_local=True)
"""Camera and VR topics: reliable, so a slow reader (unpaced runs) gets every frame in order
up to 3 s of backlog at 10 Hz; transient local, so a reader whose discovery is slow still gets
the frames sent before it matched (a loaded CI host lost the first two overlays of a run). The
frames carry their simulated stamp."""

JOINT_BUS_TOPIC: dict[Bus, str] = {Bus.A: '/hrm/joint_bus/a', Bus.B: '/hrm/joint_bus/b'}
GROUND_BUS_TOPIC: dict[Bus, str] = {Bus.A: '/hrm/ground_bus/a', Bus.B: '/hrm/ground_bus/b'}
UDP_INSPECTION_TO_NOTEBOOK = '/hrm/udp/inspection_to_notebook'
UDP_NOTEBOOK_TO_INSPECTION = '/hrm/udp/notebook_to_inspection'
UDP_CONSOLE_TO_NOTEBOOK = '/hrm/udp/console_to_notebook'
UDP_NOTEBOOK_TO_CONSOLE = '/hrm/udp/notebook_to_console'
BUS_MONITOR_TOPIC = '/hrm/bus_monitor'
GROUND_TELEMETRY_TOPIC = '/hrm/ground_inspection/joint_telemetry'
JOINT_STATES_TOPIC = '/joint_states'
DIAGNOSTICS_TOPIC = '/diagnostics'
ROBOT_DESCRIPTION_TOPIC = '/robot_description'
MIN_DISTANCE_TOPIC = '/min_distance'
PLANNER_TOOL_PATH_TOPIC = '/hrm/planner/tool_path'
PLANNER_TRAJECTORY_TOPIC = '/hrm/planner/trajectory'
PLANNER_MARKERS_TOPIC = '/hrm/planner/markers'
PLANNER_TASK_TOPIC = '/hrm/planner/task'
CAMERA_IMAGE_TOPIC = '/hrm/camera/image_raw'
CAMERA_INFO_TOPIC = '/hrm/camera/camera_info'
VR_OVERLAY_TOPIC = '/hrm/vr/overlay'
VR_MARK_ERROR_TOPIC = '/hrm/vr/mark_pixel_error'
VISION_TARGET_TOPIC = '/hrm/vision/target'
CLOCK_TOPIC = '/clock'
LOCKSTEP_REPORT_TOPIC = '/hrm/lockstep/report'
LOCKSTEP_ROSTER_TOPIC = '/hrm/lockstep/roster'


@dataclass(frozen=True)
class TopicSpec:
    """A topic: name, ROS message type, QoS and the rig link (or role) it mirrors."""

    name: str
    type_name: str
    qos: QosSpec
    link: str


_BUS_TYPE = 'std_msgs/msg/UInt32MultiArray'
_UDP_TYPE = 'std_msgs/msg/UInt8MultiArray'

TOPICS: tuple[TopicSpec, ...] = (
    *(
        TopicSpec(
            JOINT_BUS_TOPIC[bus],
            _BUS_TYPE,
            BUS_QOS,
            f'1553B joint bus {bus.name}: central controller (BC) <-> joint controllers (RT 1-7)',
        )
        for bus in Bus
    ),
    *(
        TopicSpec(
            GROUND_BUS_TOPIC[bus],
            _BUS_TYPE,
            BUS_QOS,
            f'1553B ground bus {bus.name}: ground inspection (BC) <-> central controller '
            f'(RT {CENTRAL_CONTROLLER_GROUND_RT_ADDRESS})',
        )
        for bus in Bus
    ),
    TopicSpec(
        UDP_INSPECTION_TO_NOTEBOOK,
        _UDP_TYPE,
        UDP_QOS,
        'UDP ground inspection -> simulation notebook (joint telemetry, ACK/NAK)',
    ),
    TopicSpec(
        UDP_NOTEBOOK_TO_INSPECTION,
        _UDP_TYPE,
        UDP_QOS,
        'UDP simulation notebook -> ground inspection (joint commands)',
    ),
    TopicSpec(
        UDP_CONSOLE_TO_NOTEBOOK,
        _UDP_TYPE,
        UDP_QOS,
        'UDP operator console -> simulation notebook (operator commands, HMAC-tagged)',
    ),
    TopicSpec(
        UDP_NOTEBOOK_TO_CONSOLE,
        _UDP_TYPE,
        UDP_QOS,
        'UDP simulation notebook -> operator console (ACK/NAK, status, telemetry)',
    ),
    TopicSpec(
        BUS_MONITOR_TOPIC,
        'std_msgs/msg/String',
        BUS_QOS,
        '1553B bus monitor: one decoded line per transfer on every bus',
    ),
    TopicSpec(
        GROUND_TELEMETRY_TOPIC,
        'sensor_msgs/msg/JointState',
        STATE_QOS,
        'ground inspection: decoded joint telemetry from the ground bus',
    ),
    TopicSpec(
        JOINT_STATES_TOPIC,
        'sensor_msgs/msg/JointState',
        STATE_QOS,
        'central controller: measured joint states from polled joint telemetry',
    ),
    TopicSpec(
        DIAGNOSTICS_TOPIC,
        'diagnostic_msgs/msg/DiagnosticArray',
        STATE_QOS,
        'every node: link health, retries, faults, rates',
    ),
    TopicSpec(
        ROBOT_DESCRIPTION_TOPIC,
        'std_msgs/msg/String',
        LATCHED_QOS,
        'simulation notebook: URDF of the arm',
    ),
    TopicSpec(
        MIN_DISTANCE_TOPIC,
        'std_msgs/msg/Float64',
        STATE_QOS,
        'simulation notebook: minimum arm-obstacle distance (m)',
    ),
    TopicSpec(
        PLANNER_TOOL_PATH_TOPIC,
        'nav_msgs/msg/Path',
        LATCHED_QOS,
        'simulation notebook: planned tool path',
    ),
    TopicSpec(
        PLANNER_TRAJECTORY_TOPIC,
        'trajectory_msgs/msg/JointTrajectory',
        LATCHED_QOS,
        'simulation notebook: planned joint trajectory',
    ),
    TopicSpec(
        PLANNER_MARKERS_TOPIC,
        'visualization_msgs/msg/MarkerArray',
        STATE_QOS,
        'simulation notebook: arm capsules, obstacles, closest points',
    ),
    TopicSpec(
        PLANNER_TASK_TOPIC,
        'std_msgs/msg/String',
        LATCHED_QOS,
        'simulation notebook: the loaded task (resolved scenario) and its start (JSON)',
    ),
    TopicSpec(
        CAMERA_IMAGE_TOPIC,
        'sensor_msgs/msg/Image',
        IMAGE_QOS,
        'end camera: 640 x 480 rgb8 rendered from the measured joint states, 10 Hz sim',
    ),
    TopicSpec(
        CAMERA_INFO_TOPIC,
        'sensor_msgs/msg/CameraInfo',
        IMAGE_QOS,
        'end camera: intrinsics (32 deg horizontal field of view), one per image',
    ),
    TopicSpec(
        VR_OVERLAY_TOPIC,
        'sensor_msgs/msg/Image',
        IMAGE_QOS,
        'VR: the camera image with the virtual model at the target state in wireframe',
    ),
    TopicSpec(
        VR_MARK_ERROR_TOPIC,
        'std_msgs/msg/Float64',
        IMAGE_QOS,
        'VR: largest pixel distance between seen and virtual mark points (px)',
    ),
    TopicSpec(
        VISION_TARGET_TOPIC,
        'std_msgs/msg/String',
        STATE_QOS,
        'vision baseline: the target state estimated from the camera (mark points, PnP, '
        'IK) for a loaded task (JSON)',
    ),
    TopicSpec(
        CLOCK_TOPIC,
        'rosgraph_msgs/msg/Clock',
        CLOCK_QOS,
        'simulated time: the lockstep grants of the sim clock',
    ),
    TopicSpec(
        LOCKSTEP_REPORT_TOPIC,
        'std_msgs/msg/String',
        LOCKSTEP_QOS,
        "lockstep: each participant's instant, wake-up and message counts (JSON)",
    ),
    TopicSpec(
        LOCKSTEP_ROSTER_TOPIC,
        'std_msgs/msg/String',
        LATCHED_QOS,
        'lockstep: the admitted participants (JSON)',
    ),
)

_BY_NAME: dict[str, TopicSpec] = {spec.name: spec for spec in TOPICS}

BUS_TOPICS: dict[str, tuple[str, Bus]] = {
    **{JOINT_BUS_TOPIC[bus]: ('joint', bus) for bus in Bus},
    **{GROUND_BUS_TOPIC[bus]: ('ground', bus) for bus in Bus},
}
"""Every 1553B topic -> (bus kind 'joint' or 'ground', channel A/B)."""
UDP_TOPICS: tuple[str, ...] = (
    UDP_INSPECTION_TO_NOTEBOOK,
    UDP_NOTEBOOK_TO_INSPECTION,
    UDP_CONSOLE_TO_NOTEBOOK,
    UDP_NOTEBOOK_TO_CONSOLE,
)
LINK_TOPICS: tuple[str, ...] = (*BUS_TOPICS, *UDP_TOPICS)
"""Every topic that mirrors a physical link (what the recorder must store)."""
LOCKSTEP_TRACKED_TOPICS: tuple[str, ...] = (*LINK_TOPICS, JOINT_STATES_TOPIC)
"""Topics whose messages the lockstep counts (each carries its simulated instant)."""


def topic_spec(name: str) -> TopicSpec:
    """The spec of a named topic; UnknownTopicError lists the known topics."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise UnknownTopicError(name, tuple(_BY_NAME)) from None


def link_of(name: str) -> str:
    """The link (or role) a topic mirrors, for the README table and the recorder."""
    return topic_spec(name).link
