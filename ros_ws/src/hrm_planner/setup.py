"""Package setup: ament_python, executables installed under lib/hrm_planner for ros2 run.

The metadata, data files and executables are declared in setup.cfg."""

from setuptools import setup

setup()
