"""Planning a task off the control thread: what the notebook's worker runs.

The first plan of a task (`plan_task`) is the staged start's prefix (milliseconds), or without one
the reference chosen by closed-loop simulation (seconds of CPU); with a prefix the worker then
plans the rest from where it ends (`plan_rest`) while the arm runs it. Either answers with a
reference or a refusal 'refused: ...' (a planning error is one too), never raises.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from hrm_planner.errors import PlannerError
from hrm_planner.planner_config import PlannerConfig
from hrm_planner.reference import Reference
from hrm_planner.runner import (
    CandidateOutcome,
    Prefix,
    choose_reference,
    continuation,
    plan_prefix,
)
from hrm_planner.scenario import Scenario


@dataclass(frozen=True)
class LoadRequest:
    """A complete, parsed task the node must plan (in a worker thread, `plan_task`)."""

    task_id: int
    scenario: Scenario


@dataclass(frozen=True)
class PlanResult:
    """What planning a task gave: a reference, or a refusal 'refused: ...'. With a `prefix`
    the reference is the prefix's, run until prefix.commit_s; the rest comes as a RestPlan."""

    task_id: int
    scenario: Scenario
    reference: Reference | None
    refusal: str | None
    outcomes: tuple[CandidateOutcome, ...]
    planning_wall_s: float
    prefix: Prefix | None = None


@dataclass(frozen=True)
class RestPlan:
    """The plan of the rest of a task after its prefix: a reference on the continuation's clock
    (which starts at the prefix's commit_s), or a refusal."""

    task_id: int
    scenario: Scenario  # runner.continuation of the task
    commit_s: float
    reference: Reference | None
    refusal: str | None
    outcomes: tuple[CandidateOutcome, ...]
    planning_wall_s: float


def worker_ready() -> bool:
    """Nothing: submitted at start-up so that the planning worker has imported this module
    (and the planner with it) before the first task comes."""
    return True


def plan_task(request: LoadRequest, config: PlannerConfig) -> PlanResult:
    """The first plan of a task, as `hrm-plan` makes it (runner.run_scenario): the prefix
    (milliseconds), or without one the reference chosen by closed-loop simulation (seconds of
    CPU: not in a callback)."""
    started = time.perf_counter()
    try:
        prefix = plan_prefix(request.scenario, config)
    except PlannerError as error:
        prefix = f'refused: planning failed: {error}'
    if isinstance(prefix, Prefix):
        return PlanResult(
            request.task_id,
            request.scenario,
            prefix.reference,
            None,
            (),
            time.perf_counter() - started,
            None if prefix.reached else prefix,
        )
    if isinstance(prefix, str):
        reference, refusal, outcomes = None, prefix, ()
    else:
        reference, refusal, outcomes = _selection(request.scenario, config)
    return PlanResult(
        request.task_id,
        request.scenario,
        reference,
        refusal,
        outcomes,
        time.perf_counter() - started,
    )


def plan_rest(plan: PlanResult, config: PlannerConfig) -> RestPlan:
    """The rest of a task after its prefix, chosen by closed-loop simulation from where the
    prefix ends (while the arm runs the prefix)."""
    assert plan.prefix is not None
    started = time.perf_counter()
    rest = continuation(plan.scenario, plan.prefix)
    reference, refusal, outcomes = _selection(rest, config)
    return RestPlan(
        plan.task_id,
        rest,
        plan.prefix.commit_s,
        reference,
        refusal,
        outcomes,
        time.perf_counter() - started,
    )


def _selection(
    scenario: Scenario, config: PlannerConfig
) -> tuple[Reference | None, str | None, tuple[CandidateOutcome, ...]]:
    """The reference chosen by closed-loop simulation (runner.choose_reference) and the
    outcomes of the candidates, or None and the refusal (a planning error is one too)."""
    try:
        reference, refusal, outcomes, _ = choose_reference(scenario, config)
    except PlannerError as error:
        return None, f'refused: planning failed: {error}', ()
    if reference is None and refusal is None:
        refusal = 'refused: no candidate reference'
    return reference, refusal, tuple(outcomes)
