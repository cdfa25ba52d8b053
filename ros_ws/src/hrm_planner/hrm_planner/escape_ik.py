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
  inside their limits; speed limits then scale the whole vector uniformly (direction
  preserved), and where the damper and the box conflict it is scaled further toward zero, so
  that no clearance closes past its damper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EscapeGains:
    """Gains of the escape term and of its safety projection."""

    threshold_m: float  # the paper's "threshold" distance: escape is active below it
    escape_speed_m_s: float = 0.04  # a_o at zero clearance; scaled by the activation below
    stop_distance_m: float = 0.005  # the damper never lets clearance close below this
    hard_stop_distance_m: float = 0.001  # nor, where the damper cannot be met, below this
    damper_gain_1_s: float = 0.5  # allowed closing speed per metre of clearance above stop
    singular_floor: float = 0.05  # singular value below which damping starts
    damping_max: float = 0.05  # damping at a zero singular value


@dataclass(frozen=True)
class CriticalPoints:
    """The (segment, obstacle) pairs below the threshold, one row each, as the IK needs them.

    Eq. 8 and the damper use a pair's point Jacobian J only through n^T J (the escape row along
    the distance normal), so that row is all that is kept, stacked for every pair.
    """

    # d(clearance)/dt per joint velocity, n^T J of each pair's link point (c, n)
    normal_rows: np.ndarray
    clearances_m: tuple[float, ...]  # (c,)
    obstacle_normal_speeds_m_s: np.ndarray  # (c,) obstacle velocity along each normal

    def __post_init__(self) -> None:
        count = len(self.clearances_m)
        if self.normal_rows.shape[0] != count or self.obstacle_normal_speeds_m_s.shape != (count,):
            raise ValueError(
                f'CriticalPoints needs one row and one speed per clearance ({count}), got rows '
                f'{self.normal_rows.shape} and speeds {self.obstacle_normal_speeds_m_s.shape}'
            )

    def __len__(self) -> int:
        return len(self.clearances_m)


def damped_pinv(A: np.ndarray, singular_floor: float, damping_max: float) -> np.ndarray:
    """Damped least-squares inverse of A (m, n) -> (n, m), m <= n.

    Damping is zero while the smallest singular value exceeds `singular_floor` (an exact
    pseudo-inverse there) and grows smoothly to `damping_max` at a singular configuration:
    A+ = A^T (A A^T + lambda^2 I)^-1. Up to three rows (every control step) the Gram matrix is
    inverted in closed form, which costs a fraction of an SVD.
    """
    m = A.shape[0]
    if A.size == 0:
        return np.zeros((A.shape[1], m))
    gram = A @ A.T
    if m > 3:
        s_min_sq = float(np.linalg.eigvalsh(gram)[0])
        return np.linalg.solve(
            gram + _damping_sq(s_min_sq, singular_floor, damping_max) * np.eye(m), A
        ).T
    g = gram.tolist()
    if m == 1:
        s_min_sq = g[0][0]
        return A.T / (s_min_sq + _damping_sq(s_min_sq, singular_floor, damping_max))
    if m == 2:
        (a, b), (_, c) = g
        s_min_sq = 0.5 * (a + c - math.hypot(a - c, 2.0 * b))
        damping_sq = _damping_sq(s_min_sq, singular_floor, damping_max)
        a, c = a + damping_sq, c + damping_sq
        det = a * c - b * b
        return A.T @ np.array([[c / det, -b / det], [-b / det, a / det]])
    damping_sq = _damping_sq(_smallest_eigenvalue_3(g), singular_floor, damping_max)
    return A.T @ _inverse_symmetric_3(g, damping_sq)


def _damping_sq(s_min_sq: float, singular_floor: float, damping_max: float) -> float:
    """lambda^2 for the smallest squared singular value: 0 above the floor, damping_max^2 at 0."""
    floor_sq = singular_floor * singular_floor
    if s_min_sq >= floor_sq:
        return 0.0
    return (1.0 - max(s_min_sq, 0.0) / floor_sq) * damping_max * damping_max


def _smallest_eigenvalue_3(g: list[list[float]]) -> float:
    """Smallest eigenvalue of a symmetric 3x3 matrix (nested lists), trigonometric closed form."""
    (a, b, c), (_, d, e), (_, _, f) = g
    off = b * b + c * c + e * e
    mean = (a + d + f) / 3.0
    a, d, f = a - mean, d - mean, f - mean
    p = math.sqrt((a * a + d * d + f * f + 2.0 * off) / 6.0)
    if p == 0.0:
        return mean
    det = a * (d * f - e * e) - b * (b * f - e * c) + c * (b * e - d * c)
    r = min(max(det / (2.0 * p * p * p), -1.0), 1.0)
    return mean + 2.0 * p * math.cos(math.acos(r) / 3.0 + 2.0 * math.pi / 3.0)


def _inverse_symmetric_3(g: list[list[float]], diagonal_add: float) -> np.ndarray:
    """(G + diagonal_add I)^-1 of a symmetric 3x3 G (nested lists), by its adjugate."""
    (a, b, c), (_, d, e), (_, _, f) = g
    a, d, f = a + diagonal_add, d + diagonal_add, f + diagonal_add
    c00, c01, c02 = d * f - e * e, c * e - b * f, b * e - c * d
    c11, c12, c22 = a * f - c * c, b * c - a * e, a * d - b * b
    inv_det = 1.0 / (a * c00 + b * c01 + c * c02)
    return np.array(
        [
            [c00 * inv_det, c01 * inv_det, c02 * inv_det],
            [c01 * inv_det, c11 * inv_det, c12 * inv_det],
            [c02 * inv_det, c12 * inv_det, c22 * inv_det],
        ]
    )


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
    critical: CriticalPoints | None,
    gains: EscapeGains,
) -> np.ndarray:
    """Joint velocity (n,) for task Jacobian J (m, n), task velocity x_dot (m,).

    `qdot_posture` (n,) is projected into the null space of J (a secondary task); the escape
    rows act in the remaining null space, weighted per critical point (None: there are none).
    """
    J_pinv = damped_pinv(J, gains.singular_floor, gains.damping_max)  # (n, m)
    # The null-space projector N = I - J+ J is applied as v - J+ (J v): no (n, n) matrix.
    qdot = J_pinv @ (x_dot - J @ qdot_posture) + qdot_posture
    if critical is None:
        return qdot
    weights = np.array([activation(d, gains.threshold_m) for d in critical.clearances_m])
    rows = critical.normal_rows  # (c, n) normal speed per joint
    escape_speed = gains.escape_speed_m_s * weights + critical.obstacle_normal_speeds_m_s
    rows_null = (rows - (rows @ J_pinv) @ J) * weights[:, None]  # weighted rows of J_o N
    wanted = weights * (escape_speed - rows @ qdot)
    return qdot + damped_pinv(rows_null, gains.singular_floor, gains.damping_max) @ wanted


def clearance_rate_floors(
    critical: CriticalPoints, gains: EscapeGains, stop_distance_m: float | None = None
) -> np.ndarray:
    """Lowest allowed d_dot of each link point along its n (velocity damper, NEO style) [m/s].

    The bound is divided by the activation a_n(d), so it comes in from minus infinity at the
    threshold (no jump in theta_dot when a distance crosses it) and is the plain damper
    -k (d - d_stop) at contact. d_stop is the gains' stop distance unless given.
    """
    if stop_distance_m is None:
        stop_distance_m = gains.stop_distance_m
    speeds = critical.obstacle_normal_speeds_m_s.tolist()
    return np.array(
        [
            _damper_floor(d, v, gains, stop_distance_m)
            for d, v in zip(critical.clearances_m, speeds, strict=True)
        ]
    )


def _damper_floor(
    clearance_m: float, obstacle_speed_m_s: float, gains: EscapeGains, stop_distance_m: float
) -> float:
    """One point's floor of clearance_rate_floors."""
    weight = max(activation(clearance_m, gains.threshold_m), 1e-12)
    return -gains.damper_gain_1_s * (clearance_m - stop_distance_m) / weight + obstacle_speed_m_s


def project_safe(
    qdot: np.ndarray,
    critical: CriticalPoints | None,
    gains: EscapeGains,
    qdot_lower: np.ndarray,
    qdot_upper: np.ndarray,
    iterations: int = 4,
) -> np.ndarray:
    """Smallest change of qdot that meets the clearance dampers and the joint-velocity box.

    Alternating projections: the violated damper half-spaces (least-squares correction) and the box
    from the joint position limits. A few rounds suffice for the handful of active constraints.
    """
    out = np.minimum(np.maximum(qdot, qdot_lower), qdot_upper)
    if critical is None:
        return out
    rows = critical.normal_rows  # (c, n)
    floors = clearance_rate_floors(critical, gains)
    for _ in range(iterations):
        deficit = floors - rows @ out
        violated = deficit > 1e-12
        if not violated.any():
            break
        correction = damped_pinv(rows[violated], gains.singular_floor, gains.damping_max)
        out = np.minimum(np.maximum(out + correction @ deficit[violated], qdot_lower), qdot_upper)
    return out


def limit_closing(
    qdot: np.ndarray, critical: CriticalPoints | None, gains: EscapeGains
) -> tuple[np.ndarray, float]:
    """The command scaled toward zero until no pair closes faster than a second damper allows,
    one that stops at the hard stop distance, and none under it closes at all; returns
    (qdot, scale <= 1).

    Applied to the final command (after the speed limit), for what project_safe cannot always
    do: meet every damper and the joint box at once. A link squeezed between two obstacles, or
    pressed by one against a joint limit, crept under the stop distance and was then driven
    into contact at about 10 mm/s. Zero velocity closes no clearance and lies inside the joint
    box, so some scale in [0, 1] always meets these bounds: the arm stops short of the obstacle
    (a stalled run) rather than touching it. Between the two stop distances the arm may still
    creep, so a run that slides along an obstacle goes on.
    """
    if critical is None:
        return qdot, 1.0
    scale = 1.0
    speeds = (critical.normal_rows @ qdot).tolist()
    obstacle_speeds = critical.obstacle_normal_speeds_m_s.tolist()
    for speed, d, v in zip(speeds, critical.clearances_m, obstacle_speeds, strict=True):
        if speed >= 0.0:  # the bound is at most 0: an opening pair meets it (most of them)
            continue
        allowed = min(_damper_floor(d, v, gains, gains.hard_stop_distance_m), 0.0)
        if speed < allowed - 1e-12:
            scale = min(scale, allowed / speed)
    if scale == 1.0:
        return qdot, 1.0
    return qdot * scale, scale


def scale_to_speed_limit(qdot: np.ndarray, max_speed_rad_s: float) -> tuple[np.ndarray, float]:
    """Uniformly scale qdot so no joint exceeds the limit; returns (qdot, scale <= 1)."""
    values = qdot.tolist()
    peak = max(map(abs, values), default=0.0)
    if peak <= max_speed_rad_s or not all(map(math.isfinite, values)):
        return qdot, 1.0
    scale = max_speed_rad_s / peak
    return qdot * scale, scale
