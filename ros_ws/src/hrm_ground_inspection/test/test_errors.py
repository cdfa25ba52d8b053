"""Tests of errors: one base, each exception keeps the data needed to debug it."""

from hrm_ground_inspection.errors import (
    ConfigError,
    GroundInspectionError,
    MessageDefinitionError,
    RecorderError,
    UnknownRecordTopicError,
)


def test_every_error_derives_from_the_base_and_names_its_data():
    """Messages name the parameter/type/path; attributes keep the values."""
    errors = [
        ConfigError('frame_period_s', 5.0, '0.005 .. 1.0 s'),
        MessageDefinitionError('a/msg/B', 'no .msg file', ('/x/B.msg',)),
        RecorderError('/bag', 'folder exists'),
        UnknownRecordTopicError('/bag', '/t', ('/a', '/b')),
    ]
    assert all(isinstance(e, GroundInspectionError) for e in errors)
    assert 'frame_period_s=5.0' in str(errors[0]) and errors[0].value == 5.0
    assert '/x/B.msg' in str(errors[1]) and errors[1].type_name == 'a/msg/B'
    assert errors[2].path == '/bag' and 'folder exists' in str(errors[2])
    assert errors[3].known == ('/a', '/b') and '/a, /b' in str(errors[3])
