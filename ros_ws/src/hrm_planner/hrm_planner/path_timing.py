"""A joint path consistent with the tool path, and its fastest timing within the speed limits.

Tracking a straight tool line while the posture is pulled along the joint-space line fights
itself when the task flips the elbow (the paper's joint 4 goes from -74 to +41 deg): the two
references disagree and the speed limit then stalls the motion. So before moving, the tool path is
swept once with the same differential IK (task exactly, joint-line pull in the null space), giving
a joint path q(sigma) that is consistent with the tool path. Its timing is the time-optimal one for
joint speed and acceleration bounds along that fixed path (forward/backward passes on sigma_dot^2).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

import numpy as np

from hrm_planner.escape_ik import damped_pinv
from hrm_planner.kinematics import ArmKinematics
from hrm_planner.tool_path import ToolPath, node_slopes, sample_uniform


@dataclass(frozen=True)
class JointPath:
    """q(sigma) on a uniform grid: sigma (M,), q_rad (M, 7)."""

    sigma: np.ndarray
    q_rad: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, '_slopes', node_slopes(self.q_rad))

    def at(self, sigma: float) -> tuple[np.ndarray, np.ndarray]:
        """(q (7,), dq/dsigma (7,))."""
        return sample_uniform(self.q_rad, self._slopes, sigma)


def sweep_joint_path(
    kinematics: ArmKinematics,
    tool_path: ToolPath,
    q_start_rad: np.ndarray,
    q_goal_rad: np.ndarray,
    active: np.ndarray,
    task_basis_of,
    limits_rad: np.ndarray,
    posture_pull: float = 1.0,
    singular_floor: float = 0.05,
    damping_max: float = 0.05,
) -> JointPath:
    """Follow the tool path with differential IK from q_start, pulled toward the joint line.

    `task_basis_of(J_active)` gives the task subspace basis (3, r), as the controller uses it.
    The model's cached state is restored afterwards.
    """
    q_saved = kinematics.q_rad.copy()
    sigma = np.linspace(0.0, 1.0, len(tool_path.points_m))
    q = np.array(q_start_rad, dtype=float)
    path = [q.copy()]
    lo, hi = limits_rad[active, 0], limits_rad[active, 1]
    for s in sigma[1:]:
        x_target, _ = tool_path.at(float(s))
        q_line = q_start_rad + s * (q_goal_rad - q_start_rad)
        for _ in range(2):
            kinematics.update(q)
            J_tool = kinematics.tool_jacobian()[:, active]
            basis = task_basis_of(J_tool)
            J = basis.T @ J_tool
            J_pinv = damped_pinv(J, singular_floor, damping_max)
            null = np.eye(J.shape[1]) - J_pinv @ J
            error = basis.T @ (x_target - kinematics.tool_position_m)
            step = J_pinv @ error + posture_pull * (null @ (q_line - q)[active])
            q[active] = np.clip(q[active] + step, lo, hi)
        path.append(q.copy())
    kinematics.update(q_saved)
    q_path = np.array(path)
    # Close the small null-space gap to the target configuration over the last fifth of the path.
    blend = np.clip((sigma - 0.8) / 0.2, 0.0, 1.0)
    blend = blend * blend * (3.0 - 2.0 * blend)
    q_path += np.outer(blend, q_goal_rad - q_path[-1])
    return JointPath(sigma, q_path)


@dataclass(frozen=True)
class PathTiming:
    """sigma as a function of time: grid sigma (M,), time t_s (M,), rate sigma_dot (M,)."""

    sigma: np.ndarray
    t_s: np.ndarray
    sigma_dot: np.ndarray

    def __post_init__(self) -> None:
        # Python lists for `at`, which runs every control step: bisect and float arithmetic.
        object.__setattr__(
            self, '_lists', (self.sigma.tolist(), self.t_s.tolist(), self.sigma_dot.tolist())
        )

    @property
    def duration_s(self) -> float:
        """Time to the end of the path [s]."""
        return float(self.t_s[-1])

    def at(self, tau_s: float) -> tuple[float, float]:
        """(sigma, d sigma / d tau) at reference time tau."""
        sigma, t, sigma_dot = self._lists
        if tau_s >= t[-1]:
            return 1.0, 0.0
        if tau_s <= 0.0:
            return 0.0, sigma_dot[0]
        i = bisect.bisect_right(t, tau_s) - 1
        f = (tau_s - t[i]) / (t[i + 1] - t[i])
        rate = (1 - f) * sigma_dot[i] + f * sigma_dot[i + 1]
        # Constant acceleration on the interval: sigma(t) exact for the trapezoid rule used.
        return sigma[i] + (tau_s - t[i]) * 0.5 * (sigma_dot[i] + rate), rate


def smooth_corners(q_rad: np.ndarray, width: int) -> np.ndarray:
    """Round the corners of a sampled joint polyline (M, 7) with a Hann window of `width`
    samples; the end points stay where they are. A corner would ask for a velocity jump."""
    half = width // 2  # the window is 2 * half + 1 samples, centred
    if half < 1 or len(q_rad) <= half + 1:
        return q_rad
    window = np.hanning(2 * half + 3)[1:-1]
    window /= window.sum()
    # Point reflection about each end keeps a straight end piece straight, ends included.
    head = 2.0 * q_rad[0] - q_rad[half:0:-1]
    tail = 2.0 * q_rad[-1] - q_rad[-2 : -half - 2 : -1]
    padded = np.concatenate([head, q_rad, tail])
    return np.column_stack(
        [np.convolve(padded[:, j], window, mode='valid') for j in range(q_rad.shape[1])]
    )


def time_optimal_timing(
    path: JointPath, max_speed_rad_s: float, max_accel_rad_s2: float
) -> PathTiming:
    """Fastest sigma(t) with every |dq/dt| <= max speed and |d2q/dt2| <~ max accel on the path."""
    dq = np.diff(path.q_rad, axis=0)  # (M-1, 7)
    dsigma = np.diff(path.sigma)  # (M-1,)
    slope = np.max(np.abs(dq), axis=1) / dsigma  # max_j |dq_j / dsigma| per interval
    slope = np.maximum(slope, 1e-9)
    cap = max_speed_rad_s / slope  # sigma_dot bound per interval
    accel = max_accel_rad_s2 / slope  # sigma_ddot bound per interval (ignoring curvature)
    n = len(path.sigma)
    bound = np.empty(n)
    bound[0], bound[-1] = 0.0, 0.0
    bound[1:-1] = np.minimum(cap[:-1], cap[1:])
    # Where the path bends, q'' sigma_dot^2 alone must stay within the acceleration bound.
    curvature = (
        np.max(np.abs(np.diff(path.q_rad, n=2, axis=0)), axis=1)
        / (0.5 * (dsigma[:-1] + dsigma[1:])) ** 2
    )  # max_j |d2q_j / dsigma2| at interior points
    with np.errstate(divide='ignore'):
        bound[1:-1] = np.minimum(bound[1:-1], np.sqrt(max_accel_rad_s2 / curvature))
    v_sq = bound**2
    for i in range(n - 1):  # forward: accelerate from rest
        v_sq[i + 1] = min(v_sq[i + 1], v_sq[i] + 2.0 * accel[i] * dsigma[i])
    for i in range(n - 2, -1, -1):  # backward: come to rest at the end
        v_sq[i] = min(v_sq[i], v_sq[i + 1] + 2.0 * accel[i] * dsigma[i])
    rate = np.sqrt(np.maximum(v_sq, 0.0))
    mean_rate = np.maximum(0.5 * (rate[:-1] + rate[1:]), 1e-12)
    t = np.concatenate([[0.0], np.cumsum(dsigma / mean_rate)])
    return PathTiming(path.sigma.copy(), t, rate)
