"""Pinocchio FK and Jacobians against an independent numpy D-H FK and finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from dh_reference import frame_origins
from hypothesis import given, settings
from hypothesis import strategies as st

from hrm_planner.kinematics import ArmKinematics
from hrm_planner.robot import DHRow, RobotSpec, default_robot_spec

angles = st.lists(st.floats(-4.7, 4.7), min_size=7, max_size=7)


def _rows(robot: RobotSpec) -> list[tuple[float, float, float, float]]:
    return [(r.alpha_rad, r.a_m, r.theta_offset_rad, r.d_m) for r in robot.dh_rows]


def random_robot(seed: int) -> RobotSpec:
    """A random 7-row modified D-H arm (lengths up to 1 m, any angles)."""
    rng = np.random.default_rng(seed)
    rows = tuple(
        DHRow(
            rng.uniform(-np.pi, np.pi),
            rng.uniform(0, 1),
            rng.uniform(-np.pi, np.pi),
            rng.uniform(-0.5, 0.5),
        )
        for _ in range(7)
    )
    return RobotSpec(rows, tuple(rng.uniform(0.01, 0.1, 8)), tuple(rng.uniform(-0.2, 0.2, 3)))


@settings(max_examples=60, deadline=None)
@given(q=angles, seed=st.integers(0, 10_000))
def test_fk_matches_independent_dh(q: list[float], seed: int) -> None:
    """Every frame origin and the tool point match the numpy D-H FK to 1e-12 m."""
    robot = random_robot(seed)
    k = ArmKinematics(robot)
    k.update(np.array(q))
    expected = frame_origins(_rows(robot), robot.tool_offset, np.array(q))
    np.testing.assert_allclose(k.origins_m, expected, atol=1e-12)


@pytest.mark.parametrize('seed', range(5))
def test_point_jacobian_matches_finite_differences(seed: int) -> None:
    """The Jacobian of a point on each segment equals central differences of the reference FK."""
    robot = random_robot(seed)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-3, 3, 7)
    k = ArmKinematics(robot)
    k.update(q)
    eps = 1e-6
    for segment in range(1, 8):
        fraction = rng.uniform()

        def point(qq: np.ndarray, seg: int = segment, f: float = fraction) -> np.ndarray:
            o = frame_origins(_rows(robot), robot.tool_offset, qq)
            return o[seg] + f * (o[seg + 1] - o[seg])

        numeric = np.column_stack(
            [(point(q + eps * e) - point(q - eps * e)) / (2 * eps) for e in np.eye(7)]
        )
        np.testing.assert_allclose(k.point_jacobian(segment, point(q)), numeric, atol=1e-7)


def test_segment_zero_never_moves() -> None:
    """The base column's Jacobian is zero."""
    k = ArmKinematics(default_robot_spec())
    assert not k.point_jacobian(0, np.array([0.0, 0.0, 0.1])).any()


def test_default_arm_paper_configuration_is_planar() -> None:
    """With joints 1, 2, 6, 7 at 0, -180, 0, 90 deg, joints 3-5 keep the arm in one plane."""
    k = ArmKinematics(default_robot_spec())
    rng = np.random.default_rng(3)
    normals = []
    for _ in range(5):
        q = np.radians([0, -180, 0, 0, 0, 0, 90])
        q[2:5] = rng.uniform(-2, 2, 3)
        k.update(q)
        J = k.tool_jacobian()[:, 2:5]
        u, s, _ = np.linalg.svd(J)
        assert s[2] < 1e-12 * s[0]
        normals.append(u[:, 2] * np.sign(u[:, 2] @ u[:, 2].round(6)))
    for n in normals[1:]:
        assert abs(abs(n @ normals[0]) - 1.0) < 1e-12


def test_tool_position_at_leaves_step_state() -> None:
    """tool_position_at does not disturb the cached configuration."""
    k = ArmKinematics(default_robot_spec())
    k.update(np.full(7, 0.3))
    before = k.tool_position_m.copy()
    k.tool_position_at(np.zeros(7))
    np.testing.assert_array_equal(k.tool_position_m, before)


def test_tool_positions_at_is_the_independent_fk_and_leaves_step_state() -> None:
    """The batch of tool points equals the numpy D-H FK of each configuration (the tool point:
    frame 8), in order; the cached step state is untouched."""
    robot = default_robot_spec()
    k = ArmKinematics(robot)
    k.update(np.full(7, 0.3))
    before = k.origins_m.copy()
    q = np.random.default_rng(7).uniform(-4.7, 4.7, (50, 7))
    expected = np.array([frame_origins(_rows(robot), robot.tool_offset, x)[-1] for x in q])
    np.testing.assert_allclose(k.tool_positions_at(q), expected, atol=1e-12)
    np.testing.assert_array_equal(k.origins_m, before)
    assert k.tool_positions_at(np.empty((0, 7))).shape == (0, 3)


def test_tool_frame_survives_model_reduction() -> None:
    """Locking joints 1, 2, 6, 7 (pin.buildReducedModel) keeps the tool frame at the same pose."""
    k = ArmKinematics(default_robot_spec())
    q = np.radians([0.0, -180.0, 20.0, -40.0, 30.0, 0.0, 90.0])
    reduced = pin.buildReducedModel(k.model, [1, 2, 6, 7], q)
    data = reduced.createData()
    pin.framesForwardKinematics(reduced, data, q[2:5])
    np.testing.assert_allclose(
        data.oMf[reduced.getFrameId('tool')].translation, k.tool_position_at(q), atol=1e-12
    )


@pytest.mark.parametrize('seed', range(5))
def test_normal_rows_equal_normal_times_point_jacobian(seed: int) -> None:
    """normal_rows gives n^T point_jacobian(k, p) of each (segment, point, normal), base segment
    and tool segment included, to 1e-12."""
    robot = random_robot(seed)
    rng = np.random.default_rng(seed)
    k = ArmKinematics(robot)
    k.update(rng.uniform(-3, 3, 7))
    segments = [0, *rng.integers(1, 8, 12).tolist(), 7]
    points = [rng.normal(0.0, 0.5, 3) for _ in segments]
    normals = [n / np.linalg.norm(n) for n in rng.normal(size=(len(segments), 3))]
    rows = k.normal_rows(segments, points, normals)
    expected = np.array(
        [n @ k.point_jacobian(s, p) for s, p, n in zip(segments, points, normals, strict=True)]
    )
    assert rows.shape == (len(segments), 7)
    np.testing.assert_allclose(rows, expected, rtol=0.0, atol=1e-12)
    assert not rows[0].any()  # the base column never moves


def test_update_reads_the_current_placements() -> None:
    """After each of several updates the origins are the placements Pinocchio just computed."""
    k = ArmKinematics(random_robot(7))
    rng = np.random.default_rng(7)
    for _ in range(5):
        k.update(rng.uniform(-3, 3, 7))
        data = k.model.createData()
        pin.framesForwardKinematics(k.model, data, k.q_rad)
        expected = [data.oMi[j].translation for j in range(8)]
        expected.append(data.oMf[k.tool_frame_id].translation)
        np.testing.assert_array_equal(k.origins_m, np.array(expected))
