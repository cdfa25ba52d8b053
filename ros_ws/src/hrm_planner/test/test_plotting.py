"""Tests of hrm_planner.plotting: Fig. 4 is written as a valid PNG of sane size."""

from __future__ import annotations

import math
import struct
import subprocess
import sys
import zlib

import numpy as np
import pytest

from hrm_planner.geometry_errors import TrajectoryDataError
from hrm_planner.plotting import plot_fig4

PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'


def _trajectory(n: int = 400) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 60.0, n)
    q = np.zeros((n, 7))
    q[:, 2] = np.radians(-136.93 + 0.05 * t)
    q[:, 3] = np.radians(-74.31 + 1.9 * t)
    q[:, 4] = np.radians(24.57 - 0.07 * t)
    clearance = 0.2 - 0.15 * np.sin(np.pi * t / 60.0)
    return t, q, clearance


def _png_chunks(data: bytes) -> dict[bytes, bytes]:
    """Chunk type -> data of a PNG, checking every CRC."""
    assert data[:8] == PNG_SIGNATURE
    chunks, offset = {}, 8
    while offset < len(data):
        (length,) = struct.unpack('>I', data[offset : offset + 4])
        kind = data[offset + 4 : offset + 8]
        body = data[offset + 8 : offset + 8 + length]
        (crc,) = struct.unpack('>I', data[offset + 8 + length : offset + 12 + length])
        assert zlib.crc32(kind + body) == crc
        chunks.setdefault(kind, body)
        offset += 12 + length
    return chunks


def test_writes_a_valid_png_of_sane_size(tmp_path) -> None:
    """The figure is a PNG with intact chunks, 960 x 1080 pixels at 120 dpi, not blank."""
    t, q, clearance = _trajectory()
    path = plot_fig4(
        t,
        q,
        [3, 4, 5],
        clearance,
        0.05,
        'paper_fig4',
        tmp_path / 'fig4.png',
        max_joint_speed_rad_s=math.radians(2.0),
    )
    data = path.read_bytes()
    chunks = _png_chunks(data)
    width, height = struct.unpack('>II', chunks[b'IHDR'][:8])
    assert (width, height) == (960, 1080)
    assert b'IEND' in chunks and 20_000 < len(data) < 2_000_000


def test_no_obstacle_and_single_sample_still_plot(tmp_path) -> None:
    """Infinite distances (no obstacle) and a one-sample refusal trajectory still give a PNG."""
    t, q, _ = _trajectory(50)
    path = plot_fig4(
        t, q, [1, 2, 3, 4, 5, 6, 7], np.full(50, math.inf), 0.05, 'free', tmp_path / 'free.png'
    )
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    path = plot_fig4([0.0], q[:1], [3], [0.3], 0.05, 'refused', tmp_path / 'one.png')
    assert path.read_bytes()[:8] == PNG_SIGNATURE


def test_bad_inputs_raise(tmp_path) -> None:
    """Mismatched distance samples and joint indices outside 1..7 are rejected."""
    t, q, clearance = _trajectory(20)
    with pytest.raises(TrajectoryDataError, match='min_clearance_m'):
        plot_fig4(t, q, [3], clearance[:-1], 0.05, 'x', tmp_path / 'x.png')
    with pytest.raises(TrajectoryDataError, match='moving_joints'):
        plot_fig4(t, q, [0, 3], clearance, 0.05, 'x', tmp_path / 'x.png')


def test_does_not_need_a_display_or_pyplot() -> None:
    """Plotting works without DISPLAY and never imports pyplot (no global backend)."""
    code = (
        'import sys, tempfile, pathlib, numpy as np; from hrm_planner.plotting import '
        'plot_fig4; d = pathlib.Path(tempfile.mkdtemp()); '
        'plot_fig4([0, 1], np.zeros((2, 7)), [1], [1.0, 1.0], 0.05, "t", d / "a.png"); '
        'assert "matplotlib.pyplot" not in sys.modules'
    )
    env = {k: v for k, v in __import__('os').environ.items() if k != 'DISPLAY'}
    subprocess.run([sys.executable, '-c', code], check=True, env=env)
