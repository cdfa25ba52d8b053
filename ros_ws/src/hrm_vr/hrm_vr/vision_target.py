"""The target state from a seen module: the joint state whose tool frame is at the grasp pose,
the module's frame moved back `standoff_m` along its z (where the scenario's q_target puts the
tool by construction, see scene.py).

This closes the machine-vision baseline: marks -> PnP -> T_cam_module -> T_world_module (through
the camera pose of the state the image was taken at) -> grasp pose -> joint state. The inverse
kinematics is Gauss-Newton with a little damping (Levenberg-Marquardt) on the 6-D frame error
log6(T_tool^-1 T_goal) over the scenario's moving joints only, with the exact Jacobian of that
error (-Jlog6 J_LOCAL), so it converges quadratically to a reachable pose and to the
least-squares pose when the goal cannot be reached exactly: on the paper's planar table only
joints 3-5 move, and a pose estimated from the video is never exactly in the arm's plane.
Position and rotation residuals are weighed with a length (metres per radian): by default the
standoff, so a rotation residual counts as the displacement it causes at the module's face.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hrm_planner.robot import N_JOINTS
from hrm_planner.scenario import Scenario
from hrm_vr.camera import CameraRig
from hrm_vr.scene import translation

RESIDUAL_STOP = 1e-10  # weighted 6-D error norm at which the iteration stops
STEP_STOP_RAD = 1e-13  # a step smaller than this: stationary (the least-squares optimum)
MAX_STEP_RAD = 0.5  # largest change of one joint in one iteration
DAMPING = 1e-9  # Levenberg-Marquardt damping, relative to the largest diagonal term


class TargetStateError(RuntimeError):
    """The inverse kinematics did not reach the grasp pose within the tolerances."""

    def __init__(self, message: str, result: TargetStateResult) -> None:
        super().__init__(message)
        self.result = result


@dataclass(frozen=True)
class TargetStateResult:
    """The best joint state found and how far its tool frame is from the grasp pose."""

    q_rad: np.ndarray  # (7,), locked joints at their locked values
    position_error_m: float  # tool point to grasp point
    orientation_error_rad: float  # angle of the remaining rotation
    iterations: int
    converged: bool  # both errors within the tolerances


def grasp_pose(scenario: Scenario, T_world_module: np.ndarray) -> np.ndarray:
    """T_world_tool (4x4) at which the tool grasps a module at T_world_module."""
    return _checked_pose(T_world_module, 'T_world_module') @ translation(
        0.0, 0.0, -scenario.target_object.standoff_m
    )


def module_pose_from_camera(
    camera_rig: CameraRig, q_rad: np.ndarray, T_cam_module: np.ndarray
) -> np.ndarray:
    """T_world_module (4x4) of a module seen at T_cam_module from the state q."""
    return camera_rig.camera_pose(q_rad) @ _checked_pose(T_cam_module, 'T_cam_module')


def target_state_from_module(
    camera_rig: CameraRig,
    scenario: Scenario,
    T_world_module: np.ndarray,
    q_seed_rad: np.ndarray,
    *,
    position_tolerance_m: float = 1e-4,
    orientation_tolerance_rad: float = 1e-3,
    orientation_weight_m: float | None = None,
    max_iterations: int = 200,
    strict: bool = True,
) -> TargetStateResult:
    """The joint state (moving joints from the seed, locked joints at their values, within the
    joint limits) whose tool frame is nearest the grasp pose of the module.

    strict: raise TargetStateError (carrying the result) when a residual exceeds its tolerance;
    otherwise return the least-squares state with converged=False.
    """
    T_goal = grasp_pose(scenario, T_world_module)
    seed = np.asarray(q_seed_rad, dtype=float)
    if seed.shape != (N_JOINTS,) or not np.all(np.isfinite(seed)):
        raise ValueError(f'q_seed_rad must be {N_JOINTS} finite angles, got {seed!r}')
    weight_m = (
        scenario.target_object.standoff_m
        if orientation_weight_m is None
        else float(orientation_weight_m)
    )
    if not weight_m > 0.0:
        raise ValueError(f'orientation_weight_m must be > 0, got {weight_m}')
    weights = np.array([1.0, 1.0, 1.0, weight_m, weight_m, weight_m])
    moving = np.array([j - 1 for j in scenario.moving_joints], dtype=int)
    lower, upper = scenario.joint_limits_rad[:, 0], scenario.joint_limits_rad[:, 1]
    q = np.clip(seed, lower, upper)
    for joint, value in scenario.locked_joints_rad.items():
        q[joint - 1] = value
    model, data, frame_id = camera_rig.model, camera_rig.data, camera_rig.tool_frame_id
    goal = pin.SE3(T_goal[:3, :3], T_goal[:3, 3])
    iterations = 0
    for iterations in range(1, max_iterations + 1):  # noqa: B007 (reported after the loop)
        pin.framesForwardKinematics(model, data, q)
        tool_to_goal = data.oMf[frame_id].actInv(goal)
        error = weights * pin.log6(tool_to_goal).vector
        if np.linalg.norm(error) < RESIDUAL_STOP or moving.size == 0:
            break
        jacobian = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL)
        # d log6(T^-1 G) / dq = -Jlog6((T^-1 G)^-1) J_local
        jacobian = -(pin.Jlog6(tool_to_goal.inverse()) @ jacobian[:, moving])
        jacobian *= weights[:, None]
        normal = jacobian.T @ jacobian
        normal += DAMPING * max(float(np.max(np.diag(normal))), 1e-12) * np.eye(moving.size)
        step = -np.linalg.solve(normal, jacobian.T @ error)
        largest = float(np.max(np.abs(step)))
        if largest > MAX_STEP_RAD:
            step *= MAX_STEP_RAD / largest
        q_next = q.copy()
        q_next[moving] = np.clip(q[moving] + step, lower[moving], upper[moving])
        moved = float(np.max(np.abs(q_next - q)))
        q = q_next
        if moved < STEP_STOP_RAD:
            break
    pin.framesForwardKinematics(model, data, q)
    tool_to_goal = data.oMf[frame_id].actInv(goal)
    position_error_m = float(np.linalg.norm(data.oMf[frame_id].translation - goal.translation))
    orientation_error_rad = float(np.linalg.norm(pin.log3(tool_to_goal.rotation)))
    converged = (
        position_error_m <= position_tolerance_m
        and orientation_error_rad <= orientation_tolerance_rad
    )
    result = TargetStateResult(q, position_error_m, orientation_error_rad, iterations, converged)
    if strict and not converged:
        raise TargetStateError(
            f'no joint state of the moving joints {list(scenario.moving_joints)} reaches the '
            f'grasp pose: best residual {position_error_m:.3g} m / '
            f'{orientation_error_rad:.3g} rad after {iterations} iterations (tolerances '
            f'{position_tolerance_m:g} m / {orientation_tolerance_rad:g} rad)',
            result,
        )
    return result


def _checked_pose(T: np.ndarray, name: str) -> np.ndarray:
    """A finite rigid 4x4 transform, or ValueError."""
    pose = np.asarray(T, dtype=float)
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise ValueError(f'{name} must be a finite 4x4 matrix')
    rotation = pose[:3, :3]
    if (
        not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6)
        or np.linalg.det(rotation) <= 0.0
        or not np.allclose(pose[3], (0, 0, 0, 1))
    ):
        raise ValueError(f'{name} is not a rigid transform')
    return pose
