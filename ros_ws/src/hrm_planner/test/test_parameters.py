"""Tests of parameters: the table agrees with the shipped YAML and SessionConfig's defaults."""

import math
from pathlib import Path

from hrm_msgs_py.parameters import shipped_yaml_mismatches
from hrm_planner import parameters
from hrm_planner.notebook_session import SessionConfig
from hrm_planner.parameters import NOTEBOOK_PLANNER

CONFIG = Path(__file__).resolve().parent.parent / 'config'


def test_shipped_yaml_is_the_tables_text():
    """config/notebook_planner.yaml is generated from the table."""
    assert shipped_yaml_mismatches(parameters, CONFIG) == []


def test_session_defaults_are_the_session_config_defaults():
    """The session rows default to SessionConfig's fields (the tolerance set in degrees)."""
    session = SessionConfig()
    for name in (
        'control_period_s',
        'telemetry_timeout_s',
        'status_period_s',
        'command_lead_s',
        'rig_run_timeout_s',
        'operator_timeout_s',
    ):
        assert NOTEBOOK_PLANNER[name].default == getattr(session, name), name
    tolerance_rad = math.radians(NOTEBOOK_PLANNER['start_tolerance_deg'].default)
    assert tolerance_rad == session.start_tolerance_rad
