"""The one exception base of hrm_ros2cli; `main` prints its text and exits 1, as ros2cli does."""


class Ros2CliError(RuntimeError):
    """A user-facing failure of a `ros2` command; the message is what the user sees."""


class InvalidMessageTypeError(Ros2CliError):
    """A message type string that names no importable message class."""

    def __init__(self, type_name: str, reason: str) -> None:
        self.type_name = type_name
        self.reason = reason
        super().__init__(f"The passed message type '{type_name}' is invalid: {reason}")


class FieldError(Ros2CliError):
    """A YAML value that cannot populate a message field (pub) or select one (echo --field)."""

    def __init__(self, field_path: str, reason: str) -> None:
        self.field_path = field_path
        self.reason = reason
        super().__init__(f"Failed to populate field '{field_path}': {reason}")
