"""A numpy ray caster for the end camera: exact ray/primitive intersections, a z-buffer and
headlight Lambert shading, fast enough to stand in for the video (a few ms a frame).

One ray per pixel centre, d = ((u - cx) / fx, (v - cy) / fy, 1) in the camera frame, so a ray
parameter is the depth along the optical axis (the depth image convention of REP 118). The ray
grid is separable (x depends on the column only, y on the row only), so every term linear in d
costs one broadcast operation, and the quadratics use |d x p|^2 forms, which do not cancel in
the middle of a primitive. Work is in float32 (half the memory traffic of float64; depths good
to ~1e-7 relative) and in work arrays reused from frame to frame: on this host a fresh 1 MB
temporary costs more in page faults than the arithmetic on it. Each primitive is intersected
only inside the screen rectangle holding the projection of its local bounding box clipped to the
near plane, so small and off-screen primitives cost little and ones wholly behind the near plane
nothing. Discs are flat (exactly their colour, no shading, no anti-aliasing) and win the depth
test against the face they lie on, so the mark detector can threshold them exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from hrm_vr.camera import NEAR_PLANE_M, CameraModel
from hrm_vr.scene import BACKGROUND_RGB, RGB, Primitive

AMBIENT = 0.3  # shade of a surface seen edge-on; 1.0 where it faces the camera
DISC_DEPTH_BIAS = 1e-5  # relative: a disc wins against a surface up to this much nearer
SHADE_LEVELS = 255  # shading is quantised to 256 steps (a colour look-up table)
_F32 = np.float32
_BOX_EDGES = (
    (0, 1),
    (2, 3),
    (4, 5),
    (6, 7),
    (0, 2),
    (1, 3),
    (4, 6),
    (5, 7),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
)
_CORNER_SIGNS = np.array(
    [[sx, sy, sz] for sx in (-1.0, 1.0) for sy in (-1.0, 1.0) for sz in (-1.0, 1.0)]
)


@dataclass(frozen=True)
class RenderResult:
    """One frame: colour, depth along the optical axis (inf = background) and, per pixel, the
    index of the primitive drawn there (-1 = background)."""

    rgb: np.ndarray  # (H, W, 3) uint8
    depth_m: np.ndarray  # (H, W) float32
    primitive_index: np.ndarray  # (H, W) int32


def screen_rectangle(
    camera: CameraModel,
    T_cam_local: np.ndarray,
    half_extents_m: np.ndarray,
    near_m: float = NEAR_PLANE_M,
) -> tuple[int, int, int, int, float] | None:
    """(u0, u1, v0, v1, z_min_m): half-open pixel bounds of a local box's projection clipped to
    the near plane and to the image, and the least depth of its corners; None when nothing of it
    is in front of the near plane or in the image. Conservative: the projection of the box
    holds that of anything inside it."""
    corners = (_CORNER_SIGNS * half_extents_m) @ T_cam_local[:3, :3].T + T_cam_local[:3, 3]
    z = corners[:, 2]
    in_front = z >= near_m
    if not in_front.any():
        return None
    points = [corners[in_front]]
    if not in_front.all():  # the box crosses the near plane: add its section by that plane
        for i, j in _BOX_EDGES:
            if in_front[i] != in_front[j]:
                s = (near_m - z[i]) / (z[j] - z[i])
                points.append((corners[i] + s * (corners[j] - corners[i]))[None, :])
    pixels = camera.project(np.concatenate(points))
    u_min, v_min = np.floor(pixels.min(axis=0)) - 1.0
    u_max, v_max = np.ceil(pixels.max(axis=0)) + 1.0
    u0 = int(max(u_min, 0.0))
    v0 = int(max(v_min, 0.0))
    u1 = int(min(u_max + 1.0, camera.width_px))
    v1 = int(min(v_max + 1.0, camera.height_px))
    if u0 >= u1 or v0 >= v1:
        return None
    return u0, u1, v0, v1, float(z.min())


class _Window:
    """The rays of one pixel rectangle and contiguous work arrays of its size.

    Work arrays are reused from call to call and contiguous (numpy runs about three times slower
    on a strided view of the image than on a packed array of the same size)."""

    def __init__(self, renderer: Renderer, u0: int, u1: int, v0: int, v1: int) -> None:
        self._renderer = renderer
        self._rows, self._cols = slice(v0, v1), slice(u0, u1)
        self.shape = (v1 - v0, u1 - u0)
        self._floats = 0
        self._masks = 0
        self._cached: dict[str, np.ndarray] = {}

    def _take(self, pool: list[np.ndarray], used: int, dtype: type) -> np.ndarray:
        if used == len(pool):
            pool.append(np.empty(self._renderer._shape[0] * self._renderer._shape[1], dtype=dtype))
        return pool[used][: self.shape[0] * self.shape[1]].reshape(self.shape)

    def scratch(self) -> np.ndarray:
        """A float32 work array of the window's size (contents undefined)."""
        out = self._take(self._renderer._float_pool, self._floats, _F32)
        self._floats += 1
        return out

    def mask(self) -> np.ndarray:
        """A bool work array of the window's size (contents undefined)."""
        out = self._take(self._renderer._mask_pool, self._masks, np.bool_)
        self._masks += 1
        return out

    def mark(self) -> tuple[int, int]:
        """The work arrays in use, to hand back later with `release`."""
        return self._floats, self._masks

    def release(self, mark: tuple[int, int]) -> None:
        """Hand back the work arrays taken since `mark`."""
        self._floats, self._masks = mark

    def _grid(self, name: str) -> np.ndarray:
        """A packed copy of one of the renderer's per-pixel grids over the window (kept for
        the window's life)."""
        if name not in self._cached:
            pool = self._renderer._grid_pool
            if name not in pool:
                pool[name] = np.empty(
                    self._renderer._shape[0] * self._renderer._shape[1], dtype=_F32
                )
            out = pool[name][: self.shape[0] * self.shape[1]].reshape(self.shape)
            np.copyto(out, getattr(self._renderer, name)[self._rows, self._cols])
            self._cached[name] = out
        return self._cached[name]

    @property
    def dd(self) -> np.ndarray:
        """|d|^2 per pixel."""
        return self._grid('_dd')

    @property
    def inv_dd(self) -> np.ndarray:
        """1 / |d|^2 per pixel."""
        return self._grid('_inv_dd')

    @property
    def inv_norm(self) -> np.ndarray:
        """1 / |d| per pixel."""
        return self._grid('_inv_norm')

    def dot(self, v: np.ndarray) -> np.ndarray:
        """d . v for a constant vector v (camera frame), in a new work array."""
        out = self.scratch()
        r = self._renderer
        cv2.addWeighted(
            r._a_grid[self._rows, self._cols],
            float(v[0]),
            r._b_grid[self._rows, self._cols],
            float(v[1]),
            float(v[2]),
            dst=out,
        )
        return out

    def cross_sq(self, p: np.ndarray) -> np.ndarray:
        """|d x p|^2 for a constant vector p, in a new work array: with d = (a, b, 1) it is
        (b pz - py)^2 + (px - a pz)^2 + (a py - b px)^2."""
        px, py, pz = (float(c) for c in p)
        r = self._renderer
        a, b = r._a_grid[self._rows, self._cols], r._b_grid[self._rows, self._cols]
        out, term = self.scratch(), self.scratch()
        cv2.addWeighted(a, py, b, -px, 0.0, dst=out)
        np.multiply(out, out, out=out)
        cv2.addWeighted(b, pz, b, 0.0, -py, dst=term)
        np.multiply(term, term, out=term)
        out += term
        cv2.addWeighted(a, -pz, a, 0.0, px, dst=term)
        np.multiply(term, term, out=term)
        out += term
        self._floats -= 1  # `term` is free again
        return out


class Renderer:
    """Renders primitives seen from a camera pose; the ray grids and work arrays are kept, so
    one Renderer must not render from two threads at once."""

    def __init__(
        self,
        camera: CameraModel | None = None,
        near_m: float = NEAR_PLANE_M,
        background_rgb: RGB = BACKGROUND_RGB,
        ambient: float = AMBIENT,
    ) -> None:
        self.camera = camera if camera is not None else CameraModel()
        self.near_m = float(near_m)
        self.background_rgb = tuple(int(c) for c in background_rgb)
        self.ambient = float(ambient)
        cam = self.camera
        self._shape = (cam.height_px, cam.width_px)
        a = ((np.arange(cam.width_px) - cam.cx_px) / cam.fx_px)[None, :]  # (1, W)
        b = ((np.arange(cam.height_px) - cam.cy_px) / cam.fy_px)[:, None]  # (H, 1)
        self._a_grid = np.ascontiguousarray(np.broadcast_to(a, self._shape), dtype=_F32)
        self._b_grid = np.ascontiguousarray(np.broadcast_to(b, self._shape), dtype=_F32)
        dd = a * a + b * b + 1.0  # |d|^2 (H, W)
        self._dd = dd.astype(_F32)
        self._inv_dd = (1.0 / dd).astype(_F32)
        self._inv_norm = (1.0 / np.sqrt(dd)).astype(_F32)
        self._float_pool: list[np.ndarray] = []
        self._mask_pool: list[np.ndarray] = []
        self._grid_pool: dict[str, np.ndarray] = {}
        self._code = np.empty(self._shape, dtype=np.int32)

    def render(
        self, primitives: Sequence[Primitive], T_world_cam: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(rgb uint8 (H, W, 3), depth_m float32 (H, W), inf where nothing is hit)."""
        rgb, depth, _ = self._render(primitives, T_world_cam)
        return rgb, depth

    def render_layers(
        self, primitives: Sequence[Primitive], T_world_cam: np.ndarray
    ) -> RenderResult:
        """The frame with the per-pixel primitive index as well (tests, picking)."""
        rgb, depth, code = self._render(primitives, T_world_cam)
        return RenderResult(rgb, depth, (code >> 8) - 1)

    def _render(
        self, primitives: Sequence[Primitive], T_world_cam: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        T_world_cam = np.asarray(T_world_cam, dtype=float)
        if T_world_cam.shape != (4, 4) or not np.all(np.isfinite(T_world_cam)):
            raise ValueError('T_world_cam must be a finite 4x4 matrix')
        T_cam_world = np.linalg.inv(T_world_cam)
        depth = np.full(self._shape, np.inf, dtype=_F32)
        # Per pixel: (primitive index + 1) * 256 + shade level; 0 * 256 + 255 is the background.
        code = self._code
        code.fill(SHADE_LEVELS)
        gain = _F32(SHADE_LEVELS * (1.0 - self.ambient))
        with np.errstate(invalid='ignore', divide='ignore', over='ignore'):
            for i, primitive in enumerate(primitives):
                T_cam_local = T_cam_world @ primitive.pose
                rect = screen_rectangle(
                    self.camera, T_cam_local, primitive.half_extents_m, self.near_m
                )
                if rect is None:
                    continue
                u0, u1, v0, v1, z_min_m = rect
                w = _Window(self, u0, u1, v0, v1)
                clipped = z_min_m < self.near_m  # some hits may lie before the near plane
                t, cos = self._intersect(primitive, T_cam_local, w, clipped)
                depth_window = depth[v0:v1, u0:u1]
                code_window = code[v0:v1, u0:u1]
                nearer = w.mask()
                base = (i + 1) * (SHADE_LEVELS + 1)
                if primitive.flat or cos is None:  # exactly its colour; before its face
                    biased = w.scratch()
                    np.multiply(t, _F32(1.0 - DISC_DEPTH_BIAS), out=biased)
                    np.less(biased, depth_window, out=nearer)  # NaN (no hit) is never nearer
                    np.copyto(code_window, base + SHADE_LEVELS, where=nearer)
                else:
                    np.less(t, depth_window, out=nearer)
                    np.minimum(cos, _F32(1.0), out=cos)  # rounding must not reach the next base
                    cos *= gain
                    cos += _F32(SHADE_LEVELS * self.ambient + base + 0.5)
                    np.copyto(code_window, cos, where=nearer, casting='unsafe')
                np.copyto(depth_window, t, where=nearer)
        return self._compose(primitives, code), depth, code  # code: reused, read at once

    def _compose(self, primitives: Sequence[Primitive], code: np.ndarray) -> np.ndarray:
        """Colour look-up by (primitive, shade level), packed RGBA in one uint32 per entry:
        flat colours (level 255) come out exact."""
        colours = np.array([self.background_rgb, *(p.rgb for p in primitives)], dtype=float)
        levels = np.arange(SHADE_LEVELS + 1) / SHADE_LEVELS
        lut = np.zeros((len(colours), SHADE_LEVELS + 1, 4), dtype=np.uint8)
        lut[:, :, :3] = np.rint(colours[:, None, :] * levels[None, :, None])
        lut[:, :, 3] = 255
        rgba = np.take(lut.reshape(-1, 4).view(np.uint32).ravel(), code)
        return cv2.cvtColor(rgba.view(np.uint8).reshape(*code.shape, 4), cv2.COLOR_RGBA2RGB)

    def _intersect(
        self, primitive: Primitive, T_cam_local: np.ndarray, w: _Window, clipped: bool
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Depth of the first hit at or beyond the near plane (NaN: none) and |cos| of the
        angle between the ray and the surface normal there (None for flat primitives)."""
        R, p = T_cam_local[:3, :3], T_cam_local[:3, 3]
        kind = primitive.kind
        if kind == 'sphere':
            return self._sphere(w, p, primitive.dims[0], clipped)
        if kind == 'box':
            return self._box(w, R, p, 0.5 * np.asarray(primitive.dims), clipped)
        if kind == 'capsule':
            return self._capsule(w, R[:, 2], p, *primitive.dims, clipped)
        return self._disc(w, R, p, primitive.dims[0]), None

    def _pick_root(self, w: _Window, t_near: np.ndarray, t_far: np.ndarray) -> None:
        """In place: the far root where the near one is before the near plane (the surface
        crosses it, or the camera is inside); NaN where neither is at or beyond it."""
        before = w.mask()
        np.greater_equal(t_near, _F32(self.near_m), out=before)
        np.logical_not(before, out=before)
        np.copyto(t_near, t_far, where=before)
        np.less(t_near, _F32(self.near_m), out=before)
        np.copyto(t_near, np.nan, where=before)

    def _sphere(
        self, w: _Window, centre: np.ndarray, radius_m: float, clipped: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """|t d - c| = r: t = (d.c -+ sqrt(|d|^2 r^2 - |d x c|^2)) / |d|^2."""
        dc = w.dot(centre)
        root = w.cross_sq(centre)
        t = w.scratch()
        np.multiply(w.dd, _F32(radius_m * radius_m), out=t)
        np.subtract(t, root, out=root)
        np.sqrt(root, out=root)  # NaN where the ray misses
        np.subtract(dc, root, out=t)
        t *= w.inv_dd
        if clipped:
            far = w.scratch()
            np.add(dc, root, out=far)
            far *= w.inv_dd
            self._pick_root(w, t, far)
        cos = root
        np.multiply(t, w.dd, out=cos)  # |d|^2 t - d.c = d . (hit - c) = r |d| cos
        cos -= dc
        np.abs(cos, out=cos)
        cos *= w.inv_norm
        cos *= _F32(1.0 / radius_m)
        return t, cos

    def _box(
        self, w: _Window, R: np.ndarray, centre: np.ndarray, half_m: np.ndarray, clipped: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """Slab test: the ray's interval inside each pair of faces, intersected. fmax/fmin skip
        the NaN of a ray parallel to a slab through its origin (0 * inf)."""
        origin = -(R.T @ centre)  # the camera centre in the box frame
        t_enter, t_exit, inv = w.scratch(), w.scratch(), w.scratch()
        entries, slopes = [], []
        for i in range(3):
            dl = w.dot(R[:, i])  # the ray direction along box axis i
            near_i = w.scratch()
            far_i = t_exit if i == 0 else w.scratch()
            np.reciprocal(dl, out=inv)
            np.multiply(inv, _F32(-origin[i]), out=far_i)  # the middle of the interval
            np.abs(inv, out=inv)
            inv *= _F32(half_m[i])  # its half-length
            np.subtract(far_i, inv, out=near_i)
            far_i += inv
            np.abs(dl, out=dl)
            entries.append(near_i)
            slopes.append(dl)
            if i == 1:
                np.fmax(entries[0], near_i, out=t_enter)
            elif i == 2:
                np.fmax(t_enter, near_i, out=t_enter)
            if i > 0:
                np.fmin(t_exit, far_i, out=t_exit)
        cos = slopes[2]  # |cos| = |d_l . n| / |d| on the entry face
        on_face = w.mask()
        np.equal(entries[1], t_enter, out=on_face)
        np.copyto(cos, slopes[1], where=on_face)
        np.equal(entries[0], t_enter, out=on_face)
        np.copyto(cos, slopes[0], where=on_face)
        cos *= w.inv_norm
        np.greater(t_enter, t_exit, out=on_face)  # the slabs do not overlap: a miss
        t = t_enter
        if clipped:
            self._pick_root(w, t, t_exit)
        np.copyto(t, np.nan, where=on_face)
        return t, cos

    def _capsule(
        self,
        w: _Window,
        axis: np.ndarray,
        centre: np.ndarray,
        radius_m: float,
        length_m: float,
        clipped: bool,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The cylinder side within the axis segment, then the two end spheres (the union's
        first hit is the least of its parts' first hits)."""
        half_m = 0.5 * length_m
        along = float(centre @ axis)
        perp = centre - along * axis  # the centre's offset from the axis line through the eye
        du = w.dot(axis)
        big_a = w.scratch()  # |d_perp|^2 = |d|^2 - (d . axis)^2
        np.multiply(du, du, out=big_a)
        np.subtract(w.dd, big_a, out=big_a)
        b_half = w.dot(perp)  # d_perp . perp
        px, py, pz = perp.tolist()
        ax, ay, az = axis.tolist()
        # (d x perp) . axis = d . (perp x axis): |d_perp x perp| with a sign
        root = w.dot((py * az - pz * ay, pz * ax - px * az, px * ay - py * ax))
        root *= root
        t = w.scratch()
        np.multiply(big_a, _F32(radius_m * radius_m), out=t)
        np.subtract(t, root, out=root)
        np.sqrt(root, out=root)
        inv_a = w.scratch()
        np.reciprocal(big_a, out=inv_a)
        np.subtract(b_half, root, out=t)
        t *= inv_a
        if clipped:
            far = w.scratch()
            np.add(b_half, root, out=far)
            far *= inv_a
            self._pick_root(w, t, far)
        s = root  # the hit's coordinate along the axis, from the centre
        np.multiply(t, du, out=s)
        s -= _F32(along)
        np.abs(s, out=s)
        outside = w.mask()
        np.greater(s, _F32(half_m), out=outside)
        np.copyto(t, np.nan, where=outside)
        cos = inv_a
        np.multiply(t, big_a, out=cos)
        cos -= b_half
        np.abs(cos, out=cos)
        cos *= w.inv_norm
        cos *= _F32(1.0 / radius_m)
        for sign in (-1.0, 1.0):
            mark = w.mark()
            t_end, cos_end = self._sphere(w, centre + sign * half_m * axis, radius_m, clipped)
            nearer, hit = w.mask(), w.mask()
            np.greater_equal(t_end, t, out=nearer)
            np.logical_not(nearer, out=nearer)  # the side missed (NaN) or the end is nearer
            np.greater_equal(t_end, 0.0, out=hit)
            nearer &= hit
            np.copyto(t, t_end, where=nearer)
            np.copyto(cos, cos_end, where=nearer)
            w.release(mark)
        return t, cos

    def _disc(self, w: _Window, R: np.ndarray, centre: np.ndarray, radius_m: float) -> np.ndarray:
        """The disc's plane, t = (n . c) / (n . d), kept within the radius."""
        t = w.dot(R[:, 2])
        np.reciprocal(t, out=t)
        t *= _F32(R[:, 2] @ centre)
        x = w.dot(R[:, 0])
        x *= t
        x -= _F32(R[:, 0] @ centre)
        y = w.dot(R[:, 1])
        y *= t
        y -= _F32(R[:, 1] @ centre)
        x *= x
        y *= y
        x += y
        miss, before = w.mask(), w.mask()
        np.greater(x, _F32(radius_m * radius_m), out=miss)
        np.less(t, _F32(self.near_m), out=before)
        miss |= before
        np.copyto(t, np.nan, where=miss)
        return t
