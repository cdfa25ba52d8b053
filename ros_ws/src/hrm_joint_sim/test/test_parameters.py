"""Tests of parameters: the tables agree with the shipped YAML and the core config defaults."""

from pathlib import Path

from hrm_joint_sim import parameters
from hrm_joint_sim.central_controller import CentralConfig
from hrm_joint_sim.parameters import CENTRAL_CONTROLLER, JOINT_CONTROLLER, SERVO_FIELDS
from hrm_joint_sim.servo import ServoConfig
from hrm_msgs_py.parameters import shipped_yaml_mismatches

CONFIG = Path(__file__).resolve().parent.parent / 'config'


def test_shipped_yaml_is_the_tables_text():
    """config/joint_controller.yaml and central_controller.yaml are generated from the tables."""
    assert shipped_yaml_mismatches(parameters, CONFIG) == []


def test_joint_controller_defaults_are_the_servo_config_defaults():
    """Each servo parameter's default is its ServoConfig field's default."""
    servo = ServoConfig()
    for name, field in SERVO_FIELDS.items():
        assert JOINT_CONTROLLER[name].default == getattr(servo, field), name


def test_central_controller_defaults_are_the_core_config_defaults():
    """The central controller's defaults are CentralConfig's (and its schedule's)."""
    core = CentralConfig()
    defaults = CENTRAL_CONTROLLER.defaults()
    assert defaults['minor_frame_s'] == core.schedule.minor_frame_s
    assert defaults['major_frame_s'] == core.schedule.major_frame_s
    for name in (
        'response_timeout_s',
        'watchdog_s',
        'command_extrapolation_s',
        'offline_after_frames',
        'initial_positions_rad',
    ):
        assert defaults[name] == getattr(core, name), name
