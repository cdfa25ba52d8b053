"""numpy images <-> sensor_msgs, the camera model -> CameraInfo, and the notebook's task topic
for the VR nodes (no other logic here)."""

from __future__ import annotations

import array
from collections.abc import Callable

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Header, String

from hrm_msgs_py.conversions import topic_qos
from hrm_msgs_py.topics import PLANNER_TASK_TOPIC
from hrm_planner.conversions import JOINT_NAMES
from hrm_planner.errors import ScenarioError
from hrm_planner.task_view import TaskView, task_view_from_json
from hrm_vr.camera import CameraModel

ENCODING = 'rgb8'


def image_msg(rgb: np.ndarray, stamp: Time, frame_id: str) -> Image:
    """An rgb8 Image of an (h, w, 3) uint8 array."""
    height, width, channels = rgb.shape
    if channels != 3 or rgb.dtype != np.uint8:
        raise ValueError(f'need an (h, w, 3) uint8 image, got {rgb.shape} {rgb.dtype}')
    msg = Image(
        header=Header(stamp=stamp, frame_id=frame_id),
        height=height,
        width=width,
        encoding=ENCODING,
        is_bigendian=0,
        step=width * 3,
    )
    msg.data = array.array('B', np.ascontiguousarray(rgb).tobytes())  # rclpy's fast path
    return msg


def rgb_from_msg(msg: Image) -> np.ndarray:
    """The (h, w, 3) uint8 array of an rgb8 Image; ValueError for any other layout."""
    if msg.encoding != ENCODING or msg.step != msg.width * 3:
        raise ValueError(
            f'need {ENCODING} with step = 3 * width, got {msg.encoding!r} '
            f'step {msg.step} width {msg.width}'
        )
    data = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    if data.size != msg.height * msg.step:
        raise ValueError(f'{data.size} bytes for a {msg.width} x {msg.height} image')
    return data.reshape(msg.height, msg.width, 3)


def camera_info_msg(camera: CameraModel, stamp: Time, frame_id: str) -> CameraInfo:
    """CameraInfo of the pinhole model (no distortion), for the image with the same stamp."""
    fields = camera.camera_info_fields()
    return CameraInfo(
        header=Header(stamp=stamp, frame_id=frame_id),
        height=fields['height'],
        width=fields['width'],
        distortion_model=fields['distortion_model'],
        d=[float(v) for v in fields['d']],
        k=[float(v) for v in fields['k']],
        r=[float(v) for v in fields['r']],
        p=[float(v) for v in fields['p']],
    )


def subscribe_task(
    node: Node, take: Callable[[TaskView], None], reject: Callable[[str], None]
) -> None:
    """Follow /hrm/planner/task: each parsed task to `take`, a malformed one to `reject` (with
    why; nothing changes)."""

    def on_task(msg: String) -> None:
        try:
            view = task_view_from_json(msg.data)
        except ScenarioError as error:
            reject(f'bad task message: {error}')
            return
        take(view)

    node.create_subscription(String, PLANNER_TASK_TOPIC, on_task, topic_qos(PLANNER_TASK_TOPIC))


def joint_positions(msg: JointState) -> np.ndarray:
    """joint1..joint7 of a JointState (by name when it names them, else in order); ValueError
    when that is not 7 finite angles."""
    names, positions = list(msg.name), list(msg.position)
    if names:
        if len(names) != len(positions) or not set(JOINT_NAMES) <= set(names):
            raise ValueError(
                f'need positions of {", ".join(JOINT_NAMES)}, got names {names} '
                f'with {len(positions)} positions'
            )
        positions = [positions[names.index(name)] for name in JOINT_NAMES]
    q_rad = np.array(positions, dtype=float)
    if q_rad.shape != (len(JOINT_NAMES),) or not np.all(np.isfinite(q_rad)):
        raise ValueError(f'need {len(JOINT_NAMES)} finite positions, got {list(msg.position)}')
    return q_rad
