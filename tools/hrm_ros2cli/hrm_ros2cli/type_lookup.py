"""Import a generated interface class from 'pkg/msg/Type' or 'pkg/Type', as rosidl_runtime_py does.

No per-type code: any message of any installed interface package resolves the same way.
"""

import importlib
from typing import Any

from hrm_ros2cli.errors import InvalidMessageTypeError


def split_type_name(type_name: str, interface_kind: str = 'msg') -> tuple[str, str, str]:
    """Return (package, kind, name) for 'pkg/kind/Name' or the short form 'pkg/Name'."""
    parts = type_name.split('/')
    if len(parts) == 2:
        parts = [parts[0], interface_kind, parts[1]]
    if len(parts) != 3 or not all(parts):
        raise InvalidMessageTypeError(type_name, "expected 'package/msg/Type' or 'package/Type'")
    if parts[1] != interface_kind:
        raise InvalidMessageTypeError(
            type_name, f"the middle part must be '{interface_kind}', not '{parts[1]}'"
        )
    return parts[0], parts[1], parts[2]


def get_message_class(type_name: str) -> Any:
    """Return the Python class generated for the message `type_name`."""
    package, kind, name = split_type_name(type_name, 'msg')
    try:
        module = importlib.import_module(f'{package}.{kind}')
    except ModuleNotFoundError as error:
        raise InvalidMessageTypeError(
            type_name, f"no interface package '{package}' is installed ({error})"
        ) from error
    message_class = getattr(module, name, None)
    if message_class is None or not hasattr(message_class, 'get_fields_and_field_types'):
        known = sorted(n for n in dir(module) if not n.startswith('_') and n[0].isupper())
        raise InvalidMessageTypeError(
            type_name, f"package '{package}' has no message '{name}' (it has: {', '.join(known)})"
        )
    return message_class


def full_type_name(message_class: Any) -> str:
    """Return 'pkg/msg/Type' for a generated message class."""
    package = message_class.__module__.split('.')[0]
    return f'{package}/msg/{message_class.__name__}'
