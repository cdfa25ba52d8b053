"""Package setup: ament_python; executables go to lib/hrm_ground_inspection for ros2 run.

The metadata, data files and executables are declared in setup.cfg."""

from setuptools import setup

setup()
