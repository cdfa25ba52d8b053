"""Tests of hrm_planner.trajectory_csv: exact round trip, header with units, malformed files."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrm_planner.geometry_errors import TrajectoryDataError
from hrm_planner.trajectory_csv import HEADER, read_trajectory_csv, write_trajectory_csv

floats = st.floats(allow_nan=False, width=64)


@settings(
    max_examples=50,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(st.integers(0, 30), st.data())
def test_round_trip_is_exact(tmp_path, n: int, data: st.DataObject) -> None:
    """Written then read back, every value is bit-identical (inf included)."""
    row7 = st.lists(floats, min_size=7, max_size=7)
    t = data.draw(st.lists(floats, min_size=n, max_size=n))
    q = data.draw(st.lists(row7, min_size=n, max_size=n))
    qdot = data.draw(st.lists(row7, min_size=n, max_size=n))
    clearance = data.draw(st.lists(floats, min_size=n, max_size=n))
    path = write_trajectory_csv(
        tmp_path / 'traj.csv', t, np.reshape(q, (n, 7)), np.reshape(qdot, (n, 7)), clearance
    )
    table = read_trajectory_csv(path)
    assert table.t_s.tolist() == t and table.min_clearance_m.tolist() == clearance
    assert table.q_rad.shape == (n, 7) and table.q_rad.tolist() == [list(r) for r in q]
    assert table.qdot_rad_s.tolist() == [list(r) for r in qdot]


def test_header_names_units(tmp_path) -> None:
    """The first line is the header with units in every column name."""
    path = write_trajectory_csv(
        tmp_path / 'a.csv', [0.0], np.zeros((1, 7)), np.zeros((1, 7)), [math.inf]
    )
    first, second = path.read_text().splitlines()
    assert first == (
        't_s,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,q7_rad,qd1_rad_s,qd2_rad_s,'
        'qd3_rad_s,qd4_rad_s,qd5_rad_s,qd6_rad_s,qd7_rad_s,min_clearance_m'
    )
    assert second.endswith(',inf') and first.split(',') == HEADER


def test_shape_mismatch_rejected(tmp_path) -> None:
    """Arrays with different sample counts or joint counts raise naming the array."""
    with pytest.raises(TrajectoryDataError, match='qdot_rad_s'):
        write_trajectory_csv(
            tmp_path / 'a.csv', [0.0, 1.0], np.zeros((2, 7)), np.zeros((1, 7)), [0.0, 0.0]
        )
    with pytest.raises(TrajectoryDataError, match='q_rad'):
        write_trajectory_csv(tmp_path / 'a.csv', [0.0], np.zeros((1, 6)), np.zeros((1, 7)), [0.0])


def test_malformed_files_rejected(tmp_path) -> None:
    """A wrong header, a short row or a non-number raise naming the file and line."""
    path = tmp_path / 'bad.csv'
    path.write_text('t,q1\n0,0\n')
    with pytest.raises(TrajectoryDataError, match='header'):
        read_trajectory_csv(path)
    path.write_text(','.join(HEADER) + '\n' + ','.join(['0'] * 15) + '\n')
    with pytest.raises(TrajectoryDataError, match=r'bad\.csv:2'):
        read_trajectory_csv(path)
    path.write_text(','.join(HEADER) + '\n' + ','.join(['0'] * 15 + ['x']) + '\n')
    with pytest.raises(TrajectoryDataError, match='not a number'):
        read_trajectory_csv(path)
