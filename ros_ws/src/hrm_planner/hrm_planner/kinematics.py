"""Pinocchio model of a `RobotSpec`: forward kinematics of the frame origins, the tool point and
Jacobians of points attached to the links.

The modified D-H transform T_{i-1,i} = RotX(alpha) TransX(a) RotZ(q + offset) TransZ(d) is split as
[RotX(alpha) TransX(a) RotZ(offset) TransZ(d)] * RotZ(q) (TransZ commutes with RotZ), so the fixed
bracket is the joint placement and q_i drives a revolute-Z joint whose origin is frame i.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from hrm_planner.robot import N_JOINTS, N_SEGMENTS, DHRow, RobotSpec

TOOL_FRAME = 'tool'


def dh_placement(row: DHRow) -> pin.SE3:
    """The fixed part of one modified D-H row: the placement of its joint in the parent frame."""
    rot_x = pin.SE3(pin.utils.rotate('x', row.alpha_rad), np.zeros(3))
    trans_x = pin.SE3(np.eye(3), np.array([row.a_m, 0.0, 0.0]))
    rot_z = pin.SE3(pin.utils.rotate('z', row.theta_offset_rad), np.zeros(3))
    trans_z = pin.SE3(np.eye(3), np.array([0.0, 0.0, row.d_m]))
    return rot_x * trans_x * rot_z * trans_z


def build_model(robot: RobotSpec) -> pin.Model:
    """A 7-joint Pinocchio model (joints `joint1`..`joint7`, revolute Z) with the tool frame."""
    model = pin.Model()
    model.name = 'hrm_7dof'
    parent = 0
    joint_frame = 0
    for i, row in enumerate(robot.dh_rows, start=1):
        parent = model.addJoint(parent, pin.JointModelRZ(), dh_placement(row), f'joint{i}')
        model.appendBodyToJoint(parent, pin.Inertia.Zero(), pin.SE3.Identity())
        joint_frame = model.addJointFrame(parent, joint_frame)
    # The tool frame hangs off joint 7's own frame, so model reductions (buildReducedModel) that
    # walk the frame tree keep it.
    model.addFrame(
        pin.Frame(
            TOOL_FRAME,
            parent,
            joint_frame,
            pin.SE3(np.eye(3), robot.tool_offset),
            pin.FrameType.OP_FRAME,
        )
    )
    return model


class ArmKinematics:
    """FK and point Jacobians of one arm, with the Pinocchio data reused between calls.

    Call `update(q_rad)` once per control step; the accessors then read the cached results.
    """

    def __init__(self, robot: RobotSpec) -> None:
        self.robot = robot
        self.model = build_model(robot)
        self.data = self.model.createData()
        self.tool_frame_id = self.model.getFrameId(TOOL_FRAME)
        self._q_rad = np.zeros(N_JOINTS)
        self._origins_m = np.zeros((N_SEGMENTS + 1, 3))  # frames 0..7 and the tool point
        self._world_J = np.zeros((6, N_JOINTS))
        self._placements = self.data.oMi  # a view of data's joint placements, read every step
        self.update(self._q_rad)

    def update(self, q_rad: np.ndarray) -> None:
        """Compute placements and joint Jacobians at q (shape (7,))."""
        self._q_rad = np.array(q_rad, dtype=float)
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, self._q_rad)
        pin.updateFramePlacement(model, data, self.tool_frame_id)
        placements = self._placements
        origins = self._origins_m
        for joint_id in range(1, N_JOINTS + 1):
            origins[joint_id] = placements[joint_id].translation
        origins[N_SEGMENTS] = data.oMf[self.tool_frame_id].translation
        # Column i: joint i's twist in the world frame at the world origin, [v; w] (6, 7).
        self._world_J = data.J

    @property
    def q_rad(self) -> np.ndarray:
        """The configuration of the last update, shape (7,)."""
        return self._q_rad

    @property
    def origins_m(self) -> np.ndarray:
        """World positions of frames 0..7 and of the tool point, shape (9, 3)."""
        return self._origins_m

    @property
    def tool_position_m(self) -> np.ndarray:
        """World position of the tool point, shape (3,)."""
        return self._origins_m[N_SEGMENTS]

    def segment_endpoints_m(self) -> tuple[np.ndarray, np.ndarray]:
        """Segment k joins frame k to frame k+1 (k = 0..7): (p_a (8, 3), p_b (8, 3))."""
        return self._origins_m[:-1], self._origins_m[1:]

    def point_jacobian(self, segment_index: int, point_world_m: np.ndarray) -> np.ndarray:
        """Linear Jacobian (3, 7) of a point rigidly attached to segment k (moving with joint k).

        Segment k lies in the body of joint k: the origin of frame k+1 is fixed in frame k.
        Segment 0 is the base column and never moves.
        """
        if segment_index == 0:
            return np.zeros((3, N_JOINTS))
        # Point velocity v + w x p: joints after segment k do not move it.
        J = self._world_J[:, :segment_index]
        linear = J[:3] - pin.skew(point_world_m) @ J[3:]
        if segment_index == N_JOINTS:
            return linear
        out = np.zeros((3, N_JOINTS))
        out[:, :segment_index] = linear
        return out

    def tool_jacobian(self) -> np.ndarray:
        """Linear Jacobian (3, 7) of the tool point."""
        return self.point_jacobian(N_JOINTS, self.tool_position_m)

    def tool_position_at(self, q_rad: np.ndarray) -> np.ndarray:
        """Tool point for a configuration, without disturbing the cached step state."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, np.asarray(q_rad, dtype=float))
        return data.oMf[self.tool_frame_id].translation.copy()
