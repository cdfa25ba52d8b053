"""Puts this test directory on sys.path so test modules share joint_sim_harness."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
