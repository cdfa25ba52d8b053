"""numpy images <-> sensor_msgs, and the camera model -> CameraInfo (no other logic here)."""

from __future__ import annotations

import array

import numpy as np
from builtin_interfaces.msg import Time
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from hrm_vr.camera import CameraModel

ENCODING = 'rgb8'


def image_msg(rgb: np.ndarray, stamp: Time, frame_id: str) -> Image:
    """An rgb8 Image of an (h, w, 3) uint8 array."""
    height, width, channels = rgb.shape
    if channels != 3 or rgb.dtype != np.uint8:
        raise ValueError(f'need an (h, w, 3) uint8 image, got {rgb.shape} {rgb.dtype}')
    msg = Image(header=Header(stamp=stamp, frame_id=frame_id), height=height, width=width,
                encoding=ENCODING, is_bigendian=0, step=width * 3)
    msg.data = array.array('B', np.ascontiguousarray(rgb).tobytes())  # rclpy's fast path
    return msg


def rgb_from_msg(msg: Image) -> np.ndarray:
    """The (h, w, 3) uint8 array of an rgb8 Image; ValueError for any other layout."""
    if msg.encoding != ENCODING or msg.step != msg.width * 3:
        raise ValueError(f'need {ENCODING} with step = 3 * width, got {msg.encoding!r} '
                         f'step {msg.step} width {msg.width}')
    data = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    if data.size != msg.height * msg.step:
        raise ValueError(f'{data.size} bytes for a {msg.width} x {msg.height} image')
    return data.reshape(msg.height, msg.width, 3)


def camera_info_msg(camera: CameraModel, stamp: Time, frame_id: str) -> CameraInfo:
    """CameraInfo of the pinhole model (no distortion), for the image with the same stamp."""
    fields = camera.camera_info_fields()
    return CameraInfo(header=Header(stamp=stamp, frame_id=frame_id),
                      height=fields['height'], width=fields['width'],
                      distortion_model=fields['distortion_model'],
                      d=[float(v) for v in fields['d']], k=[float(v) for v in fields['k']],
                      r=[float(v) for v in fields['r']], p=[float(v) for v in fields['p']])
