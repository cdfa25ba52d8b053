"""The parameter tables of the VR nodes (hrm_msgs_py.parameters). Pure Python."""

from __future__ import annotations

from hrm_msgs_py.parameters import Param, ParameterTable

_DIAGNOSTICS_PERIOD = Param(
    'diagnostics_period_s',
    1.0,
    'wall time between /diagnostics messages [s]',
    0.1,
    60.0,
)

END_CAMERA = ParameterTable(
    'end_camera',
    (
        Param(
            'frame_period_s',
            0.1,
            'simulated time between frames [s] (0.1 = 10 Hz)',
            0.01,
            1.0,
        ),
        _DIAGNOSTICS_PERIOD,
    ),
    config='end_camera.yaml',
    header='Parameters of the end camera (ros2 run hrm_vr end_camera --ros-args --params-file\n'
    '  <share>/hrm_vr/config/end_camera.yaml). 640 x 480, 32 deg horizontal field of view.\n'
    'Generated from hrm_vr.parameters (tools/parameter_yaml).',
)

VR_OVERLAY = ParameterTable(
    'vr_overlay',
    (_DIAGNOSTICS_PERIOD,),
    config='vr_overlay.yaml',
    header='Parameters of the VR overlay (ros2 run hrm_vr vr_overlay --ros-args --params-file\n'
    '  <share>/hrm_vr/config/vr_overlay.yaml). One overlay per end-camera image.\n'
    'Generated from hrm_vr.parameters (tools/parameter_yaml).',
)

VR_VIEWER = ParameterTable(
    'vr_viewer',
    (
        Param(
            'port',
            7000,
            'first TCP port tried for the page on 127.0.0.1 (the next ones when it is taken; 0: '
            'any free port)',
            0,
            65535,
        ),
        Param(
            'update_rate_hz',
            20.0,
            'most scene updates sent to the browser per wall second [Hz]',
            1.0,
            60.0,
        ),
    ),
    config='vr_viewer.yaml',
    header='Parameters of the live 3-D viewer (ros2 run hrm_vr vr_viewer --ros-args\n'
    '  --params-file <share>/hrm_vr/config/vr_viewer.yaml). The page is served on 127.0.0.1\n'
    'only.\n'
    'Generated from hrm_vr.parameters (tools/parameter_yaml).',
)

VISION_TARGET = ParameterTable(
    'vision_target',
    (),
    config='vision_target.yaml',
    header='The vision baseline node (ros2 run hrm_vr vision_target) has no parameters of its\n'
    'own: it answers each task the notebook loads with an estimate from the first camera\n'
    'frame after it. Generated from hrm_vr.parameters (tools/parameter_yaml).',
)
