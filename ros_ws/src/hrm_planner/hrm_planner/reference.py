"""What the controller tracks (a `Reference`: tool path, joint path, timing) and the candidates
it is chosen from, in order of preference (`candidate_references`).

First the shortest clear tool polyline and its blends with the tool curve of the joint-space line
(short tool paths; their joint paths are swept once with the IK). Then the joint-space line
itself, and last a joint-space polyline around the obstacles from the search
(joint_space_search), for obstacles the null space alone cannot avoid. `runner.choose_reference`
simulates them in closed loop and picks one.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from hrm_planner.admission import lower_bound_s
from hrm_planner.distance_index import PreselectedDistanceIndex
from hrm_planner.joint_space_search import search_joint_paths
from hrm_planner.kinematics import ArmKinematics
from hrm_planner.obstacles import Obstacle
from hrm_planner.path_timing import (
    JointPath,
    PathTiming,
    smooth_corners,
    sweep_joint_path,
    time_optimal_timing,
)
from hrm_planner.planner_config import PlannerConfig
from hrm_planner.robot import N_JOINTS
from hrm_planner.scenario import Scenario
from hrm_planner.task_space import generic_rank, task_basis
from hrm_planner.tool_path import ToolPath, node_slopes, plan_tool_path, polyline_samples


@dataclass(frozen=True)
class Reference:
    """What the controller tracks: tool path, consistent joint path and their timing."""

    label: str  # how it was made, e.g. 'tool blend 0.5' or 'joint via q3 +30 deg'
    tool_path: ToolPath
    joint_path: JointPath
    timing: PathTiming

    def __post_init__(self) -> None:
        # Both paths and their slopes on one sigma grid, as rows [tool, q, dtool, dq] (M, 20)
        # with their forward differences: a control step samples everything with four numpy ops.
        tool, joints = self.tool_path.points_m, self.joint_path.q_rad
        table = None
        if len(tool) == len(joints):
            values = np.hstack((tool, joints))
            table = np.hstack((values, node_slopes(values)))
            object.__setattr__(self, '_steps', np.diff(table, axis=0))
        object.__setattr__(self, '_table', table)

    def at(self, sigma: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(tool point (3,), its d/dsigma (3,), joints q (7,), dq/dsigma (7,)) at sigma, as
        `ToolPath.at` and `JointPath.at` give them."""
        if self._table is None:
            return (*self.tool_path.at(sigma), *self.joint_path.at(sigma))
        intervals = len(self._steps)
        s = min(max(sigma, 0.0), 1.0) * intervals
        i = min(int(s), intervals - 1)
        row = self._table[i] + (s - i) * self._steps[i]
        return row[:3], row[10:13], row[3:10], row[13:]


MIN_RAMP_S = 0.1
"""Shortest acceleration ramp of a time law (a tight time limit: see `ramp_for`)."""
SETTLE_ALLOWANCE_S = 0.5
"""Time kept free at the end of a tight time limit for the closed loop to settle."""


def ramp_for(scenario: Scenario, config: PlannerConfig) -> float:
    """The time law's acceleration ramp [s]: config.ramp_s, shortened (to MIN_RAMP_S at least)
    when the time limit leaves less slack than that over the fastest line at the planned speed
    plus SETTLE_ALLOWANCE_S. The contract bounds joint speed, not acceleration: with a 1 s ramp
    a task whose limit is 1.1 x the speed-limit lower bound ran out of time 69 mm short."""
    slack_s = (
        scenario.time_limit_s
        - lower_bound_s(scenario) / config.speed_fraction
        - SETTLE_ALLOWANCE_S
    )
    return min(config.ramp_s, max(MIN_RAMP_S, slack_s))


def joint_polyline_reference(
    kinematics: ArmKinematics,
    scenario: Scenario,
    config: PlannerConfig,
    vertices_rad: np.ndarray,
    label: str,
) -> Reference:
    """A joint-space polyline, its tool curve and its time-optimal timing (no IK: a few ms)."""
    pieces = np.linalg.norm(np.diff(vertices_rad, axis=0), axis=1)
    cumulative = np.concatenate([[0.0], np.cumsum(pieces)])
    sigma = np.linspace(0.0, 1.0, config.path_intervals + 1)
    at = sigma * cumulative[-1]
    q_path = np.column_stack(
        [np.interp(at, cumulative, vertices_rad[:, j]) for j in range(N_JOINTS)]
    )
    if len(vertices_rad) > 2:
        q_path = smooth_corners(q_path, round(config.corner_fraction * config.path_intervals))
    joint_path = JointPath(sigma, q_path)
    tool = ToolPath(kinematics.tool_positions_at(q_path))
    speed_rad_s = config.speed_fraction * scenario.max_joint_speed_rad_s
    timing = time_optimal_timing(joint_path, speed_rad_s, speed_rad_s / ramp_for(scenario, config))
    return Reference(label, tool, joint_path, timing)


def candidate_references(scenario: Scenario, config: PlannerConfig) -> Iterator[Reference]:
    """References to choose from, in order of preference (see the module docstring)."""
    cfg, s, k = config, scenario, ArmKinematics(scenario.robot)
    active = s.moving_mask
    q_start = np.array(s.q_initial_rad, dtype=float)
    q_goal = np.array(s.q_target_rad, dtype=float)
    dimension = generic_rank(k, active, q_start, s.joint_limits_rad)

    def basis_of(J_active: np.ndarray) -> np.ndarray:
        return task_basis(J_active, dimension)

    k.update(q_start)
    basis = basis_of(k.tool_jacobian()[:, active])
    first_moving = int(np.argmax(active)) if active.any() else N_JOINTS - 1
    origins = k.origins_m
    reach = float(np.sum(np.linalg.norm(np.diff(origins[first_moving + 1 :], axis=0), axis=1)))
    tool_radius = s.robot.segment_radius_m[-1] + s.safety_threshold_m
    obstacles = [Obstacle(spec) for spec in s.obstacles]
    vertices = plan_tool_path(
        k.tool_position_at(q_start),
        k.tool_position_at(q_goal),
        basis,
        tool_radius,
        [(o.geometry, o.transform_at(0.0)) for o in obstacles],
        origins[first_moving + 1],
        0.95 * reach,
    )
    shortest = polyline_samples(vertices, cfg.path_intervals).points_m
    line = joint_polyline_reference(k, s, cfg, np.array([q_start, q_goal]), 'joint line')
    speed_rad_s = cfg.speed_fraction * s.max_joint_speed_rad_s
    acceleration_rad_s2 = speed_rad_s / ramp_for(s, cfg)
    for blend in cfg.blend_candidates:
        path = ToolPath((1.0 - blend) * line.tool_path.points_m + blend * shortest)
        joint_path = sweep_joint_path(
            k, path, q_start, q_goal, active, basis_of, s.joint_limits_rad
        )
        timing = time_optimal_timing(joint_path, speed_rad_s, acceleration_rad_s2)
        yield Reference(f'tool blend {blend:g}', path, joint_path, timing)
    yield line
    if obstacles and cfg.avoid_obstacles:
        yield from _searched_candidate(k, s, cfg, obstacles)


def _searched_candidate(
    kinematics: ArmKinematics,
    scenario: Scenario,
    config: PlannerConfig,
    obstacles: list[Obstacle],
) -> Iterator[Reference]:
    """References around the obstacles from the joint-space search, one per path it found,
    quickest first (none when it finds none): a path that the closed loop cannot follow (the
    escape term stalls it near an obstacle) leaves the next one to try."""
    cfg, s, k = config, scenario, kinematics
    index = PreselectedDistanceIndex(s.robot.segment_radius_m, obstacles, s.safety_threshold_m)
    margin_m = cfg.plan_clearance_fraction * s.safety_threshold_m
    time_scale = 1.0 / cfg.speed_fraction  # the time law runs a little under the limit
    # Moving obstacles are checked over a window around the planned passing time: the
    # executed timing differs from the estimate (ramps, corners, escape slow-downs).
    moving = any(o.is_moving for o in obstacles)

    def clear(q: np.ndarray, t_s: float) -> bool:
        k.update(q)
        p_a, p_b = k.segment_endpoints_m()
        t_plan = t_s * time_scale
        if not moving:
            return index.query(p_a, p_b, t_plan).h_dmin_m >= margin_m
        window_s = cfg.moving_time_window_s + cfg.moving_time_window_fraction * t_plan
        return all(
            index.query(p_a, p_b, max(t, 0.0)).h_dmin_m >= margin_m
            for t in (t_plan - window_s, t_plan, t_plan + window_s)
        )

    paths = search_joint_paths(
        np.array(s.q_initial_rad, dtype=float),
        np.array(s.q_target_rad, dtype=float),
        s.moving_mask,
        s.joint_limits_rad,
        s.max_joint_speed_rad_s,
        clear,
        time_varying=moving,
    )
    for rank, vertices in enumerate(paths, 1):
        if len(vertices) > 2:
            label = f'joint search {rank} ({len(vertices) - 2} via points)'
            yield joint_polyline_reference(k, s, cfg, vertices, label)
