"""Errors of the geometry helpers (distance indices, trajectory files); all are PlannerErrors."""

from __future__ import annotations

from hrm_planner.errors import PlannerError


class DistanceIndexError(PlannerError):
    """A distance index was built or queried with inconsistent data; `what` names the argument."""

    def __init__(self, what: str, problem: str) -> None:
        super().__init__(f'{what}: {problem}')
        self.what = what
        self.problem = problem


class TrajectoryDataError(PlannerError):
    """Trajectory arrays disagree or a trajectory CSV is malformed; `where` names the argument
    or file (and line)."""

    def __init__(self, where: str, problem: str) -> None:
        super().__init__(f'{where}: {problem}')
        self.where = where
        self.problem = problem
