"""Pre-motion admission: whether a task may be tried at all, decided before the arm moves.

A task is refused (a reason 'refused: ...', not an exception) when its start or target is outside
the joint limits, moves a locked joint, is in collision, or when its largest joint travel cannot
fit the time limit at the speed limit (`lower_bound_s`).
"""

from __future__ import annotations

import math

import numpy as np

from hrm_planner.distance_index import PreselectedDistanceIndex
from hrm_planner.kinematics import ArmKinematics
from hrm_planner.obstacles import Obstacle
from hrm_planner.scenario import (
    Scenario,
    joints_outside_limits,
    locked_joint_mismatches,
)


def lower_bound_s(scenario: Scenario) -> float:
    """No plan can be faster: the largest joint travel at the speed limit."""
    q_start = np.array(scenario.q_initial_rad, dtype=float)
    q_goal = np.array(scenario.q_target_rad, dtype=float)
    travel = np.abs(q_goal - q_start)[scenario.moving_mask]
    max_travel_rad = float(travel.max()) if travel.size else 0.0
    return max_travel_rad / scenario.max_joint_speed_rad_s


def refusal(scenario: Scenario) -> str | None:
    """Why the task cannot be done safely, decided before any motion; None when it can."""
    s = scenario
    q_start = np.array(s.q_initial_rad, dtype=float)
    q_goal = np.array(s.q_target_rad, dtype=float)
    for label, q in (('start', q_start), ('target', q_goal)):
        outside = joints_outside_limits(s, q)
        if outside:
            return f'refused: {label} configuration outside the joint limits (joints {outside})'
        mismatched = locked_joint_mismatches(s, q)
        if mismatched:
            return (
                f'refused: {label} configuration moves locked joints {mismatched} (locked at '
                f'{[round(math.degrees(s.locked_joints_rad[j]), 6) for j in mismatched]} deg)'
            )
    # The start is checked against every obstacle where it is now; the target only against
    # the static ones: a moving obstacle that passes the target region at some time is for the
    # plan to time around, not a reason to refuse.
    obstacles = [Obstacle(spec) for spec in s.obstacles]
    static = [i for i, o in enumerate(obstacles) if not o.is_moving]
    radii_m, threshold_m = s.robot.segment_radius_m, s.safety_threshold_m
    kinematics = ArmKinematics(s.robot)
    for label, q, names in (
        ('start', q_start, list(range(len(obstacles)))),
        ('target', q_goal, static),
    ):
        index = PreselectedDistanceIndex(radii_m, [obstacles[i] for i in names], threshold_m)
        kinematics.update(q)
        report = index.query(*kinematics.segment_endpoints_m(), 0.0)
        if report.h_dmin_m < 0.0:
            pair = report.pairs[0]
            return (
                f'refused: {label} configuration in collision (segment '
                f'{pair.segment_index} with obstacle {names[pair.obstacle_index]}, '
                f'clearance {pair.clearance_m:.4f} m)'
            )
    bound_s = lower_bound_s(s)
    if bound_s > s.time_limit_s:
        return (
            f'refused: target unreachable within time_limit_s={s.time_limit_s:g}: the '
            f'largest joint travel needs at least {bound_s:.1f} s'
        )
    return None
