"""The planner's settings: the control law's gains, how references are made and chosen, when a
run stops. Not part of a scenario; the notebook node sets them from its parameters."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PlannerConfig:
    """Controller settings (not part of a scenario)."""

    control_period_s: float = 0.05
    position_gain_1_s: float = 2.0  # tool position feedback
    posture_gain_1_s: float = 1.5  # null-space pull towards the joint posture path
    speed_fraction: float = 0.99  # peak planned joint speed / limit, the rest is for feedback
    # Commands never exceed this fraction of the speed limit: 1 for ideal joints; on the rig the
    # notebook keeps a margin so measured speeds (sampling jitter, servo lag) stay inside it.
    command_speed_fraction: float = 1.0
    ramp_s: float = 1.0  # acceleration ramps of the time law
    max_critical_points: int = 8
    escape_speed_m_s: float = 0.04
    stop_distance_m: float = 0.004
    damper_gain_1_s: float = 0.6
    singular_floor: float = 0.05
    damping_max: float = 0.05
    # A step may use at most this fraction of the joint range left.
    limit_step_fraction: float = 0.5
    reach_fraction: float = 0.5  # reached when errors are below this fraction of the tolerances
    stall_time_s: float = 20.0  # no improvement after the path for this long: stop
    path_stall_s: float = 8.0  # no progress along the path for this long: stop
    rate_filter_s: float = 0.3  # time constant of the reference clock rate
    path_intervals: int = 600  # samples of the tool and joint paths
    # Tool path candidates, from the shortest clear polyline (1.0) to the tool curve of the
    # joint-space line (0.0); runner.choose_reference takes the shortest one that succeeds
    # within max_time_ratio times the lower bound.
    blend_candidates: tuple[float, ...] = (1.0, 0.5)
    plan_clearance_fraction: float = 0.5  # searched paths keep this fraction of the threshold
    moving_time_window_s: float = 2.0  # moving obstacles: checked this long around the
    moving_time_window_fraction: float = 0.15  # planned passing time (+ this fraction of it)
    corner_fraction: float = 0.04  # corners of joint polylines are rounded over this much of sigma
    max_time_ratio: float = 1.10
    # Staged start (runner.plan_prefix): the joint line runs this long, proven collision-free in
    # closed loop for twice as long, while the full selection plans the rest; 0: select first.
    commit_s: float = 1.0
    # False: the plain pseudo-inverse tracker, blind to obstacles (no escape term, no damper, no
    # via candidates, no collision stop): the floor the escape-velocity planner is compared with.
    avoid_obstacles: bool = True
