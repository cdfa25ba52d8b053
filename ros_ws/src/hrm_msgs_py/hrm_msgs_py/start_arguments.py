"""A start-up parameter read from the command line's ROS arguments, before any node exists.

A node named after one of its parameters (`joint_controller_<joint_index>`) needs the value
before it is created. Reading it through a short-lived probe node hung the process, rarely, in
rmw's node destruction (the stack: `Node.destroy_node` of the probe, the node never up), so the
arguments are read here, without rclpy, the way rcl reads them: every `--ros-args` section (up to
`--`), parameter files (`--params-file`, the sections for `/**` or the default node name) and
`-p` / `--param` overrides, in order: the last value wins, whichever kind it is. The node
reads the parameter again through rclpy and refuses to start when the two differ, so a form not
covered here gives a clear error, never a wrong name.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Sequence
from pathlib import Path

import yaml

_TAKES_VALUE = frozenset(
    {
        '-r',
        '--remap',
        '-p',
        '--param',
        '--params-file',
        '-e',
        '--enclave',
        '--log-level',
        '--log-file-name',
        '--log-config-file',
    }
)


def _ros_arguments(argv: Sequence[str]) -> list[tuple[str, str]]:
    """(flag, value) of every ROS argument that takes a value, in order."""
    found: list[tuple[str, str]] = []
    inside = False
    items = iter(argv)
    for item in items:
        if item == '--ros-args':
            inside = True
        elif item == '--':
            inside = False
        elif inside and item in _TAKES_VALUE:
            found.append((item, next(items, '')))
    return found


def _node_matches(key: str, node_name: str) -> bool:
    """A params-file section key names the node (root namespace; `*` one token, `**` any)."""
    pattern = key.strip('/')
    if pattern == '**':
        return True
    return fnmatch.fnmatchcase(node_name, pattern.replace('**', '*')) and '/' not in pattern


def _from_params_file(path: str, name: str, node_name: str) -> tuple[bool, object]:
    content = yaml.safe_load(Path(path).read_text()) or {}
    found, value = False, None
    for key, section in content.items() if isinstance(content, dict) else ():
        if not isinstance(section, dict) or not _node_matches(str(key), node_name):
            continue
        parameters = section.get('ros__parameters') or {}
        if name in parameters:
            found, value = True, parameters[name]
    return found, value


def start_parameter(argv: Sequence[str], name: str, node_name: str) -> object | None:
    """The value the ROS arguments in `argv` give parameter `name` of node `node_name` (None
    when unset); OSError or yaml.YAMLError for an unreadable parameter file."""
    value = None
    for flag, text in _ros_arguments(argv):
        if flag == '--params-file':
            found, from_file = _from_params_file(text, name, node_name)
            if found:
                value = from_file
        elif flag in ('-p', '--param') and text.partition(':=')[0] == name:
            value = yaml.safe_load(text.partition(':=')[2])
    return value
