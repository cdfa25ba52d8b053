"""Package setup: ament_python, executables installed under lib/hrm_msgs_py for ros2 run.

The metadata, data files and executables are declared in setup.cfg."""

from setuptools import setup

setup()
