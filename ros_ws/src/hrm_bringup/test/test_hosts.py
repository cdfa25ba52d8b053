"""Tests of hrm_bringup.hosts: which host runs which node, the DDS settings, the link-loss rule
and its counters, and (as root) a network built and torn down for real."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hrm_bringup.bringup import network_for
from hrm_bringup.graph import GraphOptions, graph_children
from hrm_bringup.hosts import (
    HOSTS,
    SplitNetwork,
    _nft_rules,
    check_loss_percent,
    check_netem,
    dds_environment,
    host_of,
    parse_counters,
    stale_namespaces,
)
from hrm_bringup.process_group import BringupError

needs_root = pytest.mark.skipif(
    os.geteuid() != 0 or shutil.which('nft') is None,
    reason='building hosts needs root and nftables (make installs nftables)',
)


def test_module_does_not_import_rclpy():
    code = 'import sys, hrm_bringup.hosts; assert "rclpy" not in sys.modules'
    subprocess.run([sys.executable, '-c', code], check=True)


def test_every_node_of_the_graph_runs_on_the_host_of_its_box_of_the_rig():
    """The paper's rig: console and notebook on the desk, the ground inspection equipment on
    its own, the bus side (central controller, joints, their clock, the bus monitor) on the
    rig; every node of the graph has exactly one host."""
    children = graph_children(GraphOptions(), lambda package: Path('/nonexistent'))
    placed = {child.name: host_of(child.name).name for child in children}
    assert placed == {
        'sim_clock': 'rig',
        **{f'joint_controller_{i}': 'rig' for i in range(1, 8)},
        'central_controller': 'rig',
        'ground_inspection': 'inspection',
        'bus_monitor': 'rig',
        'notebook_planner': 'desk',
    }
    assert host_of('operator_console').name == 'desk'
    for child in children:
        assert sum(host.runs(child.name) for host in HOSTS) == 1
    with pytest.raises(BringupError, match="no host of the split rig runs node 'rviz'"):
        host_of('rviz')


def test_dds_settings_are_the_standard_ros2_ones_with_every_host_as_a_static_peer():
    env = dds_environment(Path('/x/fastdds_split.xml'))
    assert env == {
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET',
        'ROS_STATIC_PEERS': '198.18.0.1;198.18.0.2;198.18.0.3',
        'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4',
        'FASTRTPS_DEFAULT_PROFILES_FILE': '/x/fastdds_split.xml',
    }
    # RFC 2544 benchmarking range: never routed
    assert all(host.address.startswith('198.18.') for host in HOSTS)


def test_wrapped_command_runs_in_the_nodes_host_namespace():
    network = SplitNetwork(owner_pid=4242)
    assert network.wrap('joint_controller_3', ('ros2', 'run', 'a', 'b')) == (
        'ip',
        'netns',
        'exec',
        'hrm4242-rig',
        'ros2',
        'run',
        'a',
        'b',
    )
    assert network.namespace('switch') == 'hrm4242-switch'


@pytest.mark.parametrize('bad', [-0.1, 50.0, math.nan, math.inf, True, '5'])
def test_link_loss_out_of_range_is_refused(bad):
    with pytest.raises(BringupError, match='expected 0 <= loss < 50'):
        check_loss_percent(bad)


def test_link_loss_needs_the_split_hosts():
    assert network_for('one', 0.0) is None
    with pytest.raises(BringupError, match='--link-loss and --netem need --hosts split'):
        network_for('one', 5.0)
    assert network_for('split', 5.0).loss_percent == 5.0


def test_loss_rule_drops_its_share_out_of_ten_thousand_and_counts_both():
    rules = _nft_rules(5.0)
    assert 'iifname "eth0" counter\n' in rules
    assert 'iifname "eth0" numgen random mod 10000 < 500 counter drop' in rules
    assert 'drop' not in _nft_rules(0.0)
    listed = (
        'table ip hrm_link {\n chain ingress {\n  type filter hook input priority '
        'filter; policy accept;\n  iifname "eth0" counter packets 1200 bytes 9\n'
        '  iifname "eth0" numgen random mod 10000 < 500 counter packets 61 bytes 3 drop\n'
        ' }\n}\n'
    )
    assert parse_counters(listed) == (1200, 61)
    assert parse_counters('table ip hrm_link {\n}\n') == (0, 0)


_RECEIVER = """
import socket
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(('198.18.0.3', 47000))
s.settimeout(3.0); n = 0
try:
    while True:
        s.recv(64); n += 1
except TimeoutError:
    print(n)
"""
_SENDER = """
import socket, time
time.sleep(1.0)
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
for i in range(400):
    s.sendto(b'x', ('198.18.0.3', 47000)); time.sleep(0.001)
"""


@needs_root
def test_network_is_built_counts_and_loses_packets_and_leaves_nothing(tmp_path: Path):
    """A real network: a host reaches another over the switch, 20 % loss drops about that share
    of 400 datagrams (counted), and destroy deletes every namespace."""
    network = SplitNetwork(loss_percent=20.0)
    network.create()
    try:
        names = [network.namespace(h) for h in ('switch', 'desk', 'inspection', 'rig')]
        listed = subprocess.run(
            ['ip', 'netns', 'list'], capture_output=True, text=True, check=True
        ).stdout
        assert all(name in listed for name in names)
        received = subprocess.Popen(
            ['ip', 'netns', 'exec', network.namespace('rig'), sys.executable, '-c', _RECEIVER],
            stdout=subprocess.PIPE,
            text=True,
        )
        subprocess.run(
            ['ip', 'netns', 'exec', network.namespace('desk'), sys.executable, '-c', _SENDER],
            check=True,
            timeout=60,
        )
        arrived = int(received.communicate(timeout=30)[0])
        rig = network.link_counters()['rig']
        assert rig['packets_in'] == 400
        assert 0.1 < rig['packets_dropped'] / 400 < 0.3, rig
        assert arrived == 400 - rig['packets_dropped']
    finally:
        network.destroy()
    listed = subprocess.run(
        ['ip', 'netns', 'list'], capture_output=True, text=True, check=True
    ).stdout
    assert not any(name in listed for name in names)
    assert not [n for n in stale_namespaces() if n.startswith(f'hrm{os.getpid()}-')]


def test_netem_arguments_are_words_and_numbers_with_units():
    assert check_netem('delay 5ms 1ms loss 5% reorder 25%') == (
        'delay',
        '5ms',
        '1ms',
        'loss',
        '5%',
        'reorder',
        '25%',
    )
    assert check_netem('') == ()
    with pytest.raises(BringupError, match=r'not netem arguments: \$\(reboot\) ;'):
        check_netem('delay $(reboot) ;')
    with pytest.raises(BringupError, match='need --hosts split'):
        network_for('one', 0.0, 'delay 5ms')


def _kernel_has_netem() -> bool:
    config = Path('/proc/config.gz')
    if not config.is_file():
        return True  # unknown: the test then expects netem to work
    import gzip

    return 'CONFIG_NET_SCH_NETEM=' in gzip.decompress(config.read_bytes()).decode()


@needs_root
def test_netem_is_applied_to_every_link_or_refused_with_the_reason():
    """With the kernel's netem every host's link gets the qdisc; without it (this machine's
    kernel) the bring-up refuses with the reason and leaves no namespace behind."""
    network = SplitNetwork(netem='delay 5ms 1ms')
    if not _kernel_has_netem():
        with pytest.raises(BringupError, match=r'lacks \(CONFIG_NET_SCH_NETEM\)'):
            network.create()
        assert network.created == []
        assert not [
            n for n in stale_namespaces() + _listed() if n.startswith(f'hrm{os.getpid()}-')
        ]
        return
    network.create()
    try:
        for host in HOSTS:
            shown = subprocess.run(
                [
                    'ip',
                    'netns',
                    'exec',
                    network.namespace(host.name),
                    'tc',
                    'qdisc',
                    'show',
                    'dev',
                    'eth0',
                ],
                capture_output=True,
                text=True,
                check=True,
            ).stdout
            assert 'netem' in shown and 'delay 5ms' in shown, shown
    finally:
        network.destroy()


def _listed() -> list[str]:
    listed = subprocess.run(['ip', 'netns', 'list'], capture_output=True, text=True, check=True)
    return [line.split()[0] for line in listed.stdout.splitlines() if line.strip()]
