"""The notebook's overlay: the virtual model at the target state drawn in wireframe over the
video, its mark points as crosses and the marks seen in the video as circles.

When the arm is at the target and the virtual model matches the world, the crosses sit in the
circles; `mark_pixel_error_px` is how far apart they are. Segments are clipped to the near plane
in 3-D before projection (a segment reaching behind the camera has no straight image otherwise)
and to a margin around the image in 2-D (cv2 needs bounded integer coordinates).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import cv2
import numpy as np

from hrm_vr.camera import NEAR_PLANE_M, CameraModel
from hrm_vr.scene import RGB, Primitive

WIREFRAME_RGB: RGB = (0, 255, 0)
VIRTUAL_MARK_RGB: RGB = (0, 255, 0)
SEEN_MARK_RGB: RGB = (255, 255, 255)
CIRCLE_STEPS = 32  # segments of a drawn circle (great circles, rings, rims)
RING_STEPS = 24  # segments of a capsule's end ring
_SHIFT = 4  # cv2 fractional bits: sub-pixel line ends
_CLIP_MARGIN_PX = 1000.0  # 2-D clip window: the image grown by this on every side


@functools.cache
def _unit_circle(steps: int, plane: tuple[int, int]) -> np.ndarray:
    """Segments (steps, 2, 3) of the unit circle about the origin in the plane of two axes
    (read-only, shared)."""
    angles = np.linspace(0.0, 2.0 * np.pi, steps + 1)
    points = np.zeros((steps + 1, 3))
    points[:, plane[0]] = np.cos(angles)
    points[:, plane[1]] = np.sin(angles)
    out = np.stack((points[:-1], points[1:]), axis=1)
    out.setflags(write=False)
    return out


_SIGNS = np.array([[sx, sy, sz] for sx in (-1.0, 1.0) for sy in (-1.0, 1.0) for sz in (-1.0, 1.0)])
# The 12 edges of the box with corners _SIGNS * half: corner pairs differing in one sign.
_BOX_EDGES = np.array(
    [
        (_SIGNS[i], _SIGNS[j])
        for i in range(8)
        for j in range(i + 1, 8)
        if np.count_nonzero(_SIGNS[i] != _SIGNS[j]) == 1
    ]
)
_GREAT_CIRCLES = np.concatenate(
    [_unit_circle(CIRCLE_STEPS, plane) for plane in ((0, 1), (1, 2), (2, 0))]
)
_RING = _unit_circle(RING_STEPS, (0, 1))
_AXIS_LINES = np.array(
    [((c, s, -1.0), (c, s, 1.0)) for c, s in ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))]
)


def local_segments(primitive: Primitive) -> np.ndarray:
    """The wireframe of one primitive in its own frame, shape (M, 2, 3) [m]."""
    if primitive.kind == 'box':
        return _BOX_EDGES * primitive.half_extents_m
    if primitive.kind == 'sphere':
        return _GREAT_CIRCLES * primitive.dims[0]
    if primitive.kind == 'disc':
        return _unit_circle(CIRCLE_STEPS, (0, 1)) * primitive.dims[0]
    radius_m, length_m = primitive.dims
    half_m = 0.5 * length_m
    ring = _RING * radius_m
    lines = _AXIS_LINES * (radius_m, radius_m, half_m)
    shift = np.array([0.0, 0.0, half_m])
    return np.concatenate([ring - shift, ring + shift, lines])


def clip_near(segments_cam_m: np.ndarray, near_m: float = NEAR_PLANE_M) -> np.ndarray:
    """Segments (M, 2, 3) in the camera frame cut to the part with z >= near (dropped if none)."""
    seg = np.array(segments_cam_m, dtype=float).reshape(-1, 2, 3)
    z0, z1 = seg[:, 0, 2], seg[:, 1, 2]
    keep = (z0 >= near_m) | (z1 >= near_m)
    seg, z0, z1 = seg[keep], z0[keep], z1[keep]
    with np.errstate(divide='ignore', invalid='ignore'):  # used only where z0 != z1
        s = (near_m - z0) / (z1 - z0)  # where the segment meets the near plane
        cut = seg[:, 0] + s[:, None] * (seg[:, 1] - seg[:, 0])
    seg[z0 < near_m, 0] = cut[z0 < near_m]
    seg[z1 < near_m, 1] = cut[z1 < near_m]
    seg[z0 < near_m, 0, 2] = near_m  # exactly on the plane despite rounding
    seg[z1 < near_m, 1, 2] = near_m
    return seg


def clip_2d(
    segments_px: np.ndarray, lower_px: tuple[float, float], upper_px: tuple[float, float]
) -> np.ndarray:
    """Liang-Barsky: 2-D segments (M, 2, 2) cut to a rectangle (dropped if wholly outside)."""
    seg = np.asarray(segments_px, dtype=float).reshape(-1, 2, 2)
    p0, delta = seg[:, 0], seg[:, 1] - seg[:, 0]
    t0, t1 = np.zeros(len(seg)), np.ones(len(seg))
    keep = np.ones(len(seg), dtype=bool)
    with np.errstate(divide='ignore', invalid='ignore'):
        for axis in range(2):
            for p, q in (
                (-delta[:, axis], p0[:, axis] - lower_px[axis]),
                (delta[:, axis], upper_px[axis] - p0[:, axis]),
            ):
                parallel = p == 0.0
                keep &= ~(parallel & (q < 0.0))
                r = q / p
                t0 = np.where(~parallel & (p < 0.0), np.maximum(t0, r), t0)
                t1 = np.where(~parallel & (p > 0.0), np.minimum(t1, r), t1)
    keep &= t0 <= t1
    p0, delta, t0, t1 = p0[keep], delta[keep], t0[keep], t1[keep]
    return np.stack((p0 + t0[:, None] * delta, p0 + t1[:, None] * delta), axis=1)


def wireframe_segments(
    primitives: Sequence[Primitive],
    camera: CameraModel,
    T_world_cam: np.ndarray,
    near_m: float = NEAR_PLANE_M,
) -> np.ndarray:
    """Pixel segments (M, 2, 2) [[u0, v0], [u1, v1]] of the primitives' wireframes: box 12
    edges, capsule its two end rings and 4 lines along the axis, sphere three great circles,
    disc its rim; clipped to the near plane, then to a margin around the image."""
    if not primitives:
        return np.zeros((0, 2, 2))
    T_cam_world = np.linalg.inv(np.asarray(T_world_cam, dtype=float))
    pieces = []
    for primitive in primitives:
        T_cam_local = T_cam_world @ primitive.pose
        local = local_segments(primitive).reshape(-1, 3)
        pieces.append(local @ T_cam_local[:3, :3].T + T_cam_local[:3, 3])
    segments_cam = clip_near(np.concatenate(pieces).reshape(-1, 2, 3), near_m)
    pixels = camera.project(segments_cam.reshape(-1, 3)).reshape(-1, 2, 2)
    margin = _CLIP_MARGIN_PX
    return clip_2d(
        pixels, (-margin, -margin), (camera.width_px - 1 + margin, camera.height_px - 1 + margin)
    )


def _fixed(points_px: np.ndarray) -> np.ndarray:
    """Pixel coordinates as cv2's fixed-point integers (pixel centres at integers)."""
    return np.rint(np.asarray(points_px) * (1 << _SHIFT)).astype(np.int64)


def draw_overlay(
    rgb: np.ndarray,
    segments_px: np.ndarray,
    virtual_marks_px: np.ndarray,
    seen_marks_px: np.ndarray | None = None,
    *,
    thickness_px: int = 1,
    wireframe_rgb: RGB = WIREFRAME_RGB,
    virtual_rgb: RGB = VIRTUAL_MARK_RGB,
    seen_rgb: RGB = SEEN_MARK_RGB,
    marker_size_px: int = 15,
    circle_radius_px: float = 8.0,
) -> np.ndarray:
    """A copy of the image with the wireframe (anti-aliased lines), the virtual marks (crosses)
    and the marks seen in the video (circles; NaN rows, marks not found, are left out)."""
    image = np.array(rgb, dtype=np.uint8, copy=True)
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f'rgb must be (H, W, 3), got shape {image.shape}')
    image = np.ascontiguousarray(image)
    height, width = image.shape[:2]
    segments = clip_2d(
        np.asarray(segments_px, dtype=float).reshape(-1, 2, 2),
        (-_CLIP_MARGIN_PX, -_CLIP_MARGIN_PX),
        (width - 1 + _CLIP_MARGIN_PX, height - 1 + _CLIP_MARGIN_PX),
    )
    finite = np.all(np.isfinite(segments), axis=(1, 2))
    for (x0, y0), (x1, y1) in _fixed(segments[finite]).tolist():
        cv2.line(image, (x0, y0), (x1, y1), wireframe_rgb, thickness_px, cv2.LINE_AA, _SHIFT)
    for u, v in np.asarray(virtual_marks_px, dtype=float).reshape(-1, 2):
        if np.isfinite(u) and np.isfinite(v) and abs(u) < 1e6 and abs(v) < 1e6:
            cv2.drawMarker(
                image,
                (round(u), round(v)),
                virtual_rgb,
                cv2.MARKER_CROSS,
                marker_size_px,
                thickness_px,
                cv2.LINE_AA,
            )
    if seen_marks_px is not None:
        radius = round(circle_radius_px * (1 << _SHIFT))
        for u, v in np.asarray(seen_marks_px, dtype=float).reshape(-1, 2):
            if np.isfinite(u) and np.isfinite(v) and abs(u) < 1e6 and abs(v) < 1e6:
                centre = tuple(_fixed((u, v)).tolist())
                cv2.circle(image, centre, radius, seen_rgb, thickness_px, cv2.LINE_AA, _SHIFT)
    return image


def mark_pixel_error_px(seen_px: np.ndarray, virtual_px: np.ndarray) -> float:
    """Largest distance between a seen mark and its virtual mark [px]: the operator's check.

    inf when any mark is missing (a NaN row: not found, not projectable), so a test
    `error <= tolerance` fails and `error > tolerance` holds. ValueError on a shape mismatch.
    """
    seen = np.asarray(seen_px, dtype=float)
    virtual = np.asarray(virtual_px, dtype=float)
    if seen.shape != virtual.shape or seen.ndim != 2 or seen.shape[1] != 2:
        raise ValueError(
            f'seen and virtual marks must both be (K, 2), got {seen.shape} and {virtual.shape}'
        )
    if seen.shape[0] == 0:
        raise ValueError('no marks to compare')
    distances = np.hypot(*(seen - virtual).T)
    if not np.all(np.isfinite(distances)):
        return float('inf')
    return float(distances.max())
