"""Test-run isolation shared by every test directory.

Each pytest run takes its own ROS_DOMAIN_ID (1..101, held by a lock file so two runs on one machine
never share one; with pytest-xdist each worker takes its own, so two workers' graphs never meet),
keeps discovery and every DDS socket on loopback over UDPv4 alone (the one-host settings of env.sh:
hrm_bringup.hosts.localhost_dds_environment; no shared memory, so a killed node leaves nothing in
/dev/shm) and logs under a temporary directory.
"""

import importlib.util
import os
import sys
import tempfile
from pathlib import Path

import pytest

from hrm_bringup.domains import claim_domain_id
from hrm_bringup.hosts import LOCALHOST_PROFILE, localhost_dds_environment, profile_file

_REPO_ROOT = Path(__file__).resolve().parent
_DOMAIN_LOCKS: list = []  # open for the whole run: the domain stays ours

if importlib.util.find_spec('hrm_ros2cli') is None:
    # A real ros2 on PATH: `make` did not install our subset, whose unit tests still run on
    # its sources, in this process and in the ones they start (the verb tests run the real
    # ros2).
    _CLI_SOURCES = str(_REPO_ROOT / 'tools' / 'hrm_ros2cli')
    sys.path.insert(0, _CLI_SOURCES)
    os.environ['PYTHONPATH'] = os.pathsep.join(
        p for p in (_CLI_SOURCES, os.environ.get('PYTHONPATH', '')) if p
    )


def pytest_configure(config: pytest.Config) -> None:
    """Set the isolation environment before any test imports rclpy or starts a process."""
    worker = getattr(config, 'workerinput', {}).get('workerid')
    if 'HRM_TEST_DOMAIN_SET' in os.environ and worker is None:
        return  # a nested pytest inherits the run's domain
    if worker is not None and os.environ.get('HRM_TEST_DOMAIN_WORKER') == worker:
        return
    domain_id, lock = claim_domain_id()
    _DOMAIN_LOCKS.append(lock)
    os.environ['ROS_DOMAIN_ID'] = str(domain_id)
    os.environ.update(localhost_dds_environment(profile_file(LOCALHOST_PROFILE)))
    os.environ['ROS_LOG_DIR'] = tempfile.mkdtemp(prefix='hrm_test_roslog_')
    os.environ['HRM_TEST_DOMAIN_SET'] = '1'
    if worker is not None:
        os.environ['HRM_TEST_DOMAIN_WORKER'] = worker
    os.environ.setdefault('HRM_ROOT', str(_REPO_ROOT))
