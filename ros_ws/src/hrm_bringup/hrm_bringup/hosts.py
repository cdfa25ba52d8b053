"""The rig split over three hosts on one LAN, built on this machine as Linux network namespaces.

Pure Python (no rclpy); it runs `ip` and `nft` (iproute2, nftables) and needs root.

The paper's rig is separate machines: the operator console and the simulation notebook on the
desk, the ground inspection equipment, and the rig (central controller, joint controllers; the
sim clock goes with them, it stands in for the rig's time base). Each host here is a network
namespace with one interface `eth0`, joined by a veth link to a bridge in a fourth namespace
(the switch); nothing is added to the machine's own namespace, and the addresses are from the
RFC 2544 benchmarking range, which is never routed. Traffic never leaves the machine.

DDS goes the standard ROS 2 way: `ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET` with the hosts'
addresses in `ROS_STATIC_PEERS` (unicast discovery of a fixed set of lab machines, which also
works where multicast is filtered), the run's `ROS_DOMAIN_ID` unchanged. Fast DDS uses UDPv4
only (`FASTDDS_BUILTIN_TRANSPORTS`): separate hosts share no memory, and shared memory would
carry the data past the links. Its reliable writers repeat their heartbeat every 20 ms instead
of 3 s (`config/fastdds_split.xml`), so a lost sample is repaired in milliseconds.

Link faults: `loss_percent` drops that share of the packets each host receives on its link, at
random in the kernel (an nftables `numgen random` rule with counters), silently as a wire does.
`netem` (e.g. 'delay 5ms 1ms reorder 25%') is given to `tc qdisc ... netem` on each host's
link, where the kernel has netem; this machine's kernel does not (CONFIG_NET_SCH_NETEM is not
set), and the bring-up then refuses with that reason instead of running without the fault.

Namespaces are named `hrm<pid>-<host>` after the bring-up's process id, so a bring-up that was
killed is cleaned up by the next one (`remove_stale`) or by `bringup --clean-up`.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import re
import signal
import subprocess
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ament_index_python.packages import get_package_share_directory

from hrm_bringup.process_group import BringupError

SUBNET_PREFIX_LEN = 24
CLONE_NEWNET = 0x40000000
NETNS_DIR = Path('/run/netns')
LINK_DEVICE = 'eth0'
HEARTBEAT_PROFILE = 'fastdds_split.xml'
LOCALHOST_PROFILE = 'fastdds_localhost.xml'
_NAME = re.compile(r'^hrm(\d+)-(switch|desk|inspection|rig)$')
_NFT_TABLE = 'hrm_link'


@dataclass(frozen=True)
class Host:
    """One machine of the split rig: its name, address and the nodes that run on it."""

    name: str
    address: str
    nodes: tuple[str, ...]  # node names, or prefixes ending in '*'

    def runs(self, node: str) -> bool:
        """Whether this host runs the node of that name."""
        return any(node == n or (n.endswith('*') and node.startswith(n[:-1])) for n in self.nodes)


HOSTS: tuple[Host, ...] = (
    # The end camera's video reaches the notebook on its own link, which is not emulated: the
    # camera runs beside the VR nodes that read it.
    Host(
        'desk',
        '198.18.0.1',
        (
            'operator_console',
            'notebook_planner',
            'hrm_bringup_watcher',
            'end_camera',
            'vr_overlay',
            'vr_viewer',
            'vision_target',
        ),
    ),
    Host('inspection', '198.18.0.2', ('ground_inspection',)),
    Host(
        'rig',
        '198.18.0.3',
        ('sim_clock', 'central_controller', 'joint_controller_*', 'bus_monitor'),
    ),
)
HOST_MODES = ('one', 'split')


def host_of(node: str) -> Host:
    """The host a node runs on; BringupError for a node no host takes."""
    for host in HOSTS:
        if host.runs(node):
            return host
    raise BringupError(f'no host of the split rig runs node {node!r}')


def profile_file(name: str) -> Path:
    """An installed Fast DDS profile of hrm_bringup (its config/ folder)."""
    return Path(get_package_share_directory('hrm_bringup')) / 'config' / name


def localhost_dds_environment(profile_file: Path) -> dict[str, str]:
    """The DDS settings of a one-host run (env.sh sets the same): discovery and data on
    loopback over UDPv4 alone, all from the profile (LOCALHOST_PROFILE). The range is
    SYSTEM_DEFAULT, not LOCALHOST: with LOCALHOST rmw_fastrtps adds shared memory to the
    transports, whose port allocation fails under load (see the profile's comment)."""
    return {
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SYSTEM_DEFAULT',
        'FASTRTPS_DEFAULT_PROFILES_FILE': str(profile_file),
    }


def dds_environment(profile_file: Path) -> dict[str, str]:
    """The DDS settings every process of the split rig runs with."""
    return {
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET',
        'ROS_STATIC_PEERS': ';'.join(host.address for host in HOSTS),
        'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4',
        'FASTRTPS_DEFAULT_PROFILES_FILE': str(profile_file),
    }


def check_loss_percent(loss_percent: float) -> float:
    """The loss share, checked: 0 <= loss < 50 % (a finite number)."""
    if isinstance(loss_percent, bool) or not (
        isinstance(loss_percent, int | float) and 0.0 <= loss_percent < 50.0
    ):
        raise BringupError(f'link loss {loss_percent!r} %: expected 0 <= loss < 50')
    return float(loss_percent)


_NETEM_TOKEN = re.compile(r'^[a-z]+$|^\d+(\.\d+)?(us|ms|s|%)?$')


def check_netem(netem: str) -> tuple[str, ...]:
    """netem's arguments as tokens (words and numbers with a unit), checked."""
    tokens = tuple(netem.split())
    bad = [t for t in tokens if not _NETEM_TOKEN.match(t)]
    if bad:
        raise BringupError(f'netem {netem!r}: not netem arguments: {" ".join(bad)}')
    return tokens


def _nft_rules(loss_percent: float) -> str:
    """An nftables table for a host: count what arrives on the link, drop loss_percent of it
    (silently, as a wire loses it: the sender is not told)."""
    threshold = round(loss_percent * 100)  # of 10000
    drop = (
        f'    iifname "{LINK_DEVICE}" numgen random mod 10000 < {threshold} counter drop\n'
        if threshold
        else ''
    )
    return (
        f'table ip {_NFT_TABLE} {{\n'
        '  chain ingress {\n'
        '    type filter hook input priority 0; policy accept;\n'
        f'    iifname "{LINK_DEVICE}" counter\n'
        f'{drop}'
        '  }\n'
        '}\n'
    )


def parse_counters(ruleset: str) -> tuple[int, int]:
    """(packets that arrived on the link, packets dropped of them) from `nft list table`."""
    arrived = dropped = 0
    for line in ruleset.splitlines():
        found = re.search(r'counter packets (\d+)', line)
        if found is None:
            continue
        if line.rstrip().endswith('drop'):
            dropped = int(found.group(1))
        else:
            arrived = int(found.group(1))
    return arrived, dropped


def run_command(argv: Sequence[str], stdin: str | None = None) -> str:
    """Run a network command; BringupError with its message when it fails."""
    try:
        done = subprocess.run(
            list(argv), input=stdin, capture_output=True, text=True, timeout=30.0, check=False
        )
    except (OSError, subprocess.TimeoutExpired) as error:
        raise BringupError(f'{" ".join(argv)}: {error}') from None
    if done.returncode != 0:
        raise BringupError(f'{" ".join(argv)}: {done.stderr.strip() or done.returncode}')
    return done.stdout


def pid_running(pid: int) -> bool:
    """Whether a process runs (a zombie, killed and not yet reaped, does not)."""
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != 'Z'


def _namespaces() -> list[str]:
    return sorted(p.name for p in NETNS_DIR.iterdir()) if NETNS_DIR.is_dir() else []


def _kill_namespace(name: str) -> None:
    """Kill every process left in a namespace but this one (the bring-up runs on the desk
    host), then delete it (a namespace this process is in goes when it exits)."""
    with contextlib.suppress(BringupError):
        for _ in range(50):
            pids = [
                int(p)
                for p in run_command(['ip', 'netns', 'pids', name]).split()
                if int(p) != os.getpid()
            ]
            if not pids:
                break
            for pid in pids:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
            time.sleep(0.1)
    with contextlib.suppress(BringupError):
        run_command(['ip', 'netns', 'del', name])


def stale_namespaces() -> list[str]:
    """The namespaces of split rigs whose bring-up process is gone."""
    return [
        name
        for name in _namespaces()
        if (found := _NAME.match(name)) and not pid_running(int(found.group(1)))
    ]


def running_namespace(host: str) -> str | None:
    """The namespace of a host of a split rig whose bring-up runs (the one of the highest
    process id when several do), or None."""
    running = [
        (int(found.group(1)), name)
        for name in _namespaces()
        if (found := _NAME.match(name))
        and found.group(2) == host
        and pid_running(int(found.group(1)))
    ]
    return max(running)[1] if running else None


def remove_stale() -> list[str]:
    """Delete the namespaces (and kill their processes) of split rigs whose bring-up is gone;
    returns their names."""
    stale = stale_namespaces()
    for name in stale:
        _kill_namespace(name)
    return stale


def enter_namespace(name: str) -> None:
    """Move the calling thread (and the threads it starts from now on) into a namespace."""
    libc = ctypes.CDLL(None, use_errno=True)
    fd = os.open(NETNS_DIR / name, os.O_RDONLY)
    try:
        if libc.setns(fd, CLONE_NEWNET) != 0:
            error = ctypes.get_errno()
            raise BringupError(f'cannot enter network namespace {name}: {os.strerror(error)}')
    finally:
        os.close(fd)


class SplitNetwork:
    """The three hosts and their switch, for one bring-up: create, run in, count, destroy."""

    def __init__(
        self, loss_percent: float = 0.0, owner_pid: int | None = None, netem: str = ''
    ) -> None:
        self.loss_percent = check_loss_percent(loss_percent)
        self.netem = check_netem(netem)
        self.owner_pid = os.getpid() if owner_pid is None else owner_pid
        self.created: list[str] = []

    def namespace(self, host: str) -> str:
        """The namespace name of a host ('switch' for the bridge)."""
        return f'hrm{self.owner_pid}-{host}'

    def create(self) -> None:
        """Build the switch and the hosts; BringupError (after undoing what was built)."""
        if os.geteuid() != 0:
            raise BringupError('--hosts split needs root (it creates network namespaces)')
        remove_stale()
        try:
            self._create()
        except BringupError:
            self.destroy()
            raise

    def _create(self) -> None:
        switch = self.namespace('switch')
        self._add_namespace(switch)
        run_command(['ip', '-n', switch, 'link', 'add', 'br0', 'type', 'bridge'])
        run_command(['ip', '-n', switch, 'link', 'set', 'br0', 'up'])
        for host in HOSTS:
            name = self.namespace(host.name)
            port = f'v-{host.name}'
            self._add_namespace(name)
            run_command(
                [
                    'ip',
                    '-n',
                    switch,
                    'link',
                    'add',
                    port,
                    'type',
                    'veth',
                    'peer',
                    'name',
                    LINK_DEVICE,
                    'netns',
                    name,
                ]
            )
            run_command(['ip', '-n', switch, 'link', 'set', port, 'master', 'br0'])
            run_command(['ip', '-n', switch, 'link', 'set', port, 'up'])
            run_command(['ip', '-n', name, 'link', 'set', 'lo', 'up'])
            run_command(
                [
                    'ip',
                    '-n',
                    name,
                    'addr',
                    'add',
                    f'{host.address}/{SUBNET_PREFIX_LEN}',
                    'dev',
                    LINK_DEVICE,
                ]
            )
            run_command(['ip', '-n', name, 'link', 'set', LINK_DEVICE, 'up'])
            # SUBNET discovery also multicasts: give it a route on the link
            run_command(['ip', '-n', name, 'route', 'add', '224.0.0.0/4', 'dev', LINK_DEVICE])
            run_command(
                ['ip', 'netns', 'exec', name, 'nft', '-f', '-'],
                stdin=_nft_rules(self.loss_percent),
            )
            if self.netem:
                self._add_netem(name)

    def _add_netem(self, name: str) -> None:
        try:
            run_command(
                [
                    'ip',
                    'netns',
                    'exec',
                    name,
                    'tc',
                    'qdisc',
                    'add',
                    'dev',
                    LINK_DEVICE,
                    'root',
                    'netem',
                    *self.netem,
                ]
            )
        except BringupError as error:
            if 'qdisc kind is unknown' in str(error):
                raise BringupError(
                    "--netem needs the kernel's netem qdisc, which this kernel "
                    'lacks (CONFIG_NET_SCH_NETEM); --link-loss works without it'
                ) from None
            raise

    def _add_namespace(self, name: str) -> None:
        run_command(['ip', 'netns', 'add', name])
        self.created.append(name)

    def wrap(self, node: str, argv: Sequence[str]) -> tuple[str, ...]:
        """A node's command line, run on its host."""
        return ('ip', 'netns', 'exec', self.namespace(host_of(node).name), *argv)

    def enter(self, host: str) -> None:
        """Move this process's calling thread onto a host (before it starts any DDS)."""
        enter_namespace(self.namespace(host))

    def link_counters(self) -> dict[str, dict[str, int]]:
        """Per host: packets that arrived on its link and those the loss rule dropped."""
        counters = {}
        for host in HOSTS:
            text = run_command(
                [
                    'ip',
                    'netns',
                    'exec',
                    self.namespace(host.name),
                    'nft',
                    'list',
                    'table',
                    'ip',
                    _NFT_TABLE,
                ]
            )
            arrived, dropped = parse_counters(text)
            counters[host.name] = {'packets_in': arrived, 'packets_dropped': dropped}
        return counters

    def destroy(self) -> None:
        """Kill whatever still runs on the hosts and delete every namespace built."""
        for name in reversed(self.created):
            _kill_namespace(name)
        self.created.clear()

    def describe(self, nodes: Sequence[str]) -> str:
        """One line per host (its address, namespace and which of these nodes it runs), and
        the switch."""
        lines = [
            f'  {host.name:<10} {host.address:<12} netns {self.namespace(host.name)}: '
            f'{", ".join(n for n in nodes if host.runs(n)) or "-"}'
            for host in HOSTS
        ]
        lines.append(f'  {"switch":<10} {"":<12} netns {self.namespace("switch")}: bridge br0')
        return '\n'.join(lines)
