"""The URDF loads back through Pinocchio's parser into the same kinematics."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from test_kinematics import random_robot

from hrm_planner.kinematics import ArmKinematics
from hrm_planner.robot import default_robot_spec
from hrm_planner.urdf import robot_to_urdf

LIMITS_RAD = np.tile(np.radians([-270.0, 270.0]), (7, 1))


@pytest.mark.parametrize('seed', [None, 1, 2, 3])
def test_urdf_round_trip_same_kinematics(seed: int | None) -> None:
    """Tool and joint placements of the parsed URDF equal the D-H model's at random q."""
    robot = default_robot_spec() if seed is None else random_robot(seed)
    model = pin.buildModelFromXML(robot_to_urdf(robot, LIMITS_RAD, 0.035))
    data = model.createData()
    ours = ArmKinematics(robot)
    tool = model.getFrameId('tool')
    rng = np.random.default_rng(seed or 0)
    for _ in range(10):
        q = rng.uniform(-3, 3, 7)
        pin.framesForwardKinematics(model, data, q)
        ours.update(q)
        np.testing.assert_allclose(data.oMf[tool].translation, ours.tool_position_m, atol=1e-9)
        for j in range(1, 8):
            np.testing.assert_allclose(data.oMi[j].translation, ours.origins_m[j], atol=1e-9)


def test_urdf_limits_and_structure() -> None:
    """Seven revolute joints carry the given limits and speed; every link has geometry."""
    limits = np.radians(
        [[-10, 10], [-20, 20], [-165, -90], [-120, 120], [20, 165], [-1, 1], [-2, 2]]
    )
    root = ET.fromstring(robot_to_urdf(default_robot_spec(), limits, 0.0349))
    joints = [j for j in root.iter('joint') if j.get('type') == 'revolute']
    assert [j.get('name') for j in joints] == [f'joint{i}' for i in range(1, 8)]
    for joint, (lo, hi) in zip(joints, limits, strict=True):
        limit = joint.find('limit')
        assert float(limit.get('lower')) == pytest.approx(lo)
        assert float(limit.get('upper')) == pytest.approx(hi)
        assert float(limit.get('velocity')) == pytest.approx(0.0349)
    links = {link.get('name'): link for link in root.iter('link')}
    for name in ['base_link'] + [f'link{i}' for i in range(1, 8)]:
        assert links[name].find('collision') is not None
