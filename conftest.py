"""Test-run isolation shared by every test directory.

Each pytest run takes its own ROS_DOMAIN_ID (1..101, held by a lock file so two runs on one machine
never share one; with pytest-xdist each worker takes its own, so two workers' graphs never meet),
keeps discovery on localhost and logs under a temporary directory. At the end it
removes the Fast DDS shared-memory segments that this run created and that no live process holds
(what `fastdds shm clean` does), so a killed node leaves nothing in /dev/shm.
"""

import fcntl
import os
import tempfile
from pathlib import Path

import pytest

from hrm_bringup.domains import claim_domain_id

_REPO_ROOT = Path(__file__).resolve().parent
_DOMAIN_LOCKS: list = []
_SHM_DIR = Path('/dev/shm')
_SHM_AT_START: set[str] = set()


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
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ['ROS_LOG_DIR'] = tempfile.mkdtemp(prefix='hrm_test_roslog_')
    os.environ['HRM_TEST_DOMAIN_SET'] = '1'
    if worker is not None:
        os.environ['HRM_TEST_DOMAIN_WORKER'] = worker
    _SHM_AT_START.update(_fastdds_segments())
    os.environ.setdefault('HRM_ROOT', str(_REPO_ROOT))


def _fastdds_segments() -> set[str]:
    return {p.name for p in _SHM_DIR.glob('*fastrtps_*')} if _SHM_DIR.is_dir() else set()


def _segment_is_orphan(lock_path: Path) -> bool:
    """A segment's `_el` file is flock-ed by its live owner; a lock we can take has no owner."""
    try:
        with open(lock_path, 'rb') as lock:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            fcntl.flock(lock, fcntl.LOCK_UN)
    except OSError:
        return False
    return True


def pytest_unconfigure(config: pytest.Config) -> None:
    """Remove the orphaned Fast DDS segments this run created."""
    if not _DOMAIN_LOCKS:
        return
    created = _fastdds_segments() - _SHM_AT_START
    for name in created:
        if not name.endswith('_el'):
            continue
        base = name[: -len('_el')]
        if _segment_is_orphan(_SHM_DIR / name):
            for leftover in (base, name, f'sem.{base}_mutex'):
                (_SHM_DIR / leftover).unlink(missing_ok=True)
    # A port segment whose `_el` lock file is gone has no owner left either (Fast DDS leaves the
    # segment and its mutex behind when the last user exits).
    for name in created:
        is_port = name.startswith('fastrtps_port') and not name.endswith('_el')
        if is_port and not (_SHM_DIR / f'{name}_el').exists():
            for leftover in (name, f'sem.{name}_mutex'):
                (_SHM_DIR / leftover).unlink(missing_ok=True)
