"""Tests of parameters: the table agrees with the shipped YAML and RelayConfig's defaults."""

from pathlib import Path

from hrm_ground_inspection import parameters
from hrm_ground_inspection.parameters import GROUND_INSPECTION
from hrm_ground_inspection.relay import RelayConfig
from hrm_msgs_py.parameters import shipped_yaml_mismatches

CONFIG = Path(__file__).resolve().parent.parent / 'config'


def test_shipped_yaml_is_the_tables_text():
    """config/ground_inspection.yaml is generated from the table."""
    assert shipped_yaml_mismatches(parameters, CONFIG) == []


def test_relay_defaults_are_the_relay_config_defaults():
    """The relay rows default to RelayConfig's fields (the wall-clock guard is off there: the
    node's default turns it on for the wall clock)."""
    relay = RelayConfig()
    for name in (
        'frame_period_s',
        'health_every_frames',
        'response_timeout_s',
        'command_max_age_s',
        'max_commands_per_frame',
        'switch_after_failures',
    ):
        assert GROUND_INSPECTION[name].default == getattr(relay, name), name
