"""Seeded random 7-DOF scenes for the benchmarks: obstacles placed on the straight joint-space
motion, so they are in the way, with start and target kept clear.

Run alone to print one scene as YAML: `python bench/scene_generator.py SEED`.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
import yaml

from hrm_planner.kinematics import ArmKinematics
from hrm_planner.runner import PlanningChecker
from hrm_planner.scenario import parse_scenario

SHAPES = ('sphere', 'box', 'capsule')
CLUTTER_CLEARANCE_M = 0.12  # clutter stays this far from the straight motion


def _obstacle(rng: np.random.Generator, center_m: np.ndarray) -> dict[str, Any]:
    shape = SHAPES[int(rng.integers(len(SHAPES)))]
    position = [round(float(v), 4) for v in center_m]
    if shape == 'sphere':
        return {
            'shape': 'sphere',
            'radius_m': round(float(rng.uniform(0.05, 0.12)), 3),
            'position_m': position,
        }
    rpy = [round(float(v), 1) for v in rng.uniform(-90, 90, 3)]
    if shape == 'box':
        size = [round(float(v), 3) for v in rng.uniform(0.06, 0.2, 3)]
        return {'shape': 'box', 'size_m': size, 'position_m': position, 'rpy_deg': rpy}
    return {
        'shape': 'capsule',
        'radius_m': round(float(rng.uniform(0.03, 0.07)), 3),
        'length_m': round(float(rng.uniform(0.1, 0.3)), 3),
        'position_m': position,
        'rpy_deg': rpy,
    }


def _clutter(seed: int, scene: dict[str, Any], n_clutter: int) -> list[dict[str, Any]]:
    """Small spheres and boxes around the arm, each at least CLUTTER_CLEARANCE_M from every
    moving segment along the straight joint-space motion (the index must cull them fast)."""
    rng = np.random.default_rng([seed, 1])
    scenario = parse_scenario(scene)
    kinematics = ArmKinematics(scenario.robot)
    points = []
    for f in np.linspace(0.0, 1.0, 21):
        kinematics.update(
            scenario.q_initial_rad + f * (scenario.q_target_rad - scenario.q_initial_rad)
        )
        origins = kinematics.origins_m
        for u in np.linspace(0.0, 1.0, 6):
            points.append(origins[1:-1] + u * (origins[2:] - origins[1:-1]))
    arm = np.concatenate(points)  # (m, 3) points along the moving segments
    reach_m = float(np.max(np.linalg.norm(arm, axis=1))) + 0.3
    radius_m = max(scenario.robot.segment_radius_m)
    clutter: list[dict[str, Any]] = []
    while len(clutter) < n_clutter:
        center = rng.uniform(-reach_m, reach_m, 3)
        size = float(rng.uniform(0.01, 0.04))
        if float(np.min(np.linalg.norm(arm - center, axis=1))) < (
            CLUTTER_CLEARANCE_M + radius_m + 2.0 * size
        ):
            continue
        position = [round(float(v), 4) for v in center]
        if rng.uniform() < 0.5:
            clutter.append({'shape': 'sphere', 'radius_m': round(size, 3), 'position_m': position})
        else:
            clutter.append(
                {'shape': 'box', 'size_m': [round(2.0 * size, 3)] * 3, 'position_m': position}
            )
    return clutter


def random_scene(
    seed: int, n_obstacles: int = 3, moving_fraction: float = 0.0, n_clutter: int = 0
) -> dict[str, Any]:
    """A scenario mapping: 7 free joints, obstacles touching the straight joint-space motion.

    `n_clutter` more obstacles (drawn from their own seeded stream, so the rest of the scene is
    the same as without them) fill the workspace away from the motion, for scaling benchmarks.
    """
    rng = np.random.default_rng(seed)
    for _ in range(100):
        q_initial = rng.uniform(-150, 150, 7)
        q_target = q_initial + rng.uniform(-90, 90, 7)
        base = {
            'name': f'random_7dof_{seed}',
            'description': f'seeded random 7-DOF scene {seed}',
            'q_initial_deg': [round(float(v), 3) for v in q_initial],
            'q_target_deg': [round(float(v), 3) for v in q_target],
            'max_joint_speed_deg_s': 5.0,
            'time_limit_s': 120.0,
            'obstacles': [],
        }
        scenario = parse_scenario(base)
        kinematics = ArmKinematics(scenario.robot)
        obstacles = []
        for _ in range(50 * n_obstacles):
            if len(obstacles) == n_obstacles:
                break
            f = rng.uniform(0.25, 0.75)
            q = scenario.q_initial_rad + f * (scenario.q_target_rad - scenario.q_initial_rad)
            kinematics.update(q)
            origins = kinematics.origins_m
            segment = int(rng.integers(3, 8))
            point = origins[segment] + rng.uniform() * (origins[segment + 1] - origins[segment])
            candidate = _obstacle(rng, point + rng.normal(0, 0.03, 3))
            if rng.uniform() < moving_fraction:
                candidate['velocity_m_s'] = [round(float(v), 4) for v in rng.normal(0, 0.01, 3)]
            trial = parse_scenario({**base, 'obstacles': [*obstacles, candidate]})
            trial_checker = PlanningChecker(trial)
            clear_start = trial_checker.min_clearance_m(trial.q_initial_rad, 0.0) > 0.1
            clear_goal = trial_checker.min_clearance_m(trial.q_target_rad, 60.0) > 0.1
            if clear_start and clear_goal:
                obstacles.append(candidate)
        if len(obstacles) == n_obstacles:
            scene = {**base, 'obstacles': obstacles}
            if n_clutter:
                scene['obstacles'] = [*obstacles, *_clutter(seed, scene, n_clutter)]
            return scene
    raise RuntimeError(f'no scene found for seed {seed}')


if __name__ == '__main__':
    print(
        yaml.safe_dump(random_scene(int(sys.argv[1]) if len(sys.argv) > 1 else 0), sort_keys=False)
    )
