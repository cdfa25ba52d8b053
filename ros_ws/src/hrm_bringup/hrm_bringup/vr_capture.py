"""What the demo keeps of the VR while the graph runs: the camera's frame stamps (its measured
rate), overlay frames for the start, the middle and the end of the task, and the mark error.

The subscriptions live on the bring-up's watcher node; its executor (the demo's diagnostics
thread) runs the callbacks, so every access takes the lock.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
from rclpy.node import Node
from sensor_msgs.msg import Image
from std_msgs.msg import Float64

from hrm_msgs_py.conversions import backlog_qos, header_stamp_s
from hrm_msgs_py.topics import CAMERA_IMAGE_TOPIC, VR_MARK_ERROR_TOPIC, VR_OVERLAY_TOPIC
from hrm_vr.conversions import rgb_from_msg

KEEP_EVERY_S = 1.0
"""Overlay frames kept during the run: the first, one per simulated second, the latest."""

BACKLOG_FRAMES = 100
"""Unread frames kept per topic (10 s simulated, 92 MB of images at most): the thread that
reads them also reads /diagnostics."""


@dataclass(frozen=True)
class VrRecord:
    """The VR figures of a run, measured from the topics."""

    camera_frames: int
    camera_image_rate_hz: float  # simulated time, between the first and the last frame
    camera_image_rate_wall_hz: float
    overlay_frames: int
    overlay_pixel_error_first_px: float | None  # when the marks were first all seen
    overlay_pixel_error_final_px: float | None  # None: the marks were never all seen
    overlay_pixel_errors: int
    last_frame_stamp_s: float | None  # the camera's last frame (the final error's)
    pngs: dict[str, str]


class VrCapture:
    """Collects the VR topics; `finish` waits for the last overlay and writes the PNGs."""

    def __init__(self, node: Node) -> None:
        self._lock = threading.Lock()
        self._camera_stamps_s: list[float] = []
        self._camera_wall_s: list[float] = []
        self._overlays: dict[float, Image] = {}  # stamp -> message (see KEEP_EVERY_S)
        self._overlay_count = 0
        self._latest_overlay: Image | None = None
        self._errors_px: list[float] = []
        self.subscriptions = [
            node.create_subscription(
                Image,
                CAMERA_IMAGE_TOPIC,
                self._on_camera,
                backlog_qos(CAMERA_IMAGE_TOPIC, BACKLOG_FRAMES),
            ),
            node.create_subscription(
                Image,
                VR_OVERLAY_TOPIC,
                self._on_overlay,
                backlog_qos(VR_OVERLAY_TOPIC, BACKLOG_FRAMES),
            ),
            node.create_subscription(
                Float64,
                VR_MARK_ERROR_TOPIC,
                self._on_error,
                backlog_qos(VR_MARK_ERROR_TOPIC, BACKLOG_FRAMES),
            ),
        ]

    def _on_camera(self, msg: Image) -> None:
        with self._lock:
            self._camera_stamps_s.append(header_stamp_s(msg))
            self._camera_wall_s.append(time.monotonic())

    def _on_overlay(self, msg: Image) -> None:
        stamp = header_stamp_s(msg)
        with self._lock:
            self._overlay_count += 1
            if not self._overlays or math.floor(stamp / KEEP_EVERY_S) > math.floor(
                max(self._overlays) / KEEP_EVERY_S
            ):
                self._overlays[stamp] = msg
            self._latest_overlay = msg

    def _on_error(self, msg: Float64) -> None:
        with self._lock:
            self._errors_px.append(float(msg.data))

    def finish(self, start_s: float, out_dir: Path, timeout_s: float = 20.0) -> VrRecord:
        """Wait until the overlay of the camera's last frame has come (the clock is paused at
        the task's end), then write overlay_start/mid/end.png: the frames nearest START, the
        middle of the task and its end (the camera's last frame)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                last_camera = self._camera_stamps_s[-1] if self._camera_stamps_s else None
                latest = self._latest_overlay
            if (
                last_camera is not None
                and latest is not None
                and (header_stamp_s(latest) >= last_camera - 1e-9)
            ):
                break
            time.sleep(0.1)
        time.sleep(0.3)  # the last error value follows its overlay
        with self._lock:
            if self._latest_overlay is not None:
                self._overlays[header_stamp_s(self._latest_overlay)] = self._latest_overlay
            stamps, walls = list(self._camera_stamps_s), list(self._camera_wall_s)
            overlays, errors = dict(self._overlays), list(self._errors_px)
            count = self._overlay_count
        pngs: dict[str, str] = {}
        if overlays and stamps:
            end_s = stamps[-1]
            kept = sorted(overlays)
            for label, when_s in (
                ('start', start_s),
                ('mid', (start_s + end_s) / 2),
                ('end', end_s),
            ):
                stamp = min(kept, key=lambda s, w=when_s: (abs(s - w), -s))
                path = out_dir / f'overlay_{label}.png'
                rgb = rgb_from_msg(overlays[stamp])
                cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
                pngs[label] = f'{path.name} (t = {stamp:.2f} s sim)'
        return VrRecord(
            camera_frames=len(stamps),
            camera_image_rate_hz=_rate(stamps),
            camera_image_rate_wall_hz=_rate(walls),
            overlay_frames=count,
            overlay_pixel_error_first_px=errors[0] if errors else None,
            overlay_pixel_error_final_px=errors[-1] if errors else None,
            overlay_pixel_errors=len(errors),
            last_frame_stamp_s=stamps[-1] if stamps else None,
            pngs=pngs,
        )


def _rate(times_s: list[float]) -> float:
    """Messages per second between the first and the last (0 with fewer than two)."""
    if len(times_s) < 2 or times_s[-1] <= times_s[0]:
        return 0.0
    return (len(times_s) - 1) / (times_s[-1] - times_s[0])
