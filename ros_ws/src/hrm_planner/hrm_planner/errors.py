"""The one exception base of hrm_planner, and its specific errors."""

from __future__ import annotations


class PlannerError(Exception):
    """Base of every error raised by hrm_planner."""


class ScenarioError(PlannerError):
    """A scenario (or robot block) is malformed; `field` names the bad field."""

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(f'{field}: {problem}')
        self.field = field
        self.problem = problem
