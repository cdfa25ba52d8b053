"""Escape-velocity null-space inverse kinematics (the paper's Eq. 8), made safe to run.

  theta_dot = J+ X_dot + a_n [J_o (I - J+ J)]+ (a_o x_o_dot - J_o J+ X_dot)

What this module adds to the literal equation, each for a known failure of it:
- every pseudo-inverse is a damped least-squares inverse whose damping rises only near a singular
  value floor, so [J_o N]+ never asks for many times the speed limit near its singular
  configurations (and uniform speed scaling then does not stall the task);
- several critical points are stacked, one escape row per (segment, obstacle) pair, each
  weighted by its own activation a_n(d) that is 0 at the threshold and rises C1-smoothly, so joint
  velocity stays continuous when a distance crosses the threshold or the closest pair changes;
- the escape row is the component of Eq. 8 along the distance normal (x_o_dot = n), and the wanted
  normal speed includes the obstacle's own velocity, so an obstacle moving into a link is escaped;
- a last velocity-damper projection (outside the null space) keeps the clearance from closing
  below a stop distance when the null space alone cannot, and a box projection keeps the joints
  inside their limits; speed limits then scale the whole vector uniformly (direction preserved).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EscapeGains:
    """Gains of the escape term and of its safety projection."""

    threshold_m: float  # the paper's "threshold" distance: escape is active below it
    escape_speed_m_s: float = 0.04  # a_o at zero clearance; scaled by the activation below
    stop_distance_m: float = 0.005  # the damper never lets clearance close below this
    damper_gain_1_s: float = 0.5  # allowed closing speed per metre of clearance above stop
    singular_floor: float = 0.05  # singular value below which damping starts
    damping_max: float = 0.05  # damping at a zero singular value


@dataclass(frozen=True)
class CriticalPoint:
    """One (segment, obstacle) pair below the threshold, as the IK needs it."""

    jacobian: np.ndarray  # (3, n) linear Jacobian of the closest point on the link
    normal: np.ndarray  # (3,) unit, from the obstacle towards the link
    clearance_m: float
    obstacle_velocity_m_s: np.ndarray  # (3,)


def damped_pinv(A: np.ndarray, singular_floor: float, damping_max: float) -> np.ndarray:
    """Damped least-squares inverse of A (m, n) -> (n, m).

    Damping is zero while the smallest singular value exceeds `singular_floor` (an exact
    pseudo-inverse there) and grows smoothly to `damping_max` at a singular configuration.
    """
    if A.size == 0:
        return np.zeros((A.shape[1], A.shape[0]))
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    s_min = s[-1]
    damping_sq = 0.0
    if s_min < singular_floor:
        damping_sq = (1.0 - (s_min / singular_floor) ** 2) * damping_max**2
    inv_s = s / (s * s + damping_sq)  # with no damping every s >= singular_floor > 0
    return (Vt.T * inv_s) @ U.T


@functools.cache
def _identity(n: int) -> np.ndarray:
    """A read-only n x n identity, built once: this runs every control step."""
    eye = np.eye(n)
    eye.setflags(write=False)
    return eye


def activation(clearance_m: float, threshold_m: float) -> float:
    """a_n(d): 0 at and above the threshold, 1 at zero clearance, C1-smooth in between."""
    if clearance_m >= threshold_m:
        return 0.0
    if clearance_m <= 0.0:
        return 1.0
    x = (threshold_m - clearance_m) / threshold_m
    return x * x * (3.0 - 2.0 * x)


def escape_velocity_ik(
    J: np.ndarray,
    x_dot: np.ndarray,
    qdot_posture: np.ndarray,
    critical: list[CriticalPoint],
    gains: EscapeGains,
) -> np.ndarray:
    """Joint velocity (n,) for task Jacobian J (m, n), task velocity x_dot (m,).

    `qdot_posture` (n,) is projected into the null space of J (a secondary task); the escape
    rows act in the remaining null space, weighted per critical point.
    """
    n = J.shape[1]
    J_pinv = damped_pinv(J, gains.singular_floor, gains.damping_max)  # (n, m)
    null = _identity(n) - J_pinv @ J  # (n, n)
    qdot = J_pinv @ x_dot + null @ qdot_posture
    if not critical:
        return qdot
    rows = np.empty((len(critical), n))
    wanted = np.empty(len(critical))
    for i, point in enumerate(critical):
        weight = activation(point.clearance_m, gains.threshold_m)
        row = point.normal @ point.jacobian  # (n,) normal speed of the closest point per joint
        escape_speed = gains.escape_speed_m_s * weight + float(
            point.normal @ point.obstacle_velocity_m_s
        )
        rows[i] = weight * (row @ null)
        wanted[i] = weight * (escape_speed - float(row @ qdot))
    return qdot + damped_pinv(rows, gains.singular_floor, gains.damping_max) @ wanted


def clearance_rate_floor(point: CriticalPoint, gains: EscapeGains) -> float:
    """Lowest allowed d_dot of the link point along n (velocity damper, NEO style) [m/s].

    The bound is divided by the activation a_n(d), so it comes in from minus infinity at the
    threshold (no jump in theta_dot when a distance crosses it) and is the plain damper
    -k (d - d_stop) at contact.
    """
    margin_m = point.clearance_m - gains.stop_distance_m
    weight = max(activation(point.clearance_m, gains.threshold_m), 1e-12)
    return -gains.damper_gain_1_s * margin_m / weight + float(
        point.normal @ point.obstacle_velocity_m_s
    )


def project_safe(
    qdot: np.ndarray,
    critical: list[CriticalPoint],
    gains: EscapeGains,
    qdot_lower: np.ndarray,
    qdot_upper: np.ndarray,
    iterations: int = 4,
) -> np.ndarray:
    """Smallest change of qdot that meets the clearance dampers and the joint-velocity box.

    Alternating projections: the violated damper half-spaces (least-squares correction) and the box
    from the joint position limits. A few rounds suffice for the handful of active constraints.
    """
    rows = [point.normal @ point.jacobian for point in critical]
    floors = [clearance_rate_floor(point, gains) for point in critical]
    out = np.clip(qdot, qdot_lower, qdot_upper)
    for _ in range(iterations):
        violated = [i for i, row in enumerate(rows) if float(row @ out) < floors[i] - 1e-12]
        if not violated:
            break
        A = np.array([rows[i] for i in violated])
        deficit = np.array([floors[i] - float(rows[i] @ out) for i in violated])
        out = out + damped_pinv(A, gains.singular_floor, gains.damping_max) @ deficit
        out = np.clip(out, qdot_lower, qdot_upper)
    return out


def scale_to_speed_limit(qdot: np.ndarray, max_speed_rad_s: float) -> tuple[np.ndarray, float]:
    """Uniformly scale qdot so no joint exceeds the limit; returns (qdot, scale <= 1)."""
    peak = float(np.max(np.abs(qdot))) if qdot.size else 0.0
    if peak <= max_speed_rad_s or peak == 0.0 or not math.isfinite(peak):
        return qdot, 1.0
    scale = max_speed_rad_s / peak
    return qdot * scale, scale
