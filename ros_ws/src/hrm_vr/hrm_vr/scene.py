"""What the end camera can see, as analytic primitives with world poses and flat colours.

The world at time t: the obstacles (position + velocity * t), the arm's segments 0..6 (segment 7
carries the camera: its cap surrounds the lens, so the camera never draws it) and the target
module with its mark discs. The module's pose is fixed by the scenario's q_target (it is where
the arm must go), not by the current state: its frame is the tool frame at q_target moved
`standoff_m` along the tool's z; the box fills x in +-w/2, y in +-h/2, z in [0, depth] of that
frame, so its face (z = 0) faces the tool, and mark k is a disc on the face at (x_k, y_k).

Colours are RGB 0..255. The marks use saturated colours (MARK_COLOURS) that no shaded solid of
the scene can reach, so the detector (marks.py) finds them by thresholding alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hrm_planner.obstacles import rotation_from_rpy
from hrm_planner.scenario import Scenario, TargetObjectSpec
from hrm_vr.camera import CameraRig

RGB = tuple[int, int, int]
KINDS = ('sphere', 'box', 'capsule', 'disc')
# One colour per mark, in mark order: channels only 0, 128 or 255, pairwise >= 127 apart in some
# channel; no shade of the solids' colours below, nor the background, is within the detector's
# tolerance (40 per channel) of any of them in every channel.
MARK_COLOURS: tuple[RGB, ...] = (
    (255, 0, 0),
    (0, 0, 255),
    (255, 255, 0),
    (255, 0, 255),
    (0, 255, 255),
    (255, 128, 0),
    (128, 0, 255),
    (0, 255, 0),
)
BACKGROUND_RGB: RGB = (24, 26, 34)
ARM_RGB: RGB = (150, 190, 230)
OBSTACLE_RGB: RGB = (190, 115, 60)
MODULE_RGB: RGB = (150, 150, 150)
RENDERED_SEGMENTS = tuple(range(7))  # segment 7 holds the camera and is not drawn
MIN_SEGMENT_LENGTH_M = 1e-9  # shorter segments are drawn as spheres


@dataclass(frozen=True, eq=False)
class Primitive:
    """One analytic solid (or flat disc) in the world.

    `pose` is T_world_local (4x4). `dims` per kind, in metres: sphere (radius,) about the local
    origin; box (sx, sy, sz) full edges centred on it; capsule (radius, length) with its axis
    segment of that length along local z centred on it; disc (radius,) in the local z = 0 plane.
    """

    kind: str
    pose: np.ndarray
    dims: tuple[float, ...]
    rgb: RGB
    name: str = ''
    flat: bool = field(default=False)  # unshaded, exactly its colour (discs always are)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f'unknown primitive kind {self.kind!r}; valid: {KINDS}')
        expected = {'sphere': 1, 'box': 3, 'capsule': 2, 'disc': 1}[self.kind]
        if len(self.dims) != expected:
            raise ValueError(f'a {self.kind} needs {expected} dims, got {self.dims}')
        pose = np.array(self.pose, dtype=float)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            raise ValueError(f'{self.name or self.kind}: pose must be a finite 4x4 matrix')
        pose.setflags(write=False)
        object.__setattr__(self, 'pose', pose)
        object.__setattr__(self, 'dims', tuple(float(d) for d in self.dims))
        object.__setattr__(self, 'rgb', tuple(int(c) for c in self.rgb))
        if not all(0 <= c <= 255 for c in self.rgb) or len(self.rgb) != 3:
            raise ValueError(f'{self.name or self.kind}: rgb must be 3 values in 0..255')
        if self.kind == 'disc':
            object.__setattr__(self, 'flat', True)

    @property
    def half_extents_m(self) -> np.ndarray:
        """Half-size of the local axis-aligned box holding the primitive, shape (3,)."""
        if self.kind == 'sphere':
            return np.full(3, self.dims[0])
        if self.kind == 'box':
            return 0.5 * np.asarray(self.dims)
        if self.kind == 'capsule':
            radius, length = self.dims
            return np.array([radius, radius, 0.5 * length + radius])
        return np.array([self.dims[0], self.dims[0], 0.0])


def translation(x_m: float, y_m: float, z_m: float) -> np.ndarray:
    """A pure translation as a 4x4 transform."""
    T = np.eye(4)
    T[:3, 3] = (x_m, y_m, z_m)
    return T


def module_pose(scenario: Scenario, camera_rig: CameraRig | None = None) -> np.ndarray:
    """T_world_module (4x4): the tool frame at q_target moved standoff_m along its z."""
    rig = camera_rig if camera_rig is not None else CameraRig(scenario.robot)
    _check_rig(scenario, rig)
    T_world_tool = rig.tool_pose(scenario.q_target_rad)
    return T_world_tool @ translation(0.0, 0.0, scenario.target_object.standoff_m)


def mark_points_module(target: TargetObjectSpec) -> np.ndarray:
    """Mark centres in the module frame, on the face (z = 0), shape (K, 3)."""
    return np.array([(x, y, 0.0) for x, y in target.mark_points_m])


def mark_points_world(
    scenario: Scenario,
    camera_rig: CameraRig | None = None,
    T_world_module: np.ndarray | None = None,
) -> np.ndarray:
    """Mark centres in the world, shape (K, 3)."""
    T = module_pose(scenario, camera_rig) if T_world_module is None else T_world_module
    return mark_points_module(scenario.target_object) @ T[:3, :3].T + T[:3, 3]


def mark_colours(n_marks: int) -> tuple[RGB, ...]:
    """The first n palette colours (mark k gets colour k); ValueError beyond the palette."""
    if not 1 <= n_marks <= len(MARK_COLOURS):
        raise ValueError(f'{n_marks} marks: the palette has {len(MARK_COLOURS)} distinct colours')
    return MARK_COLOURS[:n_marks]


def module_primitives(target: TargetObjectSpec, T_world_module: np.ndarray) -> list[Primitive]:
    """The module box and its mark discs (disc k in MARK_COLOURS[k])."""
    width_m, height_m, depth_m = target.size_m
    out = [
        Primitive(
            'box',
            T_world_module @ translation(0.0, 0.0, 0.5 * depth_m),
            (width_m, height_m, depth_m),
            MODULE_RGB,
            'module',
        )
    ]
    colours = mark_colours(len(target.mark_points_m))
    for k, ((x_m, y_m), rgb) in enumerate(zip(target.mark_points_m, colours, strict=True)):
        out.append(
            Primitive(
                'disc',
                T_world_module @ translation(x_m, y_m, 0.0),
                (target.mark_radius_m,),
                rgb,
                f'mark{k}',
                flat=True,
            )
        )
    return out


def obstacle_primitives(scenario: Scenario, t_s: float) -> list[Primitive]:
    """The obstacles at time t (constant velocity, constant orientation)."""
    out = []
    for i, spec in enumerate(scenario.obstacles):
        pose = np.eye(4)
        pose[:3, :3] = rotation_from_rpy(*spec.rpy_rad)
        pose[:3, 3] = np.add(spec.position_m, np.multiply(spec.velocity_m_s, t_s))
        if spec.shape == 'sphere':
            dims: tuple[float, ...] = (float(spec.radius_m or 0.0),)
        elif spec.shape == 'box':
            dims = tuple(spec.size_m or (0.0, 0.0, 0.0))
        else:
            dims = (float(spec.radius_m or 0.0), float(spec.length_m or 0.0))
        if max(dims) > 0.0:
            out.append(Primitive(spec.shape, pose, dims, OBSTACLE_RGB, f'obstacle{i}'))
    return out


def segment_primitive(
    p_a_m: np.ndarray, p_b_m: np.ndarray, radius_m: float, rgb: RGB, name: str
) -> Primitive:
    """The capsule joining two points (a sphere when they coincide)."""
    axis = np.asarray(p_b_m, dtype=float) - np.asarray(p_a_m, dtype=float)
    length_m = float(np.linalg.norm(axis))
    pose = np.eye(4)
    pose[:3, 3] = 0.5 * (np.asarray(p_a_m) + np.asarray(p_b_m))
    if length_m < MIN_SEGMENT_LENGTH_M:
        return Primitive('sphere', pose, (radius_m,), rgb, name)
    zx, zy, zz = (axis / length_m).tolist()
    # x = helper x z normalised (helper: world x, or world y when z is near x), y = z x x;
    # written out, as np.cross costs more than the rest of the frame.
    x = (0.0, -zz, zy) if abs(zx) < 0.9 else (zz, 0.0, -zx)
    norm = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
    xx, xy, xz = x[0] / norm, x[1] / norm, x[2] / norm
    pose[:3, :3] = (
        (xx, zy * xz - zz * xy, zx),
        (xy, zz * xx - zx * xz, zy),
        (xz, zx * xy - zy * xx, zz),
    )
    return Primitive('capsule', pose, (radius_m, length_m), rgb, name)


def segment_primitives(radii_m: tuple[float, ...], origins_m: np.ndarray) -> list[Primitive]:
    """Segments 0..6 as capsules between consecutive frame origins (9, 3); segment 7 left out
    and zero radii skipped."""
    out = []
    for k in RENDERED_SEGMENTS:
        radius_m = float(radii_m[k])
        if radius_m > 0.0:
            out.append(
                segment_primitive(origins_m[k], origins_m[k + 1], radius_m, ARM_RGB, f'segment{k}')
            )
    return out


def arm_primitives(camera_rig: CameraRig, q_rad: np.ndarray) -> list[Primitive]:
    """The arm the end camera can see at state q: segments 0..6."""
    origins_m, _ = camera_rig.forward(q_rad)
    return segment_primitives(camera_rig.robot.segment_radius_m, origins_m)


def world_primitives(
    scenario: Scenario,
    q_rad: np.ndarray,
    t_s: float,
    camera_rig: CameraRig,
    T_world_module: np.ndarray | None = None,
) -> list[Primitive]:
    """Everything the end camera may see at state q and time t: obstacles, segments 0..6, the
    module and its marks. Pass `T_world_module` (module_pose) to skip its FK per frame."""
    _check_rig(scenario, camera_rig)
    arm = arm_primitives(camera_rig, q_rad)
    T_module = module_pose(scenario, camera_rig) if T_world_module is None else T_world_module
    return [
        *obstacle_primitives(scenario, t_s),
        *arm,
        *module_primitives(scenario.target_object, T_module),
    ]


def _check_rig(scenario: Scenario, camera_rig: CameraRig) -> None:
    """The rig must be built for the scenario's arm (else FK and radii would not match)."""
    if camera_rig.robot != scenario.robot:
        raise ValueError(
            f"the camera rig is built for another arm than scenario {scenario.name!r}'s"
        )
