"""URDF of a `RobotSpec`, for /robot_description and viewers.

Joint origins are the fixed parts of the modified D-H rows (see kinematics.dh_placement), so
Pinocchio's URDF parser loads the file back into the same kinematics. Each segment capsule is drawn
as a cylinder plus two end spheres (URDF has no capsule primitive).
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from hrm_planner.kinematics import dh_placement
from hrm_planner.robot import N_JOINTS, RobotSpec

BASE_LINK = 'base_link'
TOOL_LINK = 'tool'


def _fmt(values: np.ndarray) -> str:
    return ' '.join(f'{float(v):.12g}' for v in values)


def _origin(placement: pin.SE3) -> str:
    rpy = pin.rpy.matrixToRpy(placement.rotation)
    return f'<origin xyz="{_fmt(placement.translation)}" rpy="{_fmt(rpy)}"/>'


def _capsule_visuals(start_m: np.ndarray, end_m: np.ndarray, radius_m: float) -> str:
    """Cylinder from start to end (link coordinates) and spheres at both ends."""
    parts = []
    for point in (start_m, end_m):
        for tag in ('visual', 'collision'):
            parts.append(
                f'<{tag}><origin xyz="{_fmt(point)}" rpy="0 0 0"/>'
                f'<geometry><sphere radius="{radius_m:.12g}"/></geometry></{tag}>'
            )
    axis = end_m - start_m
    length_m = float(np.linalg.norm(axis))
    if length_m > 1e-12:
        rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis / length_m)
        placement = pin.SE3(rotation.matrix(), (start_m + end_m) / 2.0)
        for tag in ('visual', 'collision'):
            parts.append(
                f'<{tag}>{_origin(placement)}<geometry><cylinder radius='
                f'"{radius_m:.12g}" length="{length_m:.12g}"/></geometry></{tag}>'
            )
    return ''.join(parts)


def robot_to_urdf(
    robot: RobotSpec,
    joint_limits_rad: np.ndarray,
    max_joint_speed_rad_s: float,
    name: str = 'hrm_7dof',
) -> str:
    """The URDF text; `joint_limits_rad` has shape (7, 2)."""
    placements = [dh_placement(row) for row in robot.dh_rows]
    # Segment k runs from frame k to frame k+1; the end of the last one is the tool point.
    segment_ends = [p.translation for p in placements[1:]] + [robot.tool_offset]
    base_end = placements[0].translation
    lines = [
        '<?xml version="1.0"?>',
        f'<robot name={quoteattr(name)}>',
        f'<link name="{BASE_LINK}">'
        f'{_capsule_visuals(np.zeros(3), base_end, robot.segment_radius_m[0])}</link>',
    ]
    parent = BASE_LINK
    for i in range(1, N_JOINTS + 1):
        link = f'link{i}'
        lower, upper = joint_limits_rad[i - 1]
        visuals = _capsule_visuals(np.zeros(3), segment_ends[i - 1], robot.segment_radius_m[i])
        lines.append(f'<link name="{link}">{visuals}</link>')
        lines.append(
            f'<joint name="joint{i}" type="revolute">'
            f'<parent link="{parent}"/><child link="{link}"/>'
            f'{_origin(placements[i - 1])}<axis xyz="0 0 1"/>'
            f'<limit lower="{lower:.12g}" upper="{upper:.12g}" effort="100" '
            f'velocity="{max_joint_speed_rad_s:.12g}"/></joint>'
        )
        parent = link
    lines.append(f'<link name="{TOOL_LINK}"/>')
    lines.append(
        f'<joint name="tool_joint" type="fixed"><parent link="{parent}"/>'
        f'<child link="{TOOL_LINK}"/>'
        f'<origin xyz="{_fmt(robot.tool_offset)}" rpy="0 0 0"/></joint>'
    )
    lines.append('</robot>')
    return '\n'.join(lines) + '\n'
