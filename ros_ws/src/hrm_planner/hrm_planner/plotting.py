"""The paper's Fig. 4: joint angles, joint angular velocities and the minimum distance over time.

Drawn on a bare matplotlib Figure with the Agg canvas: no pyplot, no display, no global backend.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from hrm_planner.geometry_errors import TrajectoryDataError


def plot_fig4(
    t_s: Sequence[float],
    q_rad: Sequence[Sequence[float]],
    moving_joints: Sequence[int],
    min_clearance_m: Sequence[float],
    threshold_m: float,
    title: str,
    out_path: str | Path,
    *,
    max_joint_speed_rad_s: float | None = None,
    dpi: int = 120,
) -> Path:
    """Write the three-panel figure as a PNG and return its path.

    Panels: angles [deg] of the moving joints (1-based indices); angular velocities [deg/s] by
    finite difference, plotted at interval midpoints, with +-max_joint_speed dashed when given;
    minimum distance [m] with the safety threshold dashed (non-finite distances are left out).
    """
    t = np.asarray(t_s, dtype=float)
    q = np.asarray(q_rad, dtype=float).reshape(len(t), -1)
    clearance = np.asarray(min_clearance_m, dtype=float)
    if clearance.shape != t.shape:
        raise TrajectoryDataError('min_clearance_m', f'shape {clearance.shape} != t_s {t.shape}')
    bad = [j for j in moving_joints if not 1 <= j <= q.shape[1]]
    if bad:
        raise TrajectoryDataError('moving_joints', f'joints {bad} outside 1..{q.shape[1]}')

    figure = Figure(figsize=(8.0, 9.0))
    FigureCanvasAgg(figure)
    angles_ax, speed_ax, distance_ax = figure.subplots(3, 1, sharex=True)
    q_deg = np.degrees(q)
    dt = np.diff(t)
    mid_t = t[:-1] + 0.5 * dt
    qdot_deg_s = np.diff(q_deg, axis=0) / dt[:, None] if len(t) > 1 else np.zeros((0, q.shape[1]))
    for j in moving_joints:
        angles_ax.plot(t, q_deg[:, j - 1], label=f'joint {j}')
        speed_ax.plot(mid_t, qdot_deg_s[:, j - 1], label=f'joint {j}')
    if max_joint_speed_rad_s is not None:
        limit_deg_s = math.degrees(max_joint_speed_rad_s)
        for sign in (1.0, -1.0):
            speed_ax.axhline(
                sign * limit_deg_s,
                color='black',
                linestyle='--',
                linewidth=1.0,
                label='speed limit' if sign > 0 else None,
            )
    finite = np.isfinite(clearance)
    distance_ax.plot(t[finite], clearance[finite], color='tab:red', label='minimum distance')
    if not finite.any():
        distance_ax.text(
            0.5,
            0.5,
            'no obstacle (distance infinite)',
            ha='center',
            transform=distance_ax.transAxes,
        )
    distance_ax.axhline(
        threshold_m,
        color='black',
        linestyle='--',
        linewidth=1.0,
        label=f'threshold {threshold_m:g} m',
    )
    angles_ax.set_ylabel('joint angle [deg]')
    speed_ax.set_ylabel('joint angular velocity [deg/s]')
    distance_ax.set_ylabel('minimum distance [m]')
    distance_ax.set_xlabel('time [s]')
    for ax in (angles_ax, speed_ax, distance_ax):
        ax.grid(True, alpha=0.3)
        ax.legend(loc='best', fontsize='small')
    angles_ax.set_title(title)
    figure.tight_layout()
    path = Path(out_path)
    figure.savefig(path, dpi=dpi, format='png')
    return path
