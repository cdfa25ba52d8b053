"""Message definition text and type hash of a ROS message type, for MCAP schemas (no rclpy).

rosbag2 stores each topic's schema in the 'ros2msg' encoding: the type's own .msg text, then
for every type it depends on (recursively, each once, depth first in field order) a block

    ================================================================================
    MSG: pkg/Type
    <that type's .msg text>

The .msg files are the ones installed with the interface packages (share/<pkg>/msg/<Type>.msg,
found through the ament index), so the text is exactly the source the types were generated from.
The type hash (RIHS01_...) comes from the generated share/<pkg>/msg/<Type>.json.
"""

from __future__ import annotations

import json
import re
from functools import cache
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

from hrm_ground_inspection.errors import MessageDefinitionError

SEPARATOR = '=' * 80
PRIMITIVE_TYPES = frozenset(
    {
        'bool',
        'byte',
        'char',
        'float32',
        'float64',
        'int8',
        'uint8',
        'int16',
        'uint16',
        'int32',
        'uint32',
        'int64',
        'uint64',
        'string',
        'wstring',
    }
)
_TYPE_NAME = re.compile(r'^(?P<pkg>[A-Za-z_][A-Za-z0-9_]*)/(?:msg/)?(?P<name>[A-Za-z0-9_]+)$')


def split_type_name(type_name: str) -> tuple[str, str]:
    """('pkg', 'Type') of 'pkg/msg/Type' or 'pkg/Type'."""
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise MessageDefinitionError(type_name, "not of the form 'pkg/msg/Type'")
    return match['pkg'], match['name']


def msg_path(type_name: str) -> Path:
    """Installed .msg file of a type."""
    package, name = split_type_name(type_name)
    try:
        share = Path(get_package_share_directory(package))
    except PackageNotFoundError:
        raise MessageDefinitionError(
            type_name, f'package {package!r} is not in the ament index (AMENT_PREFIX_PATH)'
        ) from None
    path = share / 'msg' / f'{name}.msg'
    if not path.is_file():
        raise MessageDefinitionError(type_name, 'no .msg file', (str(path),))
    return path


def field_dependencies(package: str, text: str) -> list[str]:
    """'pkg/Type' of every non-primitive field type of a .msg text, in order, without repeats."""
    found: list[str] = []
    for raw_line in text.splitlines():
        line = raw_line.split('#', 1)[0].strip()
        if not line:
            continue
        field_type = line.split()[0]
        base = re.sub(r'\[.*\]$', '', field_type)
        base = re.sub(r'<=\d+$', '', base)
        if base in PRIMITIVE_TYPES:
            continue
        full = base if '/' in base else f'{package}/{base}'
        dep_package, dep_name = split_type_name(full)
        dependency = f'{dep_package}/{dep_name}'
        if dependency not in found:
            found.append(dependency)
    return found


@cache
def message_definition(type_name: str) -> str:
    """The full ros2msg definition text of `type_name` (e.g. 'sensor_msgs/msg/JointState')."""
    package, _name = split_type_name(type_name)
    text = msg_path(type_name).read_text(encoding='utf-8')
    blocks = [text.rstrip('\n')]
    seen: set[str] = set()

    def visit(dep_package: str, dep_text: str) -> None:
        for dependency in field_dependencies(dep_package, dep_text):
            if dependency in seen:
                continue
            seen.add(dependency)
            dep_pkg, dep_name = split_type_name(dependency)
            body = msg_path(f'{dep_pkg}/msg/{dep_name}').read_text(encoding='utf-8')
            blocks.append(f'{SEPARATOR}\nMSG: {dependency}\n{body.rstrip(chr(10))}')
            visit(dep_pkg, body)

    visit(package, text)
    return '\n'.join(blocks) + '\n'


@cache
def type_hash(type_name: str) -> str:
    """RIHS01 type hash of a type from its generated .json ('' when the file has none)."""
    path = msg_path(type_name).with_suffix('.json')
    if not path.is_file():
        return ''
    canonical = '{}/msg/{}'.format(*split_type_name(type_name))
    for entry in json.loads(path.read_text(encoding='utf-8')).get('type_hashes', []):
        if entry.get('type_name') == canonical:
            return str(entry.get('hash_string', ''))
    return ''
