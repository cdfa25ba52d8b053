"""Puts this test directory on sys.path so test modules share ground_rt_double."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
