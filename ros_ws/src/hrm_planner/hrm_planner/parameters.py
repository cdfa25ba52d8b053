"""The parameter table of the notebook planner node (hrm_msgs_py.parameters). Pure Python.

The session's defaults are SessionConfig's (test_parameters checks it; the start tolerance is
set in degrees, the session keeps radians).
"""

from __future__ import annotations

from hrm_msgs_py.node_parameters import diagnostics_period, link_fault_params
from hrm_msgs_py.parameters import Param, ParameterTable
from hrm_msgs_py.topics import UDP_CONSOLE_TO_NOTEBOOK, UDP_INSPECTION_TO_NOTEBOOK
from hrm_msgs_py.udp_link import DEFAULT_KEY_FILE

INCOMING_LINKS = (UDP_CONSOLE_TO_NOTEBOOK, UDP_INSPECTION_TO_NOTEBOOK)
TARGET_SOURCES = ('scenario', 'vision')
"""Where a task's target state comes from: the VR method's uploaded model, or the vision
baseline's estimate."""

NOTEBOOK_PLANNER = ParameterTable(
    'notebook_planner',
    (
        Param(
            'key_file',
            '',
            f'operator HMAC key file (hex, mode 600); empty: $HRM_KEY_FILE or {DEFAULT_KEY_FILE}',
        ),
        Param(
            'control_period_s',
            0.05,
            'control step of the closed loop [s, sim time]',
            0.001,
            1.0,
            note='20 Hz',
        ),
        Param(
            'telemetry_timeout_s',
            0.15,
            'joint telemetry older than this [s] is stale: the arm holds',
            0.001,
            60.0,
            read_only=False,
            note='3 control periods',
        ),
        Param(
            'status_period_s',
            0.2,
            'period of STATUS to the console [s]',
            0.001,
            60.0,
            read_only=False,
        ),
        Param(
            'start_tolerance_deg',
            1.0,
            "START is refused when a joint is further than this from the task's initial "
            'configuration [deg]',
            0.0,
            180.0,
            read_only=False,
        ),
        Param(
            'command_lead_s',
            0.05,
            'position command = measured + velocity * this [s]',
            0.0,
            1.0,
            read_only=False,
        ),
        Param(
            'rig_run_timeout_s',
            2.0,
            'after START, the rig must report RUN within this [s] or the task fails',
            0.001,
            60.0,
            read_only=False,
        ),
        Param(
            'operator_timeout_s',
            1.0,
            'operator deadman: a running task whose console sends heartbeats pauses (the arm '
            'holds) after this long without an operator datagram [s, sim time]; 0 disables',
            0.0,
            60.0,
        ),
        Param(
            'marker_period_s',
            0.2,
            'period of the marker array [s]',
            0.01,
            60.0,
            read_only=False,
        ),
        diagnostics_period(read_only=False),
        Param(
            'command_speed_fraction',
            0.97,
            'joint commands stay below this fraction of the scenario speed limit, a margin for '
            'sampling jitter and servo lag in the measured speeds',
            0.5,
            1.0,
        ),
        Param(
            'trajectory_samples',
            200,
            'points of the published JointTrajectory',
            2,
            10000,
            read_only=False,
        ),
        Param(
            'target_source',
            'scenario',
            "where a task's target state comes from: 'scenario' (the VR method: the virtual "
            "model's target state, as uploaded) or 'vision' (the machine-vision baseline: the "
            "vision node's estimate from the end camera, mark points + PnP + IK)",
            choices=TARGET_SOURCES,
        ),
        Param(
            'camera_frame_period_s',
            0.1,
            "the end camera's frame_period_s [s, sim time]: with target_source 'vision' the "
            'notebook waits for the frame after the upload',
            0.01,
            1.0,
            note="must match /end_camera's frame_period_s",
        ),
        Param(
            'vision_timeout_s',
            10.0,
            "with target_source 'vision': a task whose target estimate has not come within "
            'this [s, wall time] is refused',
            0.1,
            600.0,
        ),
        *link_fault_params(INCOMING_LINKS),
    ),
    config='notebook_planner.yaml',
    header='Parameters of the notebook planner node (ros2 run hrm_planner notebook_planner\n'
    '  --ros-args --params-file <share>/hrm_planner/config/notebook_planner.yaml).\n'
    'Times are simulated seconds (the graph runs with use_sim_time:=true).\n'
    'Generated from hrm_planner.parameters (tools/parameter_yaml).',
)
