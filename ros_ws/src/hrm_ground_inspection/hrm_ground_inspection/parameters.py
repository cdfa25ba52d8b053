"""The parameter table of the ground inspection node (hrm_msgs_py.parameters). Pure Python.

The relay's defaults are RelayConfig's (test_parameters checks it); `key_file` and `bag_path`
get their defaults at start-up ($HRM_KEY_FILE, the time) and are not in the shipped file.
"""

from __future__ import annotations

from hrm_msgs_py.node_parameters import diagnostics_period, link_fault_params
from hrm_msgs_py.parameters import Param, ParameterTable
from hrm_msgs_py.topics import (
    GROUND_TELEMETRY_TOPIC,
    JOINT_STATES_TOPIC,
    LINK_TOPICS,
    TOPICS,
    UDP_NOTEBOOK_TO_INSPECTION,
)

INCOMING_LINKS = (UDP_NOTEBOOK_TO_INSPECTION,)
DEFAULT_RECORD_TOPICS: tuple[str, ...] = (*LINK_TOPICS, JOINT_STATES_TOPIC, GROUND_TELEMETRY_TOPIC)

GROUND_INSPECTION = ParameterTable(
    'ground_inspection',
    (
        Param(
            'frame_period_s',
            0.05,
            'ground bus frame period [s] (simulated time)',
            0.005,
            1.0,
            note='20 Hz',
        ),
        Param(
            'health_every_frames',
            4,
            'poll GroundHealth (SA 4) every this many frames',
            1,
            100,
        ),
        # Declared in lockstep too (which uses the 1553B timing model instead), so the shipped
        # params file, which sets them, is a file of known parameters in either mode.
        Param(
            'response_timeout_s',
            0.02,
            'no-response deadline of a transfer [s] on the wall clock (lockstep: the 1553B '
            'timing model)',
            1e-4,
            1.0,
            read_only=False,
        ),
        Param(
            'response_timeout_wall_s',
            0.01,
            'on the wall clock, a no-response also needs this much wall time [s] since the '
            'command (DDS latency guard; 0 = off)',
            0.0,
            1.0,
            read_only=False,
        ),
        Param(
            'command_max_age_s',
            0.25,
            'joint commands older than this [s] are not forwarded',
            0.005,
            10.0,
            read_only=False,
        ),
        Param(
            'max_commands_per_frame',
            2,
            'queued joint command sets sent per frame (older ones superseded)',
            1,
            8,
            read_only=False,
        ),
        Param(
            'switch_after_failures',
            3,
            'consecutive primary-bus failures before the other bus becomes primary',
            1,
            1000,
            read_only=False,
        ),
        Param(
            'key_file',
            '',
            'operator key file (hex, mode 600) to check the tags of ESTOP/START/RESUME from the '
            "notebook; '' = no key",
            shipped=False,
        ),
        Param(
            'bag_path',
            '',
            "bag folder to record into (must not exist or be empty); '' disables recording",
            shipped=False,
        ),
        Param(
            'bag_chunk_bytes',
            32 * 1024,
            'MCAP chunk size [bytes]: a crash loses at most one chunk',
            1024,
            64 * 1024 * 1024,
        ),
        Param(
            'bag_flush_period_s',
            1.0,
            'write out the open chunk and metadata.yaml this often [s]',
            0.05,
            600.0,
        ),
        Param(
            'record_topics',
            DEFAULT_RECORD_TOPICS,
            'topics to record (names from hrm_msgs_py.topics)',
            shipped=False,
            choices=tuple(spec.name for spec in TOPICS),
        ),
        diagnostics_period(read_only=False),
        Param(
            'frame_phase_s',
            0.025,
            'lockstep: ground frames start this far into each frame period [s] (half the '
            'joint-bus frame by default)',
            0.0,
            1.0,
            shipped=False,
        ),
        *link_fault_params(INCOMING_LINKS),
    ),
    config='ground_inspection.yaml',
    header='Parameters of /ground_inspection (ros2 run hrm_ground_inspection ground_inspection\n'
    '  --ros-args --params-file <share>/hrm_ground_inspection/config/ground_inspection.yaml).\n'
    'Times are simulated time (the node runs with use_sim_time:=true in the rig).\n'
    'key_file defaults to $HRM_KEY_FILE (env.sh sets it); bag_path to outputs/bag_<time>.\n'
    'Generated from hrm_ground_inspection.parameters (tools/parameter_yaml).',
)
