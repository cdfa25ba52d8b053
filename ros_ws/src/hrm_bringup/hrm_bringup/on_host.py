"""Run a command on a host of the running split rig, with the rig's DDS settings
(`ros2 run hrm_bringup on_host desk ros2 topic echo /joint_states --once`, or
`tools/on_host desk ...`): a user's shell, echo or late-joining node on the desk, the
inspection host or the rig, as on the real machines."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from hrm_bringup.hosts import (
    HEARTBEAT_PROFILE,
    HOSTS,
    dds_environment,
    profile_file,
    running_namespace,
)


def main(argv: Sequence[str] | None = None) -> int:
    """Exec `ip netns exec <namespace> COMMAND...`; 2 on bad use, 1 without a running rig."""
    args = list(sys.argv[1:] if argv is None else argv)
    names = [host.name for host in HOSTS]
    if len(args) < 2 or args[0] not in names:
        print(f'usage: on_host {"|".join(names)} COMMAND [ARG ...]', file=sys.stderr)
        return 2
    namespace = running_namespace(args[0])
    if namespace is None:
        print(
            'on_host: no split rig is running (ros2 run hrm_bringup bringup --hosts split)',
            file=sys.stderr,
        )
        return 1
    os.environ.update(dds_environment(profile_file(HEARTBEAT_PROFILE)))
    os.execvp('ip', ['ip', 'netns', 'exec', namespace, *args[1:]])
    return 1  # not reached: exec replaced this process


if __name__ == '__main__':
    sys.exit(main())
