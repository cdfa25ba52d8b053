"""Seeded hard scenes, each certified feasible by a witness trajectory, and a bench of our
planner on them.

Run: `python bench/hard_scenes.py KIND SEED` prints one scene as YAML;
`nice -n 10 python bench/hard_scenes.py --evaluate N [--budget-cpu-s S]` runs our planner on N
scenes per kind (seeds from EVALUATE_SEED_BASE, two worker processes, at most S CPU seconds of
planning per scene) and prints markdown tables.

bench/scene_generator.py puts obstacles near the straight motion, which a reactive controller can
mostly pass. The kinds here are built to defeat the straight motion:
- `clutter`: 6-12 obstacles on and around the straight joint-space motion (7 free joints, or the
  air-bearing table for a third of the seeds);
- `narrow` (7 free joints): a wall of two boxes between the start and the target tool positions,
  the slit between them only GAP_SLACK_M wider than the widest segment that has to pass plus
  twice the safety threshold; the straight motion hits the wall, and the witness must reach
  through the slit (a scene whose witness went around the wall is re-drawn: the passage must
  matter);
- `elbow_flip` (table): start and target on opposite elbow branches of the planar 3-link arm,
  the straight joint motion and the straight tool line both blocked;
- `moving`: 1-3 obstacles crossing the straight motion (timed at the speed limit) where the arm is
  at that moment, at up to MAX_OBSTACLE_SPEED_M_S, plus 0-2 static ones.
A drawn scene is kept only when bench/witness_planner.py finds a trajectory that
`check_trajectory` accepts; otherwise it is discarded (counted) and re-drawn. Whether a planner
under test solves a scene never decides whether it is kept. Every random number comes from
`default_rng([seed, kind index])` (the witness search of draw d from `[seed, kind index, d]`).
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import signal
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import coal
import numpy as np
import yaml
from bench_common import markdown_table
from witness_planner import SceneGeometry, Witness, WitnessSettings, find_witness

from hrm_planner.obstacles import rotation_from_rpy
from hrm_planner.robot import default_robot_spec
from hrm_planner.runner import run_scenario
from hrm_planner.scenario import Scenario, parse_scenario
from hrm_planner.trajectory_check import check_trajectory

KINDS = ('clutter', 'narrow', 'elbow_flip', 'moving')
MAX_DRAWS = 40  # drafts per (kind, seed) before giving up (most fail cheaply, by construction)
THRESHOLD_M = 0.05  # safety threshold of every scene
ENDPOINT_CLEARANCE_M = THRESHOLD_M  # start and target keep at least this (at every time)
GAP_SLACK_M = (0.01, 0.03)  # narrow: gap - (2 * widest distal radius + 2 * threshold)
MAX_OBSTACLE_SPEED_M_S = 0.02
CLUTTER_COUNT = (6, 12)
WALL_WIDTH_M = 3.0  # narrow: each wall box, across the slit; with the slit's length the wall
WALL_SLIT_M = 6.0  # spans about the arm's reach (2.96 m): a witness going around is discarded
EVALUATE_SEED_BASE = 1000
MAX_WORKERS = 2
PLANNING_BUDGET_CPU_S = 45.0  # per scene, CPU time: a loaded host does not cut runs short
_DEFAULT_ROBOT = default_robot_spec().to_dict()


@dataclass(frozen=True)
class ArmMode:
    """Which joints move and how fast: the free 7-DOF arm or the air-bearing table."""

    label: str
    locked_deg: dict[int, float]
    limits_deg: dict[int, tuple[float, float]]
    speed_deg_s: float
    draw_deg: dict[int, tuple[float, float]]  # where free joints are drawn (inside the limits)


# 7 free joints at 5 deg/s as bench/scene_generator.py; the table at 4 deg/s, not the rig's 2:
# our planner's cost grows with simulated time, and the geometry is what these scenes test
FREE = ArmMode('7dof', {}, {}, 5.0, {j: (-150.0, 150.0) for j in range(1, 8)})
TABLE = ArmMode(
    'table',
    {1: 0.0, 2: -180.0, 6: 0.0, 7: 90.0},
    {3: (-165.0, -90.0), 4: (-120.0, 120.0), 5: (20.0, 165.0)},
    4.0,
    {3: (-160.0, -95.0), 4: (-110.0, 110.0), 5: (25.0, 160.0)},
)


class NoSceneError(RuntimeError):
    """No draft of a (kind, seed) got a witness within MAX_DRAWS drafts; `searched` of them
    were complete scenes whose witness search failed."""

    def __init__(self, kind: str, seed: int, searched: int) -> None:
        super().__init__(
            f'no certified {kind} scene for seed {seed} in {MAX_DRAWS} drafts '
            f'({searched} complete scenes without a witness)'
        )
        self.kind, self.seed, self.searched = kind, seed, searched


def _configuration_deg(arm: ArmMode, rng: np.random.Generator) -> np.ndarray:
    q = np.array([arm.locked_deg.get(j, 0.0) for j in range(1, 8)])
    for j, (lo, hi) in arm.draw_deg.items():
        q[j - 1] = rng.uniform(lo, hi)
    return q


def _pair_deg(arm: ArmMode, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Start and target: 7-DOF as scene_generator draws them, table ones at least 30 deg apart."""
    while True:
        q_start = _configuration_deg(arm, rng)
        if arm is FREE:
            return q_start, q_start + rng.uniform(-90.0, 90.0, 7)
        q_target = _configuration_deg(arm, rng)
        if np.max(np.abs(q_target - q_start)) >= 30.0:
            return q_start, q_target


def _base(
    kind: str,
    seed: int,
    arm: ArmMode,
    q_start_deg: np.ndarray,
    q_target_deg: np.ndarray,
    description: str,
) -> dict[str, Any]:
    """Scenario mapping without obstacles; the time limit is 3x the lower bound plus 30 s."""
    q_start = [arm.locked_deg.get(j + 1, round(float(v), 3)) for j, v in enumerate(q_start_deg)]
    q_target = [arm.locked_deg.get(j + 1, round(float(v), 3)) for j, v in enumerate(q_target_deg)]
    lower_bound_s = max(abs(a - b) for a, b in zip(q_start, q_target, strict=True)) / (
        arm.speed_deg_s
    )
    mapping: dict[str, Any] = {
        'name': f'hard_{kind}_{seed}',
        'description': f'{description} ({arm.label}; bench/hard_scenes.py {kind} {seed})',
    }
    if arm.locked_deg:
        mapping['locked_joints_deg'] = dict(arm.locked_deg)
    mapping['q_initial_deg'] = q_start
    mapping['q_target_deg'] = q_target
    if arm.limits_deg:
        mapping['joint_limits_deg'] = {j: list(v) for j, v in arm.limits_deg.items()}
    mapping.update(
        {
            'max_joint_speed_deg_s': arm.speed_deg_s,
            'goal_tolerance_m': 0.01,
            'goal_joint_tolerance_deg': 0.5,
            'safety_threshold_m': THRESHOLD_M,
            'time_limit_s': float(min(300, math.ceil(3.0 * lower_bound_s + 30.0))),
            'obstacles': [],
        }
    )
    return mapping


def _geometry(mapping: dict[str, Any]) -> tuple[Scenario, SceneGeometry]:
    """The parsed scenario and its geometry; the default arm is passed in as a block, which
    parses alike without reading its YAML file again (generation parses thousands of drafts)."""
    scenario = parse_scenario({'robot': _DEFAULT_ROBOT, **mapping})
    return scenario, SceneGeometry(scenario, THRESHOLD_M)


def _rounded(values: np.ndarray, digits: int = 4) -> list[float]:
    return [round(float(v), digits) for v in values]


def _obstacle(rng: np.random.Generator, center_m: np.ndarray, scale: float) -> dict[str, Any]:
    """A sphere, box or capsule about `center_m`; `scale` multiplies the sizes."""
    shape = ('sphere', 'box', 'capsule')[int(rng.integers(3))]
    position = _rounded(center_m)
    if shape == 'sphere':
        return {
            'shape': 'sphere',
            'radius_m': round(scale * float(rng.uniform(0.05, 0.1)), 3),
            'position_m': position,
        }
    rpy = _rounded(rng.uniform(-90.0, 90.0, 3), 1)
    if shape == 'box':
        return {
            'shape': 'box',
            'size_m': _rounded(scale * rng.uniform(0.08, 0.18, 3), 3),
            'position_m': position,
            'rpy_deg': rpy,
        }
    return {
        'shape': 'capsule',
        'radius_m': round(scale * float(rng.uniform(0.03, 0.06)), 3),
        'length_m': round(scale * float(rng.uniform(0.1, 0.25)), 3),
        'position_m': position,
        'rpy_deg': rpy,
    }


def _segment_point_m(
    geometry: SceneGeometry, q_rad: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """A random point on one of the segments 3..7 (upper arm to tool) at q."""
    points = geometry.frame_points_m(q_rad[None])[0]
    k = int(rng.integers(3, 8))
    return points[k] + rng.uniform() * (points[k + 1] - points[k])


def _endpoints_clear(
    mapping: dict[str, Any], obstacle: dict[str, Any], also_rad: tuple[np.ndarray, ...] = ()
) -> bool:
    """Whether start, target (and the configurations `also_rad`) keep ENDPOINT_CLEARANCE_M from
    the obstacle over the whole time limit (a moving one followed in 0.5 s steps: <= 1 cm)."""
    scenario, geometry = _geometry({**mapping, 'obstacles': [obstacle]})
    moving = any(v != 0.0 for v in obstacle.get('velocity_m_s', [0.0]))
    times = np.arange(0.0, scenario.time_limit_s + 0.5, 0.5) if moving else np.zeros(1)
    for q in (scenario.q_initial_rad, scenario.q_target_rad, *also_rad):
        clearance = geometry.clearance_m(np.repeat(q[None], times.size, axis=0), times)
        if float(clearance.min()) < ENDPOINT_CLEARANCE_M:
            return False
    return True


def straight_line(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The straight joint-space motion at the speed limit, sampled every 0.05 s: (t_s, q_rad)."""
    travel_rad = float(np.max(np.abs(scenario.q_target_rad - scenario.q_initial_rad)))
    duration_s = travel_rad / scenario.max_joint_speed_rad_s
    t = np.linspace(0.0, duration_s, max(2, math.ceil(duration_s / 0.05) + 1))
    f = (t / duration_s)[:, None]
    return t, scenario.q_initial_rad + f * (scenario.q_target_rad - scenario.q_initial_rad)


def _line_collides(mapping: dict[str, Any]) -> bool:
    """Whether the straight joint motion, timed at the speed limit, hits an obstacle (checked
    every 0.05 s, i.e. every 0.25 deg at most)."""
    scenario, geometry = _geometry(mapping)
    t, q = straight_line(scenario)
    return bool(np.min(geometry.clearance_m(q, t, 0.0)) < 0.0)


def _place(
    mapping: dict[str, Any],
    count: int,
    draw: Callable[[], dict[str, Any]],
    accept: Callable[[dict[str, Any]], bool] = lambda _: True,
    also_rad: tuple[np.ndarray, ...] = (),
) -> bool:
    """Append `count` obstacles from `draw` that leave the endpoints (and `also_rad`) clear and
    pass `accept`; False when 60 tries per obstacle were not enough."""
    placed = 0
    for _ in range(60 * count):
        if placed == count:
            break
        candidate = draw()
        if _endpoints_clear(mapping, candidate, also_rad) and accept(candidate):
            mapping['obstacles'].append(candidate)
            placed += 1
    return placed == count


def _on_path(
    mapping: dict[str, Any],
    rng: np.random.Generator,
    scale: float,
    near_m: tuple[float, float] = (0.0, 0.0),
) -> Callable[[], dict[str, Any]]:
    """Obstacles on a segment of the straight joint motion (f in 0.1..0.9), moved away from it
    by a distance drawn from `near_m` (within the table's plane on the table)."""
    scenario, geometry = _geometry(mapping)
    planar = bool(scenario.locked_joints_rad)

    def draw() -> dict[str, Any]:
        f = rng.uniform(0.1, 0.9)
        q = scenario.q_initial_rad + f * (scenario.q_target_rad - scenario.q_initial_rad)
        direction = rng.normal(size=3)
        noise_m = rng.normal(0.0, 0.02, 3)
        if planar:  # stay in the table's plane
            direction[0] = noise_m[0] = 0.0
        direction /= np.linalg.norm(direction)
        point_m = _segment_point_m(geometry, q, rng) + direction * rng.uniform(*near_m)
        return _obstacle(rng, point_m + noise_m, scale)

    return draw


def _clutter(rng: np.random.Generator, kind: str, seed: int) -> dict[str, Any] | None:
    arm = TABLE if rng.uniform() < 1.0 / 3.0 else FREE
    mapping = _base(
        kind,
        seed,
        arm,
        *_pair_deg(arm, rng),
        'clutter: obstacles on and around the straight joint motion',
    )
    count = int(rng.integers(CLUTTER_COUNT[0], CLUTTER_COUNT[1] + 1))
    on = count // 2
    scale = 0.8 if arm is TABLE else 1.0
    placed = _place(mapping, on, _on_path(mapping, rng, scale)) and _place(
        mapping, count - on, _on_path(mapping, rng, scale, (0.12, 0.35))
    )
    return mapping if placed else None


@dataclass(frozen=True)
class Wall:
    """Narrow scenes: the wall of the two boxes (obstacles 0 and 1) and its slit.

    Box frame axes: x = w across the slit, y = s along the slit, z = n the wall's normal.
    """

    center_m: np.ndarray  # middle of the slit, (3,)
    w: np.ndarray  # across the slit, from box 0 to box 1
    s: np.ndarray  # along the slit
    n: np.ndarray  # wall normal, from the start side towards the target side
    gap_m: float  # coal's distance between the two boxes
    slit_length_m: float


def wall_of(mapping: dict[str, Any]) -> Wall:
    """The wall of a narrow scene, read back from its two boxes."""
    boxes = mapping['obstacles'][:2]
    rotation = rotation_from_rpy(*np.radians(boxes[0]['rpy_deg']))
    shapes = [
        (
            coal.Box(*o['size_m']),
            coal.Transform3s(
                rotation_from_rpy(*np.radians(o['rpy_deg'])),
                np.array(o['position_m'], dtype=float),
            ),
        )
        for o in boxes
    ]
    gap_m = coal.distance(*shapes[0], *shapes[1], coal.DistanceRequest(), coal.DistanceResult())
    center = 0.5 * (np.array(boxes[0]['position_m']) + np.array(boxes[1]['position_m']))
    return Wall(
        center,
        rotation[:, 0],
        rotation[:, 1],
        rotation[:, 2],
        float(gap_m),
        float(boxes[0]['size_m'][1]),
    )


def gap_bound_m(mapping: dict[str, Any]) -> tuple[float, float]:
    """Narrow scenes: the interval the gap width is drawn in: GAP_SLACK_M above the diameter of
    the widest segment that passes (forearm to tool, 4..7) plus twice the safety threshold."""
    scenario = parse_scenario(mapping)
    base_m = 2.0 * max(scenario.robot.segment_radius_m[4:]) + 2.0 * scenario.safety_threshold_m
    return base_m + GAP_SLACK_M[0], base_m + GAP_SLACK_M[1]


def _unit_normal_to(v: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random unit vector perpendicular to v."""
    u = np.cross(v, rng.normal(size=3))
    return u / np.linalg.norm(u)


def _rpy_deg(rotation: np.ndarray) -> list[float]:
    """(roll, pitch, yaw) [deg] of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return [
        round(math.degrees(math.atan2(rotation[2, 1], rotation[2, 2])), 5),
        round(math.degrees(-math.asin(np.clip(rotation[2, 0], -1.0, 1.0))), 5),
        round(math.degrees(math.atan2(rotation[1, 0], rotation[0, 0])), 5),
    ]


def _narrow(rng: np.random.Generator, kind: str, seed: int) -> dict[str, Any] | None:
    """A wall whose slit the forearm of the target passes; the start tool on the other side.

    7 free joints: the wrist (0.2 m, then 0.35 m at a right angle, 0.08 m thick) needs the third
    dimension to pass a slit this narrow; on the table it is wider than any such gap."""
    q_target = _configuration_deg(FREE, rng)
    mapping = _base(
        kind,
        seed,
        FREE,
        q_target,
        q_target,
        'narrow: the arm must reach through the slit of a wall of two boxes',
    )
    scenario, geometry = _geometry(mapping)
    points = geometry.frame_points_m(scenario.q_target_rad[None])[0]
    center = points[4] + rng.uniform(0.4, 0.8) * (points[5] - points[4])  # on the forearm
    along = (points[5] - points[4]) / np.linalg.norm(points[5] - points[4])
    tilt = math.radians(rng.uniform(0.0, 15.0))
    n = math.cos(tilt) * along + math.sin(tilt) * _unit_normal_to(along, rng)
    s = _unit_normal_to(n, rng)
    w = np.cross(s, n)
    rotation = np.column_stack([w, s, n])
    low_m, high_m = gap_bound_m(mapping)
    gap_m = rng.uniform(low_m, high_m)
    size_m = np.array([WALL_WIDTH_M, WALL_SLIT_M, rng.uniform(0.05, 0.1)])  # along w, s, n
    for side in (-1.0, 1.0):
        mapping['obstacles'].append(
            {
                'shape': 'box',
                'size_m': _rounded(size_m, 5),
                'position_m': _rounded(center + side * (0.5 * gap_m + 0.5 * WALL_WIDTH_M) * w, 5),
                'rpy_deg': _rpy_deg(rotation),
            }
        )
    wall = wall_of(mapping)
    if not (
        low_m - 1e-3 <= wall.gap_m <= high_m + 1e-3
        and all(_endpoints_clear(mapping, o) for o in mapping['obstacles'])
        and wall.n @ (points[8] - wall.center_m) > 0.1
    ):
        return None
    for _ in range(100):
        q_start = q_target + rng.uniform(-90.0, 90.0, 7)
        trial = {
            **mapping,
            **{
                k: v
                for k, v in _base(kind, seed, FREE, q_start, q_target, '').items()
                if k in ('q_initial_deg', 'time_limit_s')
            },
        }
        scenario, geometry = _geometry(trial)
        start_tool = geometry.frame_points_m(scenario.q_initial_rad[None])[0, 8]
        if (
            wall.n @ (start_tool - wall.center_m) < -0.1
            and all(_endpoints_clear(trial, o) for o in trial['obstacles'])
            and _line_collides(trial)
        ):
            return trial
    return None


def passes_gap(mapping: dict[str, Any], q_rad: np.ndarray) -> bool:
    """Narrow scenes: whether the tool crosses the wall's plane inside the slit somewhere along
    the configurations q_rad (N, 7), rather than around the wall."""
    wall = wall_of(mapping)
    _, geometry = _geometry(mapping)
    tool = geometry.frame_points_m(np.asarray(q_rad))[:, 8] - wall.center_m
    side = tool @ wall.n
    crossings = np.flatnonzero(np.sign(side[:-1]) != np.sign(side[1:]))
    return bool(
        np.any(
            (np.abs(tool[crossings] @ wall.w) < 0.5 * wall.gap_m)
            & (np.abs(tool[crossings] @ wall.s) < 0.5 * wall.slit_length_m)
        )
    )


def tool_line_clearance_m(mapping: dict[str, Any]) -> float:
    """Clearance of the tool segment's radius swept along the straight tool line."""
    scenario, geometry = _geometry(mapping)
    points = geometry.frame_points_m(np.array([scenario.q_initial_rad, scenario.q_target_rad]))
    radius = np.array(scenario.robot.segment_radius_m[-1:])
    return float(
        geometry.capsule_clearance_m(
            points[None, :1, 8], points[None, 1:, 8], radius, np.zeros(1)
        )[0]
    )


def _elbow_flip(rng: np.random.Generator, kind: str, seed: int) -> dict[str, Any] | None:
    """Opposite elbow branches; obstacles on the tool line and on the straight joint motion.

    Every motion between the branches passes a stretched arm (joint 4 at 0); obstacles that
    covered the whole fan of stretched arms joint 3 allows would make the scene infeasible, so
    one stretched configuration, drawn first, is kept clear (the witness need not use it)."""
    branch = 1.0 if rng.uniform() < 0.5 else -1.0
    q_flip_deg = _configuration_deg(TABLE, rng)
    q_flip_deg[3] = 0.0
    keep = (np.radians(q_flip_deg),)
    q_start, q_target = _configuration_deg(TABLE, rng), _configuration_deg(TABLE, rng)
    q_start[3], q_target[3] = branch * rng.uniform(25.0, 100.0), -branch * rng.uniform(25.0, 100.0)
    mapping = _base(
        kind,
        seed,
        TABLE,
        q_start,
        q_target,
        'elbow flip: opposite elbow branches, straight joint and tool paths blocked',
    )
    scenario, geometry = _geometry(mapping)
    tools = geometry.frame_points_m(np.array([scenario.q_initial_rad, scenario.q_target_rad]))
    tool_start, tool_target = tools[0, 8], tools[1, 8]

    def on_tool_line() -> dict[str, Any]:
        f = rng.uniform(0.3, 0.7)
        return _obstacle(rng, tool_start + f * (tool_target - tool_start), 1.2)

    placed = _place(mapping, 1, on_tool_line, also_rad=keep) and _place(
        mapping, 1 + int(rng.integers(3)), _on_path(mapping, rng, 1.2), also_rad=keep
    )
    if not placed or tool_line_clearance_m(mapping) >= 0.0 or not _line_collides(mapping):
        return None
    return mapping


def _moving(rng: np.random.Generator, kind: str, seed: int) -> dict[str, Any] | None:
    arm = TABLE if rng.uniform() < 1.0 / 3.0 else FREE
    mapping = _base(
        kind,
        seed,
        arm,
        *_pair_deg(arm, rng),
        'moving: obstacles cross the straight motion where the arm is then',
    )
    scenario, geometry = _geometry(mapping)
    t_line, _ = straight_line(scenario)
    duration_s = float(t_line[-1])

    def crossing() -> dict[str, Any]:
        t_cross_s = rng.uniform(0.25, 0.75) * duration_s
        f = t_cross_s / duration_s
        q = scenario.q_initial_rad + f * (scenario.q_target_rad - scenario.q_initial_rad)
        direction = rng.normal(size=3)
        velocity = _rounded(
            direction
            / np.linalg.norm(direction)
            * rng.uniform(0.01, MAX_OBSTACLE_SPEED_M_S - 5e-4)
        )
        point = _segment_point_m(geometry, q, rng) + rng.normal(0.0, 0.02, 3)
        obstacle = _obstacle(rng, point - np.array(velocity) * t_cross_s, 1.0)
        return {**obstacle, 'velocity_m_s': velocity}

    def crosses_alone(obstacle: dict[str, Any]) -> bool:
        return _line_collides({**mapping, 'obstacles': [obstacle]})

    placed = _place(mapping, int(rng.integers(1, 4)), crossing, crosses_alone) and _place(
        mapping, int(rng.integers(3)), _on_path(mapping, rng, 1.0)
    )
    return mapping if placed else None


# threading the slit takes RRT-Connect more extensions than the other kinds need
_WITNESS_SETTINGS = {'narrow': WitnessSettings(max_extensions=8000)}
_DRAW = {'clutter': _clutter, 'narrow': _narrow, 'elbow_flip': _elbow_flip, 'moving': _moving}


def hard_scene(kind: str, seed: int) -> tuple[dict[str, Any], Witness]:
    """A certified scene of `kind` for `seed`: (scenario mapping, its witness trajectory).

    Raises NoSceneError when none of MAX_DRAWS drafts got a witness.
    """
    if kind not in _DRAW:
        raise ValueError(f'unknown kind {kind!r}; valid kinds: {list(KINDS)}')
    kind_index = KINDS.index(kind)
    rng = np.random.default_rng([seed, kind_index])
    searched = 0  # complete scenes given to the witness search
    for draw in range(1, MAX_DRAWS + 1):
        mapping = _DRAW[kind](rng, kind, seed)
        if mapping is None:
            continue
        searched += 1
        witness = find_witness(
            parse_scenario(mapping),
            np.random.default_rng([seed, kind_index, draw]),
            _WITNESS_SETTINGS.get(kind),
        )
        if witness is None or (kind == 'narrow' and not passes_gap(mapping, witness.q_rad)):
            continue
        return mapping, replace(witness, draws=draw, discarded=searched - 1)
    raise NoSceneError(kind, seed, searched)


class PlanningBudgetError(Exception):
    """Our planner used up the CPU time a benchmark run allows it (raised from SIGVTALRM)."""


def _over_budget(signum: int, frame: object) -> None:
    raise PlanningBudgetError


def _evaluate_one(task: tuple[str, int, float]) -> dict[str, Any]:
    """Generate one scene, run our planner on it (at most `budget` CPU seconds: the process's
    own time, so a loaded machine does not cut runs short) and check the result."""
    kind, seed, budget_cpu_s = task
    started = time.perf_counter()
    try:
        mapping, witness = hard_scene(kind, seed)
    except NoSceneError as error:
        return {'kind': kind, 'seed': seed, 'found': False, 'discarded': error.searched}
    row = {
        'kind': kind,
        'seed': seed,
        'found': True,
        'discarded': witness.discarded,
        'arm': 'table' if 'locked_joints_deg' in mapping else '7dof',
        'obstacles': len(mapping['obstacles']),
        'witness_s': witness.report.duration_s,
        'generate_s': time.perf_counter() - started,
        'over_budget': False,
    }
    started = time.perf_counter()
    signal.signal(signal.SIGVTALRM, _over_budget)
    signal.setitimer(signal.ITIMER_VIRTUAL, budget_cpu_s)
    try:
        result = run_scenario(parse_scenario(mapping)).to_result()
    except PlanningBudgetError:
        return {
            **row,
            'plan_s': time.perf_counter() - started,
            'over_budget': True,
            'success': False,
            'ok': False,
            'collision': False,
            'duration_s': math.nan,
            'reason': f'over the budget of {budget_cpu_s:g} CPU s',
            'violations': (),
            'candidates': [],
        }
    finally:
        signal.setitimer(signal.ITIMER_VIRTUAL, 0.0)
    plan_s = time.perf_counter() - started
    report = check_trajectory(result['scenario_resolved'], result['t_s'], result['q_rad'])
    return {
        **row,
        'plan_s': plan_s,
        'success': bool(result['success']),
        'ok': report.ok,
        'collision': report.collision,
        'reason': result['reason'],
        'violations': report.violations,
        'duration_s': report.duration_s,
        'candidates': [f'{c["label"]}: {c["reason"]}' for c in result.get('candidates', [])],
    }


def evaluate(
    n_per_kind: int, workers: int = MAX_WORKERS, budget_cpu_s: float = PLANNING_BUDGET_CPU_S
) -> str:
    """Markdown report: one summary row per kind, then each kind's scenes we did not solve."""
    workers = min(workers, MAX_WORKERS)
    tasks = [
        (kind, EVALUATE_SEED_BASE + i, budget_cpu_s) for i in range(n_per_kind) for kind in KINDS
    ]
    started = time.perf_counter()
    with multiprocessing.get_context('fork').Pool(workers) as pool:
        rows = pool.map(_evaluate_one, tasks, chunksize=1)
    wall_s = time.perf_counter() - started
    summary = []
    details = []
    for kind in KINDS:
        mine = [r for r in rows if r['kind'] == kind]
        found = [r for r in mine if r['found']]
        solved = [r for r in found if r['success'] and r['ok']]
        summary.append(
            [
                kind,
                len(mine),
                f'{len(found)} ({sum(r["discarded"] for r in mine)})',
                len(solved),
                sum(r['collision'] for r in found),
                sum(r['reason'].startswith('refused:') for r in found),
                sum(r['over_budget'] for r in found),
                statistics.median(r['plan_s'] for r in found) if found else math.nan,
                statistics.median(r['generate_s'] for r in found) if found else math.nan,
            ]
        )
        failed = [r for r in found if not (r['success'] and r['ok'])]
        if failed:
            details.append(f'\n#### {kind}: scenes we did not solve\n')
            details.append(
                markdown_table(
                    [
                        'seed',
                        'arm',
                        'obstacles',
                        'witness s',
                        'ours s',
                        'reason',
                        'checker',
                        'candidates',
                    ],
                    [
                        [
                            r['seed'],
                            r['arm'],
                            r['obstacles'],
                            r['witness_s'],
                            r['duration_s'],
                            r['reason'],
                            '; '.join(r['violations']) or 'ok',
                            ' / '.join(r['candidates']),
                        ]
                        for r in failed
                    ],
                )
            )
    header = (
        f'### Hard scenes ({n_per_kind} per kind, seeds {EVALUATE_SEED_BASE}..'
        f'{EVALUATE_SEED_BASE + n_per_kind - 1}, {workers} workers, {wall_s:.0f} s wall)'
        '\n\n"witness found (discarded)": scenes certified, and complete scenes discarded '
        'on the way for want of a witness; "solved" = success and the checker accepts the '
        'result; "collisions" = results the checker finds a collision in; "over budget" = '
        f'our planner stopped after {budget_cpu_s:g} CPU s.\n'
    )
    table = markdown_table(
        [
            'kind',
            'scenes',
            'witness found (discarded)',
            'ours solved',
            'collisions',
            'refused',
            'over budget',
            'median planning wall s',
            'median generation wall s',
        ],
        summary,
    )
    return '\n'.join([header, table, *details])


def main(argv: list[str]) -> None:
    """Print one scene's YAML, or the evaluation report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('kind', nargs='?', choices=KINDS)
    parser.add_argument('seed', nargs='?', type=int, default=0)
    parser.add_argument(
        '--evaluate', type=int, metavar='N', help='run our planner on N scenes per kind'
    )
    parser.add_argument('--workers', type=int, default=MAX_WORKERS, choices=(1, 2))
    parser.add_argument(
        '--budget-cpu-s',
        type=float,
        default=PLANNING_BUDGET_CPU_S,
        help='CPU seconds our planner may spend on one scene',
    )
    args = parser.parse_args(argv)
    if args.evaluate is not None:
        print(evaluate(args.evaluate, args.workers, args.budget_cpu_s))
        return
    if args.kind is None:
        parser.error('give KIND SEED, or --evaluate N')
    mapping, witness = hard_scene(args.kind, args.seed)
    print(
        f'# Certified by a witness of {witness.report.duration_s:.2f} s (min clearance '
        f'{witness.report.min_clearance_m:.4f} m), draft {witness.draws}, '
        f'{witness.discarded} scenes discarded before it.'
    )
    print(yaml.safe_dump(mapping, sort_keys=False, default_flow_style=None), end='')


if __name__ == '__main__':
    main(sys.argv[1:])
