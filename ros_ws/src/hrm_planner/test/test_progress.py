"""When a run stops: collision, no progress along the path, reached or stalled past its end."""

from __future__ import annotations

import numpy as np
from scenarios_dir import shipped_scenario

from hrm_planner.planner_config import PlannerConfig
from hrm_planner.progress import PlanStatus, ProgressMonitor, Stop

SCENARIO = shipped_scenario('paper_fig4')
ACTIVE = SCENARIO.moving_mask
Q_GOAL = np.array(SCENARIO.q_target_rad, dtype=float)
FAR_M = 1.0  # a goal error far above the tolerance


def _monitor(**changes: object) -> ProgressMonitor:
    return ProgressMonitor(SCENARIO, PlannerConfig(**changes))


def test_collision_stops_unless_blind() -> None:
    """A negative clearance index stops the run where it is; the blind tracker goes on."""
    stop = _monitor().stop(3.0, Q_GOAL, 0.4, -0.002, FAR_M, ACTIVE, [])
    assert stop == Stop(PlanStatus.FAILED, 'collision: clearance -0.0020 m, holding', 0.4)
    blind = _monitor(avoid_obstacles=False)
    assert blind.stop(3.0, Q_GOAL, 0.4, -0.002, FAR_M, ACTIVE, []) is None


def test_no_progress_along_the_path_stalls_after_path_stall_s() -> None:
    """sigma stuck for path_stall_s after its last real progress: FAILED at that sigma; a step
    that moves sigma on by more than 1e-3 restarts the wait."""
    monitor = _monitor(path_stall_s=8.0)
    assert monitor.stop(2.0, Q_GOAL, 0.3, 1.0, FAR_M, ACTIVE, []) is None
    assert monitor.stop(10.0, Q_GOAL, 0.3, 1.0, FAR_M, ACTIVE, []) is None
    stop = monitor.stop(10.05, Q_GOAL, 0.3, 1.0, FAR_M, ACTIVE, [])
    assert stop == Stop(PlanStatus.FAILED, 'stalled on the path at 30.0% for 8 s, holding', 0.3)
    assert monitor.stop(10.1, Q_GOAL, 0.302, 1.0, FAR_M, ACTIVE, []) is None
    assert monitor.stop(18.05, Q_GOAL, 0.302, 1.0, FAR_M, ACTIVE, []) is None


def test_past_the_end_reached_within_the_reach_fraction_of_both_tolerances() -> None:
    """After the path: reached when tool and joints are within half their tolerances; a joint
    too far keeps it running; with a failed joint the joints do not count and the reason says
    which failed."""
    tolerance_m = SCENARIO.goal_tolerance_m
    reached = _monitor().stop(70.0, Q_GOAL, 1.0, 1.0, 0.4 * tolerance_m, ACTIVE, [])
    assert reached == Stop(PlanStatus.REACHED, 'reached', 1.0)
    off = Q_GOAL.copy()
    off[3] += SCENARIO.goal_joint_tolerance_rad
    assert _monitor().stop(70.0, off, 1.0, 1.0, 0.4 * tolerance_m, ACTIVE, []) is None
    failed = _monitor().stop(70.0, off, 1.0, 1.0, 0.4 * tolerance_m, ACTIVE, [4])
    assert failed == Stop(
        PlanStatus.REACHED, 'reached the target tool position with failed joints [4]', 1.0
    )


def test_past_the_end_stalls_without_improvement_for_stall_time_s() -> None:
    """After the path, no goal error improvement by 0.1 mm for stall_time_s: FAILED, unless a
    failed joint's run is within the full tolerance (then reached)."""
    monitor = _monitor(stall_time_s=20.0)
    assert monitor.stop(60.0, Q_GOAL, 1.0, 1.0, 0.05, ACTIVE, []) is None
    assert monitor.stop(80.0, Q_GOAL, 1.0, 1.0, 0.05, ACTIVE, []) is None
    stop = monitor.stop(80.05, Q_GOAL, 1.0, 1.0, 0.05, ACTIVE, [])
    assert stop == Stop(
        PlanStatus.FAILED, 'stalled: tool 0.0500 m from the target for 20 s, holding', 1.0
    )
    with_failure = _monitor(stall_time_s=20.0)
    error_m = 0.9 * SCENARIO.goal_tolerance_m
    assert with_failure.stop(60.0, Q_GOAL, 1.0, 1.0, error_m, ACTIVE, [4]) is None
    late = with_failure.stop(80.05, Q_GOAL, 1.0, 1.0, error_m, ACTIVE, [4])
    assert late is not None and late.status is PlanStatus.REACHED


def test_the_last_step_the_time_allows_is_judged_on_the_scenario_tolerances() -> None:
    """At the time limit no later step can close the errors: within the scenario's own
    tolerances (above reach_fraction of them) it is reached; beyond either, not."""
    monitor = _monitor(reach_fraction=0.5)
    tolerance_m = SCENARIO.goal_tolerance_m
    off = Q_GOAL.copy()
    off[3] += 0.8 * SCENARIO.goal_joint_tolerance_rad
    reached = monitor.at_time_limit(off, 0.8 * tolerance_m, ACTIVE, [])
    assert reached == Stop(PlanStatus.REACHED, 'reached', 1.0)
    assert monitor.stop(9.0, off, 1.0, 1.0, 0.8 * tolerance_m, ACTIVE, []) is None  # not yet
    assert monitor.at_time_limit(off, 1.2 * tolerance_m, ACTIVE, []) is None
    off[3] += 0.4 * SCENARIO.goal_joint_tolerance_rad
    assert monitor.at_time_limit(off, 0.8 * tolerance_m, ACTIVE, []) is None
    failed = monitor.at_time_limit(off, 0.8 * tolerance_m, ACTIVE, [4])
    assert failed is not None and failed.status is PlanStatus.REACHED
