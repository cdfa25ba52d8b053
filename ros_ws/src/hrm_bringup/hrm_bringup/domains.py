"""ROS_DOMAIN_IDs for graphs that run side by side on one machine (test runs, batch graphs).

Pure Python. A domain is held by an exclusive lock on `/tmp/hrm_ros_domain_<id>.lock` for as
long as the holder keeps the file open (the lock goes with the process, even when it is
killed), so two holders on one machine never share a domain and their topics never meet.
"""

from __future__ import annotations

import fcntl
import random
from typing import IO

DOMAIN_IDS = range(1, 102)
"""The ids ROS 2 documents as safe on Linux with the default ports (0 is everyone's)."""


def claim_domain_id() -> tuple[int, IO[str]]:
    """A domain id no other live holder has, and its lock file (keep it open while it is used;
    close it to give the id back). RuntimeError when every id is held."""
    ids = list(DOMAIN_IDS)
    random.shuffle(ids)
    for domain_id in ids:
        lock = open(f'/tmp/hrm_ros_domain_{domain_id}.lock', 'w')  # noqa: SIM115 (the holder's)
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            lock.close()
            continue
        return domain_id, lock
    raise RuntimeError(
        f'every ROS_DOMAIN_ID in {DOMAIN_IDS.start}..{DOMAIN_IDS.stop - 1} is held by another run'
    )
