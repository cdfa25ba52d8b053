"""Pinocchio model of a `RobotSpec`: forward kinematics of the frame origins, the tool point and
Jacobians of points attached to the links.

The modified D-H transform T_{i-1,i} = RotX(alpha) TransX(a) RotZ(q + offset) TransZ(d) is split as
[RotX(alpha) TransX(a) RotZ(offset) TransZ(d)] * RotZ(q) (TransZ commutes with RotZ), so the fixed
bracket is the joint placement and q_i drives a revolute-Z joint whose origin is frame i.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from hrm_planner.robot import N_JOINTS, N_SEGMENTS, DHRow, RobotSpec

TOOL_FRAME = 'tool'
# Row k: 1 for the joints that move segment k (joints 1..k), 0 for the others, shape (8, 7).
_MOVED_BY_JOINT = np.tri(N_SEGMENTS, N_JOINTS, -1)
_MOVED_BY_JOINT.setflags(write=False)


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
        self._scratch = self.model.createData()  # tool_positions_at's, apart from the step's
        self.tool_frame_id = self.model.getFrameId(TOOL_FRAME)
        self._q_rad = np.zeros(N_JOINTS)
        self._origins_m = np.zeros((N_SEGMENTS + 1, 3))  # frames 0..7 and the tool point
        # Views of data's translations of frames 1..7 and of the tool point, and of its world
        # Jacobian (Pinocchio writes them in place): update copies them with one call.
        self._translations_m = [
            self.data.oMi[joint_id].translation for joint_id in range(1, N_JOINTS + 1)
        ]
        self._translations_m.append(self.data.oMf[self.tool_frame_id].translation)
        self._origins_out = self._origins_m[1:].reshape(-1)  # (24,) view of frames 1..8
        # Column i: joint i's twist in the world frame at the world origin, [v; w] (6, 7).
        self._world_J = self.data.J
        self.update(self._q_rad)

    def update(self, q_rad: np.ndarray) -> None:
        """Compute placements and joint Jacobians at q (shape (7,))."""
        self._q_rad = np.array(q_rad, dtype=float)
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, self._q_rad)
        pin.updateFramePlacement(model, data, self.tool_frame_id)
        np.concatenate(self._translations_m, out=self._origins_out)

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

    def normal_rows(
        self,
        segment_indices: Sequence[int],
        points_world_m: Sequence[np.ndarray],
        normals_world: Sequence[np.ndarray],
    ) -> np.ndarray:
        """n^T J (c, 7) of c points, each attached to its segment (as `point_jacobian`), with a
        direction n each: the point's speed along n per joint velocity.

        Straight from the world Jacobian, n^T (J_v - [p]x J_w) = [n; p x n]^T J, with no (3, 7)
        point Jacobian per point: what the escape rows and the dampers need.
        """
        weights = []  # (c, 6) rows [n; p x n]
        for point, normal in zip(points_world_m, normals_world, strict=True):
            px, py, pz = point.tolist()
            nx, ny, nz = normal.tolist()
            weights.append((nx, ny, nz, py * nz - pz * ny, pz * nx - px * nz, px * ny - py * nx))
        rows = np.array(weights) @ self._world_J  # (c, 7)
        rows *= _MOVED_BY_JOINT[segment_indices]  # joints after a segment do not move it
        return rows

    def tool_jacobian(self) -> np.ndarray:
        """Linear Jacobian (3, 7) of the tool point."""
        return self.point_jacobian(N_JOINTS, self.tool_position_m)

    def tool_position_at(self, q_rad: np.ndarray) -> np.ndarray:
        """Tool point for a configuration, without disturbing the cached step state."""
        return self.tool_positions_at(np.asarray(q_rad, dtype=float)[None])[0]

    def tool_positions_at(self, q_rad: np.ndarray) -> np.ndarray:
        """Tool points (n, 3) of configurations (n, 7), without disturbing the cached step
        state. One scratch Data serves every call, and only the tool frame is placed: a Data
        per configuration with every frame placed cost 27x (601 samples: 50.5 ms, now 1.9 ms)."""
        model, data, frame = self.model, self._scratch, self.tool_frame_id
        placement = data.oMf[frame].translation  # a view Pinocchio writes in place
        out = np.empty((len(q_rad), 3))
        for i, q in enumerate(np.asarray(q_rad, dtype=float)):
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacement(model, data, frame)
            out[i] = placement
        return out
