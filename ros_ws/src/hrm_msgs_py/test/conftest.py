"""Puts this test directory on sys.path so test modules share hrm_msgs_py_strategies."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
