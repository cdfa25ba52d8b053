"""The ray caster against hand-computed depths and an independent reference (sphere tracing of
the primitives' signed distance functions in float64), occlusion, flat discs, near-plane
handling and its own screen-rectangle culling; the cost of a frame is printed."""

from __future__ import annotations

import math
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from hrm_planner.scenario import load_scenario
from hrm_vr import render as render_module
from hrm_vr.camera import CameraModel, CameraRig, look_at
from hrm_vr.render import Renderer
from hrm_vr.scene import BACKGROUND_RGB, MARK_COLOURS, Primitive, translation, world_primitives

SCENARIOS = Path(__file__).resolve().parents[4] / 'scenarios'
ODD = CameraModel(641, 481, 32.0)  # a pixel centre exactly on the optical axis: (320, 240)
GREY = (150, 150, 150)


@pytest.fixture(scope='module')
def odd() -> Renderer:
    """A renderer whose centre pixel looks straight down the optical axis."""
    return Renderer(ODD)


def _pose(
    rotation_vector: tuple[float, float, float], position_m: tuple[float, float, float]
) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.array(rotation_vector, dtype=float))[0]
    T[:3, 3] = position_m
    return T


def _sdf(primitive: Primitive, points_m: np.ndarray) -> np.ndarray:
    """Signed distance of points (N, 3) to a solid primitive (the textbook formulas)."""
    pose = primitive.pose
    local = (points_m - pose[:3, 3]) @ pose[:3, :3]
    if primitive.kind == 'sphere':
        return np.linalg.norm(local, axis=1) - primitive.dims[0]
    if primitive.kind == 'box':
        q = np.abs(local) - 0.5 * np.asarray(primitive.dims)
        return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(np.max(q, axis=1), 0.0)
    radius_m, length_m = primitive.dims
    z = np.clip(local[:, 2], -0.5 * length_m, 0.5 * length_m)
    return np.linalg.norm(local - np.column_stack((0 * z, 0 * z, z)), axis=1) - radius_m


def _traced_depth(
    primitive: Primitive, camera: CameraModel, T_world_cam: np.ndarray, pixels: np.ndarray
) -> np.ndarray:
    """Depth along the optical axis of the first surface point on each pixel's ray, found by
    sphere tracing (march by the distance to the surface), or inf."""
    rays = np.column_stack(
        (
            (pixels[:, 0] - camera.cx_px) / camera.fx_px,
            (pixels[:, 1] - camera.cy_px) / camera.fy_px,
            np.ones(len(pixels)),
        )
    )
    directions = rays / np.linalg.norm(rays, axis=1, keepdims=True)
    directions_world = directions @ T_world_cam[:3, :3].T
    eye = T_world_cam[:3, 3]
    s = np.zeros(len(pixels))
    for _ in range(400):
        step = _sdf(primitive, eye + s[:, None] * directions_world)
        s += np.where(s < 50.0, step, 0.0)
    hit = np.abs(_sdf(primitive, eye + s[:, None] * directions_world)) < 1e-9
    return np.where(hit, s * directions[:, 2], np.inf)


def test_sphere_straight_ahead(odd: Renderer) -> None:
    """Depth at the image centre = distance - radius; the hit pixels are the sphere's disc."""
    T_world_cam = _pose((0.3, -0.2, 0.1), (0.5, -1.0, 2.0))
    centre = T_world_cam @ np.array([0.0, 0.0, 1.7, 1.0])
    sphere = Primitive('sphere', translation(*centre[:3]), (0.2,), GREY)
    rgb, depth = odd.render([sphere], T_world_cam)
    assert depth[240, 320] == pytest.approx(1.5, abs=1e-6)
    # The silhouette: a circle of radius f tan(asin(r / d)) about the centre pixel.
    radius_px = ODD.fx_px * math.tan(math.asin(0.2 / 1.7))
    v, u = np.nonzero(np.isfinite(depth))
    distance_px = np.hypot(u - 320.0, v - 240.0)
    assert distance_px.max() <= radius_px + 1.0
    assert np.count_nonzero(np.isfinite(depth)) == pytest.approx(math.pi * radius_px**2, rel=0.02)
    assert rgb.dtype == np.uint8 and rgb.shape == (481, 641, 3)
    assert tuple(rgb[240, 320]) == GREY  # faces the camera: full brightness
    assert tuple(rgb[0, 0]) == BACKGROUND_RGB


def test_box_face_and_edge(odd: Renderer) -> None:
    """An axis-aligned box shows its face at centre - half depth; turned 45 deg about the
    camera's y axis it shows the edge at centre - half diagonal."""
    box = Primitive('box', translation(0.0, 0.0, 2.0), (0.4, 0.3, 0.2), GREY)
    _, depth = odd.render([box], np.eye(4))
    assert depth[240, 320] == pytest.approx(1.9, abs=1e-6)
    turned = Primitive(
        'box', _pose((0.0, math.pi / 4, 0.0), (0.0, 0.0, 2.0)), (0.2, 0.2, 0.2), GREY
    )
    _, depth = odd.render([turned], np.eye(4))
    assert depth[240, 320] == pytest.approx(2.0 - 0.1 * math.sqrt(2.0), abs=1e-6)
    # The face of the first box spans x = +-0.2 m at 1.9 m: columns 320 +- fx 0.2 / 1.9.
    _, depth = odd.render([box], np.eye(4))
    half_px = ODD.fx_px * 0.2 / 1.9
    row = np.flatnonzero(np.isfinite(depth[240]))
    assert row.min() == math.ceil(320 - half_px) and row.max() == math.floor(320 + half_px)


def test_capsule_side_and_caps(odd: Renderer) -> None:
    """A capsule across the view: the side at the centre, a cap beyond the axis segment."""
    capsule = Primitive(
        'capsule', _pose((0.0, math.pi / 2, 0.0), (0.0, 0.0, 1.5)), (0.1, 0.4), GREY
    )
    _, depth = odd.render([capsule], np.eye(4))
    assert depth[240, 320] == pytest.approx(1.4, abs=1e-6)
    # The axis runs along the camera's x from -0.2 to 0.2 m; the cap reaches 0.3 m.
    row = np.flatnonzero(np.isfinite(depth[240]))
    assert ODD.fx_px * 0.3 / 1.5 - 2 < 320 - row.min() < ODD.fx_px * 0.3 / 1.4 + 1


@pytest.mark.parametrize('kind', ['sphere', 'box', 'capsule'])
def test_depth_matches_sphere_tracing(kind: str) -> None:
    """Random poses and sizes, every 4th pixel of the primitive's neighbourhood: the cast depth
    equals the sphere-traced one (float32: 1e-5 m) and the hit pixels agree except on the
    silhouette (a ray grazing the surface)."""
    camera = CameraModel(160, 120, 40.0)
    renderer = Renderer(camera)
    rng = np.random.default_rng({'sphere': 1, 'box': 2, 'capsule': 3}[kind])
    dims = {'sphere': (0.3,), 'box': (0.5, 0.3, 0.2), 'capsule': (0.15, 0.5)}[kind]
    for _ in range(4):
        primitive = Primitive(
            kind, _pose(tuple(rng.normal(size=3)), tuple(rng.uniform(-1, 1, 3))), dims, GREY
        )
        eye = primitive.pose[:3, 3] + rng.uniform(1.2, 2.5) * _unit(rng.normal(size=3))
        T_world_cam = look_at(eye, primitive.pose[:3, 3] + rng.uniform(-0.1, 0.1, 3))
        _, depth = renderer.render([primitive], T_world_cam)
        v, u = np.mgrid[0:120:4, 0:160:4]
        pixels = np.column_stack((u.ravel(), v.ravel())).astype(float)
        traced = _traced_depth(primitive, camera, T_world_cam, pixels)
        cast = depth[v.ravel(), u.ravel()].astype(float)
        both = np.isfinite(traced) & np.isfinite(cast)
        assert both.sum() > 30
        np.testing.assert_allclose(cast[both], traced[both], atol=1e-5)
        disagree = np.isfinite(traced) != np.isfinite(cast)
        assert disagree.sum() <= 0.05 * both.sum()


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def test_nearer_wins_and_background(odd: Renderer) -> None:
    """A sphere before a box hides it where they overlap, whatever the drawing order; the rest
    of the image is background at inf depth."""
    box = Primitive('box', translation(0.0, 0.0, 3.0), (1.0, 1.0, 0.2), (200, 100, 50))
    sphere = Primitive('sphere', translation(0.0, 0.0, 2.0), (0.1,), (100, 200, 250))
    for primitives in ([box, sphere], [sphere, box]):
        layers = odd.render_layers(primitives, np.eye(4))
        centre_index = layers.primitive_index[240, 320]
        assert primitives[centre_index] is sphere
        assert layers.depth_m[240, 320] == pytest.approx(1.9, abs=1e-6)
        assert primitives[layers.primitive_index[240, 400]] is box
        assert layers.depth_m[240, 400] == pytest.approx(2.9, abs=1e-6)
        background = layers.primitive_index == -1
        assert background.any()
        assert np.all(np.isinf(layers.depth_m[background]))
        assert np.all(layers.rgb[background] == BACKGROUND_RGB)


def test_discs_are_exactly_their_colour_and_beat_their_face(odd: Renderer) -> None:
    """Discs on a face (same plane), also seen obliquely: every disc pixel is exactly the disc
    colour, every other pixel of the face is shaded grey."""
    face = translation(0.0, 0.0, 1.0)
    module = Primitive('box', face @ translation(0.0, 0.0, 0.025), (0.3, 0.3, 0.05), GREY)
    discs = [
        Primitive(
            'disc', face @ translation(x, y, 0.0), (0.02,), MARK_COLOURS[k], f'mark{k}', flat=True
        )
        for k, (x, y) in enumerate([(-0.08, -0.08), (0.08, -0.08), (0.08, 0.08)])
    ]
    for T_world_cam in (np.eye(4), look_at((0.6, 0.3, 0.2), (0.0, 0.0, 1.0))):
        for primitives in ([module, *discs], [*discs, module]):
            layers = odd.render_layers(primitives, T_world_cam)
            for i, primitive in enumerate(primitives):
                drawn = layers.primitive_index == i
                if primitive.flat:
                    assert drawn.sum() > 100
                    assert np.all(layers.rgb[drawn] == primitive.rgb)
                else:
                    assert drawn.sum() > 1000
    # Head-on, a disc of 0.02 m at 1 m covers pi (fx 0.02)^2 pixels.
    layers = odd.render_layers([module, *discs], np.eye(4))
    expected = math.pi * (ODD.fx_px * 0.02) ** 2
    assert np.count_nonzero(layers.primitive_index == 1) == pytest.approx(expected, rel=0.02)


def test_empty_scene_and_primitives_behind(odd: Renderer) -> None:
    """Nothing to draw: all background at inf depth; a sphere behind the camera is skipped."""
    rgb, depth = odd.render([], np.eye(4))
    assert np.all(rgb == BACKGROUND_RGB) and np.all(np.isinf(depth))
    behind = Primitive('sphere', translation(0.0, 0.0, -2.0), (0.5,), GREY)
    rgb, depth = odd.render([behind], np.eye(4))
    assert np.all(rgb == BACKGROUND_RGB) and np.all(np.isinf(depth))
    with pytest.raises(ValueError):
        odd.render([], np.full((4, 4), np.nan))


def test_near_plane(odd: Renderer) -> None:
    """Nothing nearer than the near plane is drawn: from inside a sphere the far side is seen;
    a box poking through the near plane shows its inside, never a depth below the plane."""
    around = Primitive('sphere', translation(0.0, 0.0, 0.0), (1.0,), GREY)
    _, depth = odd.render([around], np.eye(4))
    assert np.all(np.isfinite(depth))
    assert depth[240, 320] == pytest.approx(1.0, abs=1e-6)
    poking = Primitive('box', translation(0.0, 0.0, 0.2), (0.2, 0.2, 0.39), GREY)
    _, depth = odd.render([poking], np.eye(4))
    seen = np.isfinite(depth)
    assert seen.all()  # the section by the near plane is wider than the view
    assert depth.min() >= render_module.NEAR_PLANE_M
    assert depth[240, 320] == pytest.approx(0.395, abs=1e-6)  # the back face


def test_screen_rectangles_are_conservative(monkeypatch: pytest.MonkeyPatch) -> None:
    """Casting every ray at every primitive gives the same frame as casting only inside the
    primitives' screen rectangles, for the paper scene from several views."""
    scenario = load_scenario(SCENARIOS / 'free_7dof_three_obstacles.yaml')
    rig = CameraRig(scenario.robot)
    camera = CameraModel(320, 240, 50.0)
    primitives = world_primitives(scenario, scenario.q_initial_rad, 0.0, rig)
    origins, _ = rig.forward(scenario.q_initial_rad)
    centre = origins.mean(axis=0)
    views = [
        look_at(centre + offset, centre)
        for offset in ([2.5, 1.0, 0.8], [0.2, -2.5, 0.5], [-1.0, 1.0, -2.0])
    ]
    views.append(rig.camera_pose(scenario.q_initial_rad))
    culled = [Renderer(camera).render(primitives, T) for T in views]
    assert all(np.count_nonzero(np.isfinite(depth)) > 2000 for _, depth in culled[:3])
    original = render_module.screen_rectangle

    def everywhere(*args: object, **kwargs: object) -> tuple[int, int, int, int, float] | None:
        rect = original(*args, **kwargs)  # type: ignore[arg-type]
        return None if rect is None else (0, camera.width_px, 0, camera.height_px, rect[4])

    monkeypatch.setattr(render_module, 'screen_rectangle', everywhere)
    for (rgb, depth), T in zip(culled, views, strict=True):
        rgb_all, depth_all = Renderer(camera).render(primitives, T)
        # The same pixels hit; float32 arithmetic rounds a little differently in a window of
        # another size (SIMD lanes), which near a silhouette moves a grazing hit a little.
        np.testing.assert_array_equal(np.isfinite(depth), np.isfinite(depth_all))
        seen = np.isfinite(depth)
        np.testing.assert_allclose(depth[seen], depth_all[seen], rtol=1e-3)
        assert np.count_nonzero(np.abs(depth[seen] - depth_all[seen]) > 1e-6) <= 0.01 * seen.sum()
        assert np.count_nonzero(np.any(rgb != rgb_all, axis=2)) <= 0.01 * seen.sum()


def test_frame_cost_of_the_paper_scene(capsys: pytest.CaptureFixture[str]) -> None:
    """Printed, not asserted (shared hosts): ray cast of the paper scene at the target state,
    where the module fills the view, and at the initial state."""
    scenario = load_scenario(SCENARIOS / 'paper_fig4.yaml')
    rig = CameraRig(scenario.robot)
    renderer = Renderer(rig.camera)
    lines = []
    for label, q in (('target', scenario.q_target_rad), ('initial', scenario.q_initial_rad)):
        primitives = world_primitives(scenario, q, 0.0, rig)
        T = rig.camera_pose(q)
        renderer.render(primitives, T)
        times = []
        for _ in range(15):
            started = time.perf_counter()
            renderer.render(primitives, T)
            times.append(time.perf_counter() - started)
        lines.append(
            f'render paper_fig4 at {label}: p50 {1e3 * np.median(times):.2f} ms, '
            f'max {1e3 * max(times):.2f} ms'
        )
    with capsys.disabled():
        print('\n' + '\n'.join(lines))
