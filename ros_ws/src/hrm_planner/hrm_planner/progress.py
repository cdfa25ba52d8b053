"""When a run stops: a collision, no progress along the path, or past the path's end the target
reached or no longer approached. The control law only runs while none of these holds."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from hrm_planner.planner_config import PlannerConfig
from hrm_planner.scenario import Scenario


class PlanStatus(StrEnum):
    """Where a run stands."""

    RUNNING = 'running'
    REACHED = 'reached'
    FAILED = 'failed'


@dataclass(frozen=True)
class Stop:
    """Why a run stops: reached or failed, the reason, and sigma of the time law where it did."""

    status: PlanStatus
    reason: str
    progress: float


class ProgressMonitor:
    """Watches a run's progress, one control step at a time (it keeps the best goal error and
    the last real progress along the path)."""

    def __init__(self, scenario: Scenario, config: PlannerConfig) -> None:
        self.config = config
        self.goal_tolerance_m = scenario.goal_tolerance_m
        self.goal_joint_tolerance_rad = scenario.goal_joint_tolerance_rad
        self.q_goal_rad = np.array(scenario.q_target_rad, dtype=float)
        self._best_goal_error_m = math.inf
        self._best_error_time_s = 0.0
        self._progress_mark = (0.0, 0.0)  # (sigma, time) of the last real progress

    def stop(
        self,
        t_s: float,
        q_rad: np.ndarray,
        sigma: float,
        h_dmin_m: float,
        goal_error_m: float,
        active: np.ndarray,
        failed_joints: list[int],
    ) -> Stop | None:
        """Why the run stops at this step (configuration q (7,), reference at sigma, clearance
        index h_dmin, tool goal_error from the target), or None while it goes on."""
        cfg = self.config
        if h_dmin_m < 0.0 and cfg.avoid_obstacles:
            return Stop(
                PlanStatus.FAILED, f'collision: clearance {h_dmin_m:.4f} m, holding', sigma
            )
        if sigma >= 1.0:
            return self._end_of_path(t_s, q_rad, goal_error_m, active, failed_joints)
        if sigma > self._progress_mark[0] + 1e-3:
            self._progress_mark = (sigma, t_s)
        elif t_s - self._progress_mark[1] > cfg.path_stall_s:
            return Stop(
                PlanStatus.FAILED,
                f'stalled on the path at {100 * sigma:.1f}% for {cfg.path_stall_s:g} s, holding',
                sigma,
            )
        return None

    def _end_of_path(
        self,
        t_s: float,
        q_rad: np.ndarray,
        goal_error_m: float,
        active: np.ndarray,
        failed_joints: list[int],
    ) -> Stop | None:
        """Past the end of the path: reached, stalled, or None to keep closing the error."""
        cfg = self.config
        if self._within(cfg.reach_fraction, q_rad, goal_error_m, active, failed_joints):
            return _reached(failed_joints)
        if goal_error_m < self._best_goal_error_m - 1e-4:
            self._best_goal_error_m, self._best_error_time_s = goal_error_m, t_s
            return None
        if t_s - self._best_error_time_s <= cfg.stall_time_s:
            return None
        if goal_error_m <= self.goal_tolerance_m and failed_joints:
            return _reached(failed_joints)
        return Stop(
            PlanStatus.FAILED,
            f'stalled: tool {goal_error_m:.4f} m from the target for {cfg.stall_time_s:g} s, '
            'holding',
            1.0,
        )

    def at_time_limit(
        self, q_rad: np.ndarray, goal_error_m: float, active: np.ndarray, failed_joints: list[int]
    ) -> Stop | None:
        """The last step the scenario's time allows: reached when the errors are within the
        scenario's own tolerances (not reach_fraction of them: no later step can close them
        further, and the result is judged on this sample), else None (a failure)."""
        if self._within(1.0, q_rad, goal_error_m, active, failed_joints):
            return _reached(failed_joints)
        return None

    def _within(
        self,
        fraction: float,
        q_rad: np.ndarray,
        goal_error_m: float,
        active: np.ndarray,
        failed_joints: list[int],
    ) -> bool:
        """Tool and working joints within `fraction` of their tolerances. With a failed joint
        the target configuration is out of reach by definition: the task is then the tool
        position alone."""
        joint_error = np.abs(q_rad - self.q_goal_rad)[active]
        max_joint_error = float(joint_error.max()) if joint_error.size else 0.0
        joints_done = (
            bool(failed_joints) or max_joint_error <= fraction * self.goal_joint_tolerance_rad
        )
        return goal_error_m <= fraction * self.goal_tolerance_m and joints_done


def _reached(failed_joints: list[int]) -> Stop:
    if not failed_joints:
        return Stop(PlanStatus.REACHED, 'reached', 1.0)
    return Stop(
        PlanStatus.REACHED,
        f'reached the target tool position with failed joints {failed_joints}',
        1.0,
    )
