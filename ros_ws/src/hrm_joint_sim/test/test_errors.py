"""Tests of errors: one base, ConfigError carries what is needed to debug."""

from hrm_joint_sim.errors import ConfigError, JointSimError


def test_config_error_names_parameter_value_and_expectation():
    """The message and attributes name the parameter, its value and what was expected."""
    error = ConfigError('watchdog_s', -1.0, 'in [0.1, 60] s')
    assert isinstance(error, JointSimError)
    assert (error.parameter, error.value, error.expected) == ('watchdog_s', -1.0, 'in [0.1, 60] s')
    assert str(error) == 'parameter watchdog_s=-1.0 is invalid: expected in [0.1, 60] s'
