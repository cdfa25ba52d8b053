"""The task subspace: its dimension from the Jacobian's rank, an orthonormal basis of it."""

from __future__ import annotations

import numpy as np
from scenarios_dir import shipped_scenario

from hrm_planner.kinematics import ArmKinematics
from hrm_planner.task_space import IDENTITY_3, generic_rank, norm, task_basis


def test_generic_rank_of_the_table_and_the_free_arm() -> None:
    """paper_fig4's three parallel joints span 2 task dimensions, any two of them still 2, one
    alone 1; the model's configuration is restored."""
    scenario = shipped_scenario('paper_fig4')
    kinematics = ArmKinematics(scenario.robot)
    q = np.array(scenario.q_initial_rad, dtype=float)
    kinematics.update(q)
    limits = scenario.joint_limits_rad
    for active_joints, rank in (((3, 4, 5), 2), ((3, 5), 2), ((4,), 1)):
        active = np.array([j in active_joints for j in range(1, 8)])
        assert generic_rank(kinematics, active, q, limits) == rank
    np.testing.assert_array_equal(kinematics.q_rad, q)


def test_task_basis_is_orthonormal_and_spans_the_jacobian() -> None:
    """Rank 2: two orthonormal columns whose projector leaves the Jacobian's columns as they
    are; rank 3: the identity."""
    rng = np.random.default_rng(3)
    J = np.outer(rng.normal(size=3), rng.normal(size=5)) + np.outer(
        rng.normal(size=3), rng.normal(size=5)
    )  # (3, 5) of rank 2
    basis = task_basis(J, 2)
    assert basis.shape == (3, 2)
    np.testing.assert_allclose(basis.T @ basis, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(basis @ (basis.T @ J), J, atol=1e-12)
    assert task_basis(J, 3) is IDENTITY_3


def test_norm_agrees_with_numpy() -> None:
    """The per-step norm equals np.linalg.norm to rounding."""
    v = np.array([3.0, -4.0, 12.0])
    assert norm(v) == 13.0 and abs(norm(v * 1e-3) - np.linalg.norm(v * 1e-3)) < 1e-18
