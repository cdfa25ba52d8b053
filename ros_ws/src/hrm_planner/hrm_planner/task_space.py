"""What the working joints can do at the tool: the task subspace they span (its dimension from
the Jacobian's rank, never assumed) and whether a tool point is within their reach."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrm_planner.kinematics import ArmKinematics

IDENTITY_3 = np.eye(3)
IDENTITY_3.setflags(write=False)


def norm(v: np.ndarray) -> float:
    """Euclidean norm of a short vector (cheaper than np.linalg.norm per control step)."""
    return math.sqrt(float(v @ v))


def generic_rank(
    kinematics: ArmKinematics,
    active: np.ndarray,
    q_base_rad: np.ndarray,
    limits_rad: np.ndarray,
    seed: int = 7,
) -> int:
    """Rank of the tool position Jacobian over the working joints at generic configurations.

    The task dimension is derived from it (3 for a free 7-DOF arm, 2 on the air-bearing table),
    never assumed. The model's cached state is restored afterwards.
    """
    if not np.any(active):
        return 0  # every joint locked or failed: nothing moves the tool
    rng = np.random.default_rng(seed)
    q_saved = kinematics.q_rad.copy()
    rank = 0
    for _ in range(4):
        q = q_base_rad.copy()
        lo, hi = limits_rad[active, 0], limits_rad[active, 1]
        q[active] = rng.uniform(lo, hi)
        kinematics.update(q)
        J = kinematics.tool_jacobian()[:, active]
        s = np.linalg.svd(J, compute_uv=False)
        rank = max(rank, int(np.sum(s > 1e-6 * max(1.0, s[0]))))
    kinematics.update(q_saved)
    return rank


def task_basis(J_active: np.ndarray, task_dimension: int) -> np.ndarray:
    """Orthonormal basis (3, r) of the task subspace at this configuration."""
    if task_dimension >= 3:
        return IDENTITY_3
    u, _, _ = np.linalg.svd(J_active, full_matrices=True)
    return u[:, :task_dimension]


@dataclass(frozen=True)
class Reachability:
    """Whether a tool point is within reach of the working joints: data, not an exception."""

    reachable: bool
    closest_error_m: float  # smallest tool-to-target distance found
    q_closest_rad: np.ndarray  # (7,) the configuration that came closest


def tool_reachability(
    kinematics: ArmKinematics,
    active: np.ndarray,
    q_rad: np.ndarray,
    limits_rad: np.ndarray,
    target_m: np.ndarray,
    tolerance_m: float,
    seeds_rad: tuple[np.ndarray, ...] = (),
    random_starts: int = 8,
    iterations: int = 150,
    seed: int = 11,
) -> Reachability:
    """Damped least-squares IK of the tool position on the working joints, within their limits.

    Started from `q_rad`, from each of `seeds_rad` and from `random_starts` seeded uniform
    configurations of the working joints; the other joints keep their angles in `q_rad`
    (locked or failed). Reachable when the tool comes within `tolerance_m` of `target_m`;
    otherwise `closest_error_m` says how near it got. Obstacles are not considered (a
    necessary condition only). The model's cached state is restored afterwards.
    """
    rng = np.random.default_rng(seed)
    q_base = np.asarray(q_rad, dtype=float)
    lo, hi = limits_rad[active, 0], limits_rad[active, 1]
    starts = [q_base[active], *(np.asarray(q, dtype=float)[active] for q in seeds_rad)]
    starts += [rng.uniform(lo, hi) for _ in range(random_starts)]
    q_saved = kinematics.q_rad.copy()
    best_error, best_q = math.inf, q_base.copy()
    damping_sq = 1e-4  # [m^2]: a few cm of damping near singular configurations
    q = q_base.copy()
    for start in starts:
        q[active] = np.clip(start, lo, hi)
        last_gain_at = 0
        start_best = math.inf
        for iteration in range(iterations):
            kinematics.update(q)
            error_m = target_m - kinematics.tool_position_m  # (3,)
            distance = norm(error_m)
            if distance < best_error:
                best_error, best_q = distance, q.copy()
            if distance < start_best - 1e-7:
                start_best, last_gain_at = distance, iteration
            if best_error <= 0.1 * tolerance_m or iteration - last_gain_at > 20:
                break
            J = kinematics.tool_jacobian()[:, active]  # (3, n)
            dq = J.T @ np.linalg.solve(J @ J.T + damping_sq * IDENTITY_3, error_m)
            largest = float(np.abs(dq).max())
            if largest > 0.2:  # [rad] per iteration: stay where the linearization holds
                dq *= 0.2 / largest
            q[active] = np.clip(q[active] + dq, lo, hi)
        if best_error <= 0.1 * tolerance_m:
            break
    kinematics.update(q_saved)
    return Reachability(best_error <= tolerance_m, best_error, best_q)
