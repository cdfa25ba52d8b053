"""Trajectory CSV files: one row per sample, units in the header, floats written exactly (repr).

Columns: t_s, q1_rad..q7_rad, qd1_rad_s..qd7_rad_s, min_clearance_m (inf when no obstacle).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from hrm_planner.geometry_errors import TrajectoryDataError
from hrm_planner.robot import N_JOINTS

HEADER = (
    ['t_s']
    + [f'q{j}_rad' for j in range(1, N_JOINTS + 1)]
    + [f'qd{j}_rad_s' for j in range(1, N_JOINTS + 1)]
    + ['min_clearance_m']
)


class TrajectoryTable(NamedTuple):
    """A trajectory read back from CSV."""

    t_s: np.ndarray  # (N,)
    q_rad: np.ndarray  # (N, 7)
    qdot_rad_s: np.ndarray  # (N, 7)
    min_clearance_m: np.ndarray  # (N,)


def write_trajectory_csv(
    path: str | Path,
    t_s: Sequence[float],
    q_rad: Sequence[Sequence[float]],
    qdot_rad_s: Sequence[Sequence[float]],
    min_clearance_m: Sequence[float],
) -> Path:
    """Write the trajectory; all four arrays must have one row per sample."""
    t = np.asarray(t_s, dtype=float)
    q = np.asarray(q_rad, dtype=float)
    qdot = np.asarray(qdot_rad_s, dtype=float)
    clearance = np.asarray(min_clearance_m, dtype=float)
    n = t.shape[0] if t.ndim == 1 else -1
    shapes = {
        't_s': (t.shape, (n,)),
        'q_rad': (q.shape, (n, N_JOINTS)),
        'qdot_rad_s': (qdot.shape, (n, N_JOINTS)),
        'min_clearance_m': (clearance.shape, (n,)),
    }
    for name, (got, wanted) in shapes.items():
        if got != wanted:
            raise TrajectoryDataError(name, f'shape {got}, expected {wanted} (N = len(t_s))')
    path = Path(path)
    with path.open('w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(HEADER)
        for t_i, q_i, qdot_i, clearance_i in zip(
            t.tolist(), q.tolist(), qdot.tolist(), clearance.tolist(), strict=True
        ):
            writer.writerow([repr(v) for v in [t_i, *q_i, *qdot_i, clearance_i]])
    return path


def read_trajectory_csv(path: str | Path) -> TrajectoryTable:
    """Read a file written by write_trajectory_csv (header checked, values exact)."""
    path = Path(path)
    with path.open(newline='') as stream:
        rows = list(csv.reader(stream))
    if not rows or rows[0] != HEADER:
        raise TrajectoryDataError(str(path), f'header must be {",".join(HEADER)}')
    values = np.zeros((len(rows) - 1, len(HEADER)))
    for i, row in enumerate(rows[1:]):
        if len(row) != len(HEADER):
            raise TrajectoryDataError(
                f'{path}:{i + 2}', f'{len(row)} fields, expected {len(HEADER)}'
            )
        try:
            values[i] = [float(v) for v in row]
        except ValueError as exc:
            raise TrajectoryDataError(f'{path}:{i + 2}', f'not a number: {exc}') from exc
    return TrajectoryTable(
        values[:, 0].copy(),
        values[:, 1 : 1 + N_JOINTS].copy(),
        values[:, 1 + N_JOINTS : 1 + 2 * N_JOINTS].copy(),
        values[:, -1].copy(),
    )
