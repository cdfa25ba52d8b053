"""The wireframe overlay: segment geometry and projection, near-plane and image clipping, the
drawing (input untouched) and the mark error."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hrm_planner.scenario import load_scenario
from hrm_vr.camera import CameraModel, CameraRig
from hrm_vr.overlay import (
    clip_2d,
    clip_near,
    draw_overlay,
    local_segments,
    mark_pixel_error_px,
    wireframe_segments,
)
from hrm_vr.scene import Primitive, mark_points_world, translation, world_primitives

SCENARIOS = Path(__file__).resolve().parents[4] / 'scenarios'
CAMERA = CameraModel()
GREY = (150, 150, 150)


def test_box_wireframe_projects_to_its_corners() -> None:
    """12 edges, each joining two of the 8 projected corners differing in one coordinate."""
    box = Primitive('box', translation(0.05, -0.02, 1.0), (0.2, 0.1, 0.3), GREY)
    segments = wireframe_segments([box], CAMERA, np.eye(4))
    assert segments.shape == (12, 2, 2)
    corners = np.array(
        [
            [0.05 + sx * 0.1, -0.02 + sy * 0.05, 1.0 + sz * 0.15]
            for sx in (-1, 1)
            for sy in (-1, 1)
            for sz in (-1, 1)
        ]
    )
    corner_px = CAMERA.project(corners)
    ends = segments.reshape(-1, 2)
    distance = np.linalg.norm(ends[:, None, :] - corner_px[None, :, :], axis=2)
    assert np.all(distance.min(axis=1) < 1e-9)  # every end is a corner
    assert set(distance.argmin(axis=1).tolist()) == set(range(8))  # every corner is used
    # Hand check of one corner: (-0.05, -0.07, 0.85) -> cx + fx x / z, cy + fy y / z.
    fx = CAMERA.fx_px
    expected = (319.5 - fx * 0.05 / 0.85, 239.5 - fx * 0.07 / 0.85)
    assert np.min(np.linalg.norm(ends - expected, axis=1)) < 1e-9


def test_segment_counts_of_the_other_kinds() -> None:
    """Sphere three great circles, capsule two rings and four lines, disc one rim."""
    pose = translation(0.0, 0.0, 1.0)
    assert len(local_segments(Primitive('sphere', pose, (0.1,), GREY))) == 3 * 32
    capsule = local_segments(Primitive('capsule', pose, (0.1, 0.4), GREY))
    assert len(capsule) == 2 * 24 + 4
    np.testing.assert_allclose(np.abs(capsule[:, :, 2]).max(), 0.2)
    disc = local_segments(Primitive('disc', pose, (0.02,), GREY, flat=True))
    assert len(disc) == 32
    np.testing.assert_allclose(np.linalg.norm(disc[:, 0, :2], axis=1), 0.02)
    # A disc of 0.02 m at 1 m straight ahead: a rim of radius fx * 0.02 about the centre.
    rim = wireframe_segments(
        [Primitive('disc', pose, (0.02,), GREY, flat=True)], CAMERA, np.eye(4)
    )
    radius_px = np.linalg.norm(rim.reshape(-1, 2) - (319.5, 239.5), axis=1)
    np.testing.assert_allclose(radius_px, CAMERA.fx_px * 0.02, rtol=1e-12)


def test_near_plane_clipping() -> None:
    """A segment from behind the camera to in front of it is cut at the near plane; one wholly
    behind is dropped; one in front is untouched."""
    segments = np.array(
        [
            [[0.1, 0.0, -1.0], [0.1, 0.0, 1.0]],
            [[0.0, 0.0, -2.0], [0.0, 0.1, -1.0]],
            [[0.0, 0.0, 1.0], [0.0, 0.1, 2.0]],
        ]
    )
    clipped = clip_near(segments, near_m=0.01)
    assert clipped.shape == (2, 2, 3)
    np.testing.assert_allclose(clipped[0], [[0.1, 0.0, 0.01], [0.1, 0.0, 1.0]])
    np.testing.assert_allclose(clipped[1], segments[2])
    # Through the projection: a box the camera sits inside is still drawn without NaN.
    around = Primitive('box', translation(0.0, 0.0, 0.0), (1.0, 1.0, 1.0), GREY)
    pixels = wireframe_segments([around], CAMERA, np.eye(4))
    assert len(pixels) > 0 and np.all(np.isfinite(pixels))


def test_2d_clipping() -> None:
    """Liang-Barsky: cut to the rectangle, dropped when outside."""
    segments = np.array(
        [[[-10.0, 5.0], [10.0, 5.0]], [[-5.0, -5.0], [-1.0, -1.0]], [[1.0, 1.0], [2.0, 3.0]]]
    )
    clipped = clip_2d(segments, (0.0, 0.0), (4.0, 8.0))
    np.testing.assert_allclose(clipped, [[[0.0, 5.0], [4.0, 5.0]], [[1.0, 1.0], [2.0, 3.0]]])


def test_mark_pixel_error_values() -> None:
    """The largest Euclidean distance; inf when a mark is missing; ValueError on shapes."""
    virtual = np.array([[100.0, 100.0], [200.0, 100.0], [200.0, 200.0], [100.0, 200.0]])
    assert mark_pixel_error_px(virtual, virtual) == 0.0
    seen = virtual + np.array([[3.0, 4.0], [0.0, 1.0], [-1.0, 0.0], [0.5, 0.5]])
    assert mark_pixel_error_px(seen, virtual) == 5.0
    seen[1] = np.nan
    assert mark_pixel_error_px(seen, virtual) == math.inf
    with pytest.raises(ValueError, match=r'\(K, 2\)'):
        mark_pixel_error_px(seen[:3], virtual)
    with pytest.raises(ValueError):
        mark_pixel_error_px(np.zeros((4, 3)), np.zeros((4, 3)))


def test_draw_overlay_leaves_its_input_alone() -> None:
    """A new image with green lines, crosses and circles; the input array is unchanged, NaN
    seen marks are skipped."""
    rgb = np.full((480, 640, 3), 30, dtype=np.uint8)
    before = rgb.copy()
    segments = np.array([[[10.0, 10.0], [600.0, 10.0]], [[-5000.0, 300.0], [5000.0, 300.0]]])
    virtual = np.array([[320.0, 240.0], [100.0, 400.0]])
    seen = np.array([[322.0, 241.0], [np.nan, np.nan]])
    out = draw_overlay(rgb, segments, virtual, seen)
    np.testing.assert_array_equal(rgb, before)
    assert out is not rgb and out.shape == rgb.shape and out.dtype == np.uint8
    for v, u in ((10, 300), (300, 5), (300, 635), (240, 320)):  # lines, cross at the mark
        assert _green(out[v, u]), (v, u, out[v, u])
    assert np.any(out[241 - 8, 315:330] > 200)  # the circle of radius 8 about the seen mark
    assert np.any(out[393:408, 93:108] != 30)  # the second cross is drawn
    with pytest.raises(ValueError):
        draw_overlay(np.zeros((480, 640), dtype=np.uint8), segments, virtual)


def test_overlay_of_the_paper_target() -> None:
    """At the target state the wireframe's mark rims circle the virtual marks."""
    scenario = load_scenario(SCENARIOS / 'paper_fig4.yaml')
    rig = CameraRig(scenario.robot)
    T = rig.camera_pose(scenario.q_target_rad)
    primitives = world_primitives(scenario, scenario.q_target_rad, 0.0, rig)
    segments = wireframe_segments(primitives, rig.camera, T)
    assert np.all(np.isfinite(segments))
    virtual, _ = rig.camera.world_to_pixels(T, mark_points_world(scenario, rig))
    target = scenario.target_object
    radius_px = rig.camera.fx_px * target.mark_radius_m / target.standoff_m
    ends = segments.reshape(-1, 2)
    for mark in virtual:
        on_rim = np.abs(np.linalg.norm(ends - mark, axis=1) - radius_px) < 1e-6
        assert np.count_nonzero(on_rim) >= 2 * 32
    out = draw_overlay(np.zeros((480, 640, 3), dtype=np.uint8), segments, virtual, virtual)
    assert np.count_nonzero((out[:, :, 1] > 200) & (out[:, :, 0] < 60)) > 1000


def _green(pixel: np.ndarray) -> bool:
    """Mostly the wireframe green (anti-aliased lines of width 1 peak below 255)."""
    return bool(pixel[1] > 200 and pixel[0] < 60 and pixel[2] < 60)
