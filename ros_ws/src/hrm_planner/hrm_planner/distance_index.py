"""Arm-to-obstacle distance indices: the paper's pre-selected minimum distance H_dmin (sec. 2.4),
the brute-force all-pairs reference and the "traditional" marker-point index it is compared with.

Input per query: the 8 segment capsules in world coordinates, `p_a_m (8, 3)` and `p_b_m (8, 3)`
(segment k joins frame k to frame k+1, radius radii_m[k]; a zero-length segment is a sphere),
and the time t_s for the obstacle poses. Segment 0 (the base column) never moves and is excluded.
Clearance is coal's signed surface distance (negative = penetration). A pair is reported when its
clearance is below the threshold; with none, the arm is "safe" (h_dmin_m = inf). A sphere
obstacle's clearance and witness points follow in closed form from the distance of its center to
the segment axis, which the pre-selected index computes for its cull anyway: it skips coal there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from operator import itemgetter
from typing import NamedTuple

import coal
import numpy as np

from hrm_planner.geometry_errors import DistanceIndexError
from hrm_planner.obstacles import Obstacle, ObstacleSet
from hrm_planner.robot import N_SEGMENTS
from hrm_planner.scenario import ObstacleSpec

FIRST_MOVING_SEGMENT = 1
Obstacles = ObstacleSet | Sequence[ObstacleSpec | Obstacle]
_NORMAL_UNIT_TOLERANCE = 1e-6


class ClosestPair(NamedTuple):
    """The closest points of one (segment, obstacle) pair, world frame."""

    segment_index: int  # 1..7
    obstacle_index: int
    clearance_m: float  # signed surface distance, negative = penetration
    point_on_segment_m: np.ndarray  # (3,) on the segment capsule surface
    point_on_obstacle_m: np.ndarray  # (3,) on the obstacle surface
    normal: np.ndarray  # (3,) unit, from the obstacle toward the segment (clearance grows)


@dataclass(frozen=True)
class DistanceReport:
    """Result of one query: every pair under the threshold, closest first."""

    pairs: tuple[ClosestPair, ...]
    h_dmin_m: float  # smallest clearance among `pairs`, math.inf when none
    safe: bool  # no pair under the threshold: the controller uses the plain pseudo-inverse
    narrowphase_calls: int  # exact distances computed (coal, or closed form for spheres)
    candidates: int  # (segment, obstacle) pairs the broadphase kept (>= narrowphase_calls)
    # smallest clearance among the pairs computed exactly, above the threshold too: the true
    # minimum for BruteForce (and its logging use), an upper bound on it for the others
    min_clearance_m: float = math.inf

    @property
    def closest(self) -> ClosestPair | None:
        """The pair achieving h_dmin_m, None when safe."""
        return self.pairs[0] if self.pairs else None


# Reports list pairs closest first, ties by (segment, obstacle): (clearance_m, segment, obstacle).
_PAIR_ORDER = itemgetter(2, 0, 1)


def _obstacle_set(obstacles: Obstacles) -> ObstacleSet:
    return obstacles if isinstance(obstacles, ObstacleSet) else ObstacleSet(obstacles)


def _distance_request() -> coal.DistanceRequest:
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    return request


def segment_frame(p_a_m: np.ndarray, p_b_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """world_R_segment (3, 3), center (3,) and half length of the segment capsule frame.

    Origin at the capsule center, z along p_a -> p_b; x, y a right-handed completion (identity
    rotation for a zero-length segment, a sphere). Plain float arithmetic: called per query.
    """
    ax, ay, az = p_a_m.tolist()
    bx, by, bz = p_b_m.tolist()
    center = np.array([0.5 * (ax + bx), 0.5 * (ay + by), 0.5 * (az + bz)])
    dx, dy, dz = bx - ax, by - ay, bz - az
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    if length == 0.0:
        return np.eye(3), center, 0.0
    z0, z1, z2 = dx / length, dy / length, dz / length
    # x = normalize(helper x z), the helper being the world axis least aligned with z
    if abs(z0) < 0.9:  # helper e_x: e_x x z = (0, -z2, z1)
        x0, x1, x2 = 0.0, -z2, z1
    else:  # helper e_y: e_y x z = (z2, 0, -z0)
        x0, x1, x2 = z2, 0.0, -z0
    norm = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    x0, x1, x2 = x0 / norm, x1 / norm, x2 / norm
    y0, y1, y2 = z1 * x2 - z2 * x1, z2 * x0 - z0 * x2, z0 * x1 - z1 * x0
    rotation = np.array([[x0, y0, z0], [x1, y1, z1], [x2, y2, z2]])
    return rotation, center, 0.5 * length


def _flipped_unit(coal_normal: np.ndarray) -> np.ndarray | None:
    """coal's normal (segment -> obstacle) negated, when it is a finite unit vector; else None."""
    nx, ny, nz = coal_normal.tolist()
    if abs(math.sqrt(nx * nx + ny * ny + nz * nz) - 1.0) < _NORMAL_UNIT_TOLERANCE:
        return -coal_normal
    return None


def _fallback_normal(
    axis_point_minus_obstacle_point: np.ndarray, obstacle_center_to_segment: np.ndarray
) -> np.ndarray:
    """Closest axis point minus the obstacle witness point (deep penetration, zero distance);
    else the obstacle-center-to-segment direction; else +x."""
    for direction in (axis_point_minus_obstacle_point, obstacle_center_to_segment):
        norm = math.sqrt(float(direction @ direction))
        if norm > 1e-12 and math.isfinite(norm):
            return direction / norm
    return np.array([1.0, 0.0, 0.0])


class _IndexBase:
    """Shared construction and argument checks of the three indices."""

    def __init__(self, radii_m: Sequence[float], obstacles: Obstacles, threshold_m: float) -> None:
        radii = np.array(radii_m, dtype=float)
        if radii.shape != (N_SEGMENTS,) or not np.all(np.isfinite(radii)) or np.any(radii < 0):
            raise DistanceIndexError(
                'radii_m', f'needs {N_SEGMENTS} finite radii >= 0, got {radii}'
            )
        if not math.isfinite(threshold_m) or threshold_m < 0.0:
            raise DistanceIndexError('threshold_m', f'must be finite and >= 0, got {threshold_m}')
        self.radii_m = radii
        self.radii_m.setflags(write=False)
        self.threshold_m = float(threshold_m)
        self.obstacles = _obstacle_set(obstacles)
        self._request = _distance_request()
        self._result = coal.DistanceResult()
        self._identity = coal.Transform3s()
        self._safe = DistanceReport((), math.inf, True, 0, 0)

    def _check_points(self, p_a_m: np.ndarray, p_b_m: np.ndarray) -> None:
        if p_a_m.shape != (N_SEGMENTS, 3) or p_b_m.shape != (N_SEGMENTS, 3):
            raise DistanceIndexError(
                'p_a_m/p_b_m', f'need shape ({N_SEGMENTS}, 3), got {p_a_m.shape}/{p_b_m.shape}'
            )

    def _report(
        self, pairs: list[ClosestPair], calls: int, candidates: int, least: float = math.inf
    ) -> DistanceReport:
        """Report the pairs under the threshold; `least` bounds the clearance of pairs left out."""
        if not pairs:
            return DistanceReport((), math.inf, True, calls, candidates, least)
        below = sorted((p for p in pairs if p.clearance_m < self.threshold_m), key=_PAIR_ORDER)
        least = min(least, min((p.clearance_m for p in pairs), default=math.inf))
        if not below:
            return DistanceReport((), math.inf, True, calls, candidates, least)
        return DistanceReport(tuple(below), below[0].clearance_m, False, calls, candidates, least)


class PreselectedDistanceIndex(_IndexBase):
    """H_dmin: inflated segment AABBs cull safe pairs, then each survivor's obstacle bounding
    sphere against the segment capsule (a few float operations, cheaper than a coal call);
    exact distances only for the pairs left: closed form for spheres (their bounding sphere is
    the shape), coal in segment frames for the others. Witness points and normals only for
    pairs under the threshold: the others only bound `min_clearance_m`."""

    def __init__(self, radii_m: Sequence[float], obstacles: Obstacles, threshold_m: float) -> None:
        super().__init__(radii_m, obstacles, threshold_m)
        moving = self.radii_m[FIRST_MOVING_SEGMENT:]
        self._inflation_m = (moving + self.threshold_m)[:, None]  # (7, 1)
        # per segment (0..7) and obstacle: pairs whose segment axis is at least this far from the
        # obstacle's frame origin cannot be under the threshold
        self._sphere_reach_m = (
            self.radii_m[:, None] + self.threshold_m + self.obstacles.bounding_radii_m[None, :]
        ).tolist()
        self._capsules = [coal.Capsule(float(r), 0.0) for r in self.radii_m]
        self._world_T_segment = coal.Transform3s()
        self._geometries = [o.geometry for o in self.obstacles.obstacles]
        # sphere radius [m] per obstacle, None for the shapes coal measures
        self._sphere_radii_m = [
            o.spec.radius_m if o.spec.shape == 'sphere' else None for o in self.obstacles.obstacles
        ]
        self._segment_radii_m = self.radii_m.tolist()
        self._world_T_obstacle = [o.transform_at(0.0) for o in self.obstacles.obstacles]
        self._moving = [o.is_moving for o in self.obstacles.obstacles]

    def query(self, p_a_m: np.ndarray, p_b_m: np.ndarray, t_s: float) -> DistanceReport:
        """Pairs under the threshold at time t; safe when the broadphase leaves none."""
        self._check_points(p_a_m, p_b_m)
        if not self._geometries:
            return self._safe
        a = p_a_m[FIRST_MOVING_SEGMENT:]
        b = p_b_m[FIRST_MOVING_SEGMENT:]
        lower = np.minimum(a, b)
        lower -= self._inflation_m
        upper = np.maximum(a, b)
        upper += self._inflation_m
        rows, obstacles = self.obstacles.candidate_pairs(lower, upper, t_s)
        candidates = rows.size
        if candidates == 0:
            return self._safe
        centers = self.obstacles.centers_at(t_s)  # (n, 3)
        starts, ends = p_a_m.tolist(), p_b_m.tolist()
        reach_m = self._sphere_reach_m  # bounding radius + segment radius + threshold, (8, n)
        threshold = self.threshold_m
        world_T_segment, result = self._world_T_segment, self._result
        least = math.inf
        pairs: list[ClosestPair] = []
        calls = 0
        frame_segment = -1
        for s, j, center in zip(
            (rows + FIRST_MOVING_SEGMENT).tolist(),
            obstacles.tolist(),
            centers[obstacles].tolist(),
            strict=True,
        ):
            offset = _axis_offset(starts[s], ends[s], center)
            if offset[4] >= reach_m[s][j]:
                continue  # the bounding sphere is a threshold away: so is the obstacle
            calls += 1
            sphere_radius_m = self._sphere_radii_m[j]
            if sphere_radius_m is not None:
                clearance = offset[4] - self._segment_radii_m[s] - sphere_radius_m
                if clearance >= threshold:
                    least = min(least, clearance)
                else:
                    pairs.append(
                        self._sphere_pair(
                            s, j, clearance, offset, starts[s], ends[s], center, sphere_radius_m
                        )
                    )
                continue
            if s != frame_segment:
                frame_segment = s
                rotation, segment_center, half_length = segment_frame(p_a_m[s], p_b_m[s])
                world_T_segment.setRotation(rotation)
                world_T_segment.setTranslation(segment_center)
                capsule = self._capsules[s]
                if capsule.halfLength != half_length:
                    capsule.halfLength = half_length
            world_T_obstacle = self._world_T_obstacle[j]
            if self._moving[j]:
                world_T_obstacle.setTranslation(centers[j])
            segment_T_obstacle = world_T_segment.inverseTimes(world_T_obstacle)
            result.clear()
            clearance = coal.distance(
                capsule,
                self._identity,
                self._geometries[j],
                segment_T_obstacle,
                self._request,
                result,
            )
            if clearance >= threshold:
                least = min(least, clearance)
                continue
            p_obstacle = result.getNearestPoint2()  # segment frame
            normal = _flipped_unit(result.normal)  # segment frame, obstacle -> segment
            if normal is None:
                axis_point = np.array(
                    [0.0, 0.0, min(max(p_obstacle[2], -half_length), half_length)]
                )
                normal = _fallback_normal(
                    axis_point - p_obstacle, -segment_T_obstacle.getTranslation()
                )
            pairs.append(
                ClosestPair(
                    s,
                    j,
                    float(clearance),
                    world_T_segment.transform(result.getNearestPoint1()),
                    world_T_segment.transform(p_obstacle),
                    rotation @ normal,
                )
            )
        if not pairs:
            return DistanceReport((), math.inf, True, calls, candidates, least)
        pairs.sort(key=_PAIR_ORDER)
        closest_m = pairs[0].clearance_m
        return DistanceReport(
            tuple(pairs), closest_m, False, calls, candidates, min(least, closest_m)
        )

    def _sphere_pair(
        self,
        s: int,
        j: int,
        clearance_m: float,
        offset: tuple[float, float, float, float, float],
        start: list[float],
        end: list[float],
        center: list[float],
        sphere_radius_m: float,
    ) -> ClosestPair:
        """Segment s and sphere j in closed form: the normal runs from the sphere center to the
        closest axis point (coal's choice: the segment frame's x axis when they coincide), the
        witness points are a radius from each along it."""
        u, ex, ey, ez, distance = offset
        if distance > 0.0:
            nx, ny, nz = -ex / distance, -ey / distance, -ez / distance
        else:
            rotation = segment_frame(np.array(start), np.array(end))[0]
            nx, ny, nz = rotation[:, 0].tolist()
        ax, ay, az = start
        px, py, pz = ax + u * (end[0] - ax), ay + u * (end[1] - ay), az + u * (end[2] - az)
        r = self._segment_radii_m[s]
        cx, cy, cz = center
        return ClosestPair(
            s,
            j,
            clearance_m,
            np.array([px - r * nx, py - r * ny, pz - r * nz]),
            np.array(
                [cx + sphere_radius_m * nx, cy + sphere_radius_m * ny, cz + sphere_radius_m * nz]
            ),
            np.array([nx, ny, nz]),
        )


class BruteForceDistanceIndex(_IndexBase):
    """Every moving segment against every obstacle, exact, in world coordinates: the reference."""

    def __init__(self, radii_m: Sequence[float], obstacles: Obstacles, threshold_m: float) -> None:
        super().__init__(radii_m, obstacles, threshold_m)
        self._capsules = [coal.Capsule(float(r), 0.0) for r in self.radii_m]

    def all_pairs(self, p_a_m: np.ndarray, p_b_m: np.ndarray, t_s: float) -> list[ClosestPair]:
        """Every (moving segment, obstacle) pair, closest first, whatever its clearance."""
        self._check_points(p_a_m, p_b_m)
        transforms = [o.transform_at(t_s) for o in self.obstacles.obstacles]
        pairs = []
        for s in range(FIRST_MOVING_SEGMENT, N_SEGMENTS):
            rotation, center, half_length = segment_frame(p_a_m[s], p_b_m[s])
            capsule = self._capsules[s]
            capsule.halfLength = half_length
            segment_pose = coal.Transform3s(rotation, center)
            axis_a, axis = p_a_m[s], p_b_m[s] - p_a_m[s]
            for j, (obstacle, pose) in enumerate(
                zip(self.obstacles.obstacles, transforms, strict=True)
            ):
                result = self._result
                result.clear()
                clearance = coal.distance(
                    capsule, segment_pose, obstacle.geometry, pose, self._request, result
                )
                p_obstacle = result.getNearestPoint2()
                normal = _flipped_unit(result.normal)
                if normal is None:
                    axis_point = axis_a + axis * _segment_parameter(axis_a, axis, p_obstacle)
                    normal = _fallback_normal(
                        axis_point - p_obstacle, center - pose.getTranslation()
                    )
                pairs.append(
                    ClosestPair(
                        s, j, float(clearance), result.getNearestPoint1(), p_obstacle, normal
                    )
                )
        pairs.sort(key=_PAIR_ORDER)
        return pairs

    def query(self, p_a_m: np.ndarray, p_b_m: np.ndarray, t_s: float) -> DistanceReport:
        """Pairs under the threshold at time t, from all pairs computed exactly."""
        pairs = self.all_pairs(p_a_m, p_b_m, t_s)
        return self._report(pairs, len(pairs), len(pairs))

    def min_clearance_m(self, p_a_m: np.ndarray, p_b_m: np.ndarray, t_s: float) -> float:
        """True minimum clearance over all pairs (inf without obstacles), above threshold too."""
        pairs = self.all_pairs(p_a_m, p_b_m, t_s)
        return pairs[0].clearance_m if pairs else math.inf


def _axis_offset(
    start: list[float], end: list[float], point: list[float]
) -> tuple[float, float, float, float, float]:
    """(u, ex, ey, ez, |e|): the point start + u (end - start), u in [0, 1], of the segment
    closest to `point`, and the offset e [m] from it to the point; plain float arithmetic."""
    ax, ay, az = start
    dx, dy, dz = end[0] - ax, end[1] - ay, end[2] - az
    ox, oy, oz = point[0] - ax, point[1] - ay, point[2] - az
    length_sq = dx * dx + dy * dy + dz * dz
    u = (ox * dx + oy * dy + oz * dz) / length_sq if length_sq > 0.0 else 0.0
    u = min(max(u, 0.0), 1.0)
    ox, oy, oz = ox - u * dx, oy - u * dy, oz - u * dz
    return u, ox, oy, oz, math.sqrt(ox * ox + oy * oy + oz * oz)


def _segment_parameter(start: np.ndarray, axis: np.ndarray, point: np.ndarray) -> float:
    """Parameter in [0, 1] of the point of segment start + u * axis closest to `point`."""
    length_sq = float(axis @ axis)
    if length_sq == 0.0:
        return 0.0
    return min(max(float((point - start) @ axis) / length_sq, 0.0), 1.0)


class MarkerPointDistanceIndex(_IndexBase):
    """The "traditional" index: spheres of the segment radius at marker points along each segment,
    every marker against every obstacle (no pre-selection). Never below the true clearance, and
    above it by at most half the marker spacing."""

    def __init__(
        self,
        radii_m: Sequence[float],
        obstacles: Obstacles,
        threshold_m: float,
        markers_per_segment: int = 10,
    ) -> None:
        super().__init__(radii_m, obstacles, threshold_m)
        if (
            isinstance(markers_per_segment, bool)
            or not isinstance(markers_per_segment, int)
            or (markers_per_segment < 1)
        ):
            raise DistanceIndexError(
                'markers_per_segment', f'must be an integer >= 1, got {markers_per_segment!r}'
            )
        self.markers_per_segment = markers_per_segment
        self._fractions = (
            np.linspace(0.0, 1.0, markers_per_segment)
            if markers_per_segment > 1
            else np.array([0.5])
        )
        self._spheres = [coal.Sphere(float(r)) for r in self.radii_m]
        self._marker_pose = coal.Transform3s()

    def query(self, p_a_m: np.ndarray, p_b_m: np.ndarray, t_s: float) -> DistanceReport:
        """Per pair the closest marker sphere; pairs under the threshold reported."""
        self._check_points(p_a_m, p_b_m)
        transforms = [o.transform_at(t_s) for o in self.obstacles.obstacles]
        pairs: list[ClosestPair] = []
        calls = 0
        result = self._result
        for s in range(FIRST_MOVING_SEGMENT, N_SEGMENTS):
            markers = p_a_m[s] + self._fractions[:, None] * (p_b_m[s] - p_a_m[s])  # (m, 3)
            sphere = self._spheres[s]
            for j, (obstacle, pose) in enumerate(
                zip(self.obstacles.obstacles, transforms, strict=True)
            ):
                best: ClosestPair | None = None
                for marker in markers:
                    self._marker_pose.setTranslation(marker)
                    result.clear()
                    clearance = coal.distance(
                        sphere, self._marker_pose, obstacle.geometry, pose, self._request, result
                    )
                    calls += 1
                    if best is None or clearance < best.clearance_m:
                        p_obstacle = result.getNearestPoint2()
                        normal = _flipped_unit(result.normal)
                        if normal is None:
                            normal = _fallback_normal(
                                marker - p_obstacle, marker - pose.getTranslation()
                            )
                        best = ClosestPair(
                            s, j, float(clearance), result.getNearestPoint1(), p_obstacle, normal
                        )
                if best is not None:
                    pairs.append(best)
        return self._report(pairs, calls, len(pairs))
