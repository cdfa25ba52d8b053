"""Tests of errors: one base, each exception keeps the data needed to debug it."""

from hrm_ground_inspection.errors import (
    GroundInspectionError,
    MessageDefinitionError,
    RecorderError,
    UnknownRecordTopicError,
)


def test_every_error_derives_from_the_base_and_names_its_data():
    """Messages name the type/path; attributes keep the values."""
    errors = [
        MessageDefinitionError('a/msg/B', 'no .msg file', ('/x/B.msg',)),
        RecorderError('/bag', 'folder exists'),
        UnknownRecordTopicError('/bag', '/t', ('/a', '/b')),
    ]
    assert all(isinstance(e, GroundInspectionError) for e in errors)
    assert '/x/B.msg' in str(errors[0]) and errors[0].type_name == 'a/msg/B'
    assert errors[1].path == '/bag' and 'folder exists' in str(errors[1])
    assert errors[2].known == ('/a', '/b') and '/a, /b' in str(errors[2])
