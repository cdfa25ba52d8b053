"""Tests of parameters: the console's table agrees with its shipped YAML."""

from pathlib import Path

from hrm_console import parameters
from hrm_msgs_py.parameters import shipped_yaml_mismatches

CONFIG = Path(__file__).resolve().parent.parent / 'config'


def test_shipped_yaml_is_the_tables_text():
    """config/console.yaml is generated from the table."""
    assert shipped_yaml_mismatches(parameters, CONFIG) == []
