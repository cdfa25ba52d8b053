"""Tests of parameters: the VR tables agree with their shipped YAML and the viewer's default."""

from pathlib import Path

from hrm_msgs_py.parameters import shipped_yaml_mismatches
from hrm_vr import parameters
from hrm_vr.parameters import VR_VIEWER
from hrm_vr.viewer import DEFAULT_PORT

CONFIG = Path(__file__).resolve().parent.parent / 'config'


def test_shipped_yaml_is_the_tables_text():
    """config/end_camera, vr_overlay, vr_viewer and vision_target.yaml come from the tables."""
    assert shipped_yaml_mismatches(parameters, CONFIG) == []


def test_viewer_port_default_is_the_viewers():
    """The port row defaults to the viewer's DEFAULT_PORT."""
    assert VR_VIEWER['port'].default == DEFAULT_PORT
