"""Exceptions of hrm_joint_sim: one base, a parameter error that stops a node with its name."""

from __future__ import annotations

from hrm_msgs_py.errors import ConfigError as LinkConfigError


class JointSimError(Exception):
    """Base of every error raised by hrm_joint_sim (catch this at a node's boundary)."""


class ConfigError(JointSimError):
    """A configuration value (node parameter or core config field) that is invalid."""

    def __init__(self, parameter: str, value: object, expected: str) -> None:
        self.parameter = parameter
        self.value = value
        self.expected = expected
        super().__init__(f'parameter {parameter}={value!r} is invalid: expected {expected}')


# How the package's executables report a bad configuration (hrm_msgs_py.node_main.run_node);
# the fault parameters are checked by hrm_msgs_py.mil1553.LinkFaults.
START_ERRORS: dict[type[Exception], tuple[str, str]] = {
    ConfigError: ('bad parameter', ''),
    LinkConfigError: ('bad parameter', ''),
}
