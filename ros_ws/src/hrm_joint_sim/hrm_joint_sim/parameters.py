"""The parameter tables of the joint controller and the central controller nodes.

Each row is one parameter (hrm_msgs_py.parameters): its descriptor, its check and its line in
the shipped config/<node>.yaml all come from here. The defaults are the core configs' defaults
(ServoConfig, CentralConfig; test_parameters checks they agree). Pure Python (no rclpy).
"""

from __future__ import annotations

from hrm_msgs_py.node_parameters import diagnostics_period
from hrm_msgs_py.parameters import Param, ParameterTable
from hrm_msgs_py.topics import JOINT_COUNT

_FAULTS = 'fault injection: '

JOINT_CONTROLLER = ParameterTable(
    'joint_controller_<i>',
    (
        Param(
            'joint_index',
            1,
            f'joint 1..{JOINT_COUNT} (picks the RT address)',
            1,
            JOINT_COUNT,
            shipped=False,
        ),
        Param('initial_position_rad', 0.0, 'joint angle [rad] at start-up', -7.9, 7.9),
        Param(
            'position_min_rad',
            -4.71238898038469,
            'hard lower joint limit [rad]',
            -7.9,
            0.0,
            note='-270 deg',
        ),
        Param(
            'position_max_rad',
            4.71238898038469,
            'hard upper joint limit [rad]',
            0.0,
            7.9,
            note='+270 deg',
        ),
        Param(
            'speed_limit_rad_s',
            0.03490658503988659,
            'joint speed limit [rad/s]',
            1e-6,
            10.0,
            note='2 deg/s',
        ),
        Param(
            'accel_limit_rad_s2',
            0.17453292519943295,
            'joint acceleration limit [rad/s^2]',
            1e-6,
            100.0,
            note='10 deg/s^2',
        ),
        Param(
            'encoder_lsb_rad',
            9.5367431640625e-07,
            'encoder quantization step [rad]',
            1e-12,
            0.01,
            note='2**-20 rad',
        ),
        Param(
            'position_gain_1_s',
            5.0,
            'position loop gain [1/s] (<= 0.5/servo_step_s)',
            0.0,
            5000.0,
        ),
        Param('servo_step_s', 0.005, 'servo integration step [s, simulated]', 1e-4, 0.1),
        Param('watchdog_s', 0.25, 'hold when no command arrived for this long [s]', 0.01, 60.0),
        Param(
            'tracking_error_limit_rad',
            0.05,
            'set-point error [rad] reported as TRACKING_ERROR',
            1e-6,
            1.0,
        ),
        Param(
            'stall_time_s',
            0.02,
            'demand without motor motion for this long [s] is a stall (TRACKING_ERROR)',
            1e-4,
            10.0,
        ),
        Param(
            'encoder_mismatch_limit_rad',
            0.001,
            'link- vs motor-side encoder disagreement [rad] reported as ENCODER',
            1e-9,
            1.0,
        ),
        Param(
            'update_period_s',
            0.05,
            'servo advance period [s] between bus transfers',
            0.001,
            1.0,
        ),
        diagnostics_period(),
        Param(
            'fault_no_response',
            False,
            _FAULTS + 'the terminal answers on neither bus',
            read_only=False,
        ),
        Param('fault_stuck', False, _FAULTS + 'the joint does not move', read_only=False),
        Param(
            'fault_drift_rad_s',
            0.0,
            _FAULTS + 'encoder drift rate [rad/s]',
            -1.0,
            1.0,
            read_only=False,
        ),
        Param(
            'fault_dead_bus',
            '',
            _FAULTS + "dead bus, '' (none), 'a', 'b' or 'ab' (both)",
            read_only=False,
            choices=('', 'a', 'b', 'ab'),
        ),
        Param(
            'fault_word_error_bus',
            '',
            _FAULTS + "word errors in the answers on bus '' (none), 'a' or 'b'",
            read_only=False,
            choices=('', 'a', 'b'),
        ),
        Param(
            'fault_word_error_kind',
            'parity',
            _FAULTS + "'parity' (last word's parity bit) or 'sync' (status word sent with a "
            'data sync)',
            read_only=False,
            choices=('parity', 'sync'),
        ),
        Param(
            'fault_word_error_every',
            1,
            _FAULTS + 'every n-th answer on that bus has the word error',
            1,
            1000,
            read_only=False,
        ),
    ),
    config='joint_controller.yaml',
    header='Joint controller parameters (one process per joint). joint_index is not set here: it\n'
    'differs per process (-p joint_index:=N, or a params file of its own) and names the node\n'
    "joint_controller_N. Defaults: the paper's air-bearing joints.\n"
    'Generated from hrm_joint_sim.parameters (tools/parameter_yaml).',
)
SERVO_FIELDS: dict[str, str] = {
    **{
        name: name
        for name in (
            'position_min_rad',
            'position_max_rad',
            'speed_limit_rad_s',
            'accel_limit_rad_s2',
            'encoder_lsb_rad',
            'position_gain_1_s',
            'watchdog_s',
            'tracking_error_limit_rad',
            'stall_time_s',
            'encoder_mismatch_limit_rad',
        )
    },
    'servo_step_s': 'step_s',
}
"""Joint controller parameter -> the ServoConfig field it sets."""
FAULT_PARAMETERS = tuple(p.name for p in JOINT_CONTROLLER if p.name.startswith('fault_'))
"""The joint controller's run-time settable fault injection parameters."""

CENTRAL_CONTROLLER = ParameterTable(
    'central_controller',
    (
        Param(
            'minor_frame_s',
            0.05,
            'joint-bus minor frame = control period [s, simulated]',
            0.001,
            1.0,
            note='20 Hz control step',
        ),
        Param(
            'major_frame_s',
            1.0,
            'joint-bus major frame [s], a whole multiple of minor_frame_s',
            0.008,
            60.0,
            note='sync + one health mode code per RT',
        ),
        Param(
            'response_timeout_s',
            0.02,
            'no-response deadline after a command [s, simulated], <= 0.45 * minor_frame_s',
            1e-4,
            0.45,
            note='wall-clock mode only; lockstep uses the 1553B timing model',
        ),
        Param(
            'watchdog_s',
            0.5,
            'hold the arm when no new ground command came for this long [s]',
            0.002,
            60.0,
        ),
        Param(
            'command_extrapolation_s',
            0.1,
            'longest extrapolation of a ground set-point [s]',
            0.0,
            60.0,
        ),
        Param(
            'offline_after_frames',
            2,
            'frames silent on both buses before a joint is offline (FAULT)',
            1,
            1000,
        ),
        Param(
            'initial_positions_rad',
            (0.0,) * JOINT_COUNT,
            'joint angles [rad] reported until the first poll',
        ),
        diagnostics_period(),
    ),
    config='central_controller.yaml',
    header='Central controller parameters (times in simulated seconds). Generated from\n'
    'hrm_joint_sim.parameters (tools/parameter_yaml).',
)
