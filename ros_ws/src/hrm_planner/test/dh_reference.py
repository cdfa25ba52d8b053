"""An FK written independently in plain numpy from the modified D-H table: the tests' reference."""

from __future__ import annotations

import math

import numpy as np


def dh_transform(alpha_rad: float, a_m: float, theta_rad: float, d_m: float) -> np.ndarray:
    """T_{i-1,i} = RotX(alpha) TransX(a) RotZ(theta) TransZ(d), written out element by element."""
    ca, sa = math.cos(alpha_rad), math.sin(alpha_rad)
    ct, st = math.cos(theta_rad), math.sin(theta_rad)
    return np.array(
        [
            [ct, -st, 0.0, a_m],
            [st * ca, ct * ca, -sa, -sa * d_m],
            [st * sa, ct * sa, ca, ca * d_m],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def frame_origins(
    rows: list[tuple[float, float, float, float]], tool_offset_m: np.ndarray, q_rad: np.ndarray
) -> np.ndarray:
    """Origins of frames 0..7 and the tool point (9, 3); rows are (alpha, a, offset, d)."""
    T = np.eye(4)
    points = [T[:3, 3].copy()]
    for (alpha, a, offset, d), q in zip(rows, q_rad, strict=True):
        T = T @ dh_transform(alpha, a, q + offset, d)
        points.append(T[:3, 3].copy())
    points.append((T @ np.append(tool_offset_m, 1.0))[:3])
    return np.array(points)
