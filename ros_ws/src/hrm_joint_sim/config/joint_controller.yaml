# Joint controller parameters (one process per joint). joint_index is not set here: it
# differs per process (-p joint_index:=N, or a params file of its own) and names the node
# joint_controller_N. Defaults: the paper's air-bearing joints.
# Generated from hrm_joint_sim.parameters (tools/parameter_yaml).
/**:
  ros__parameters:
    # joint angle [rad] at start-up (-7.9 .. 7.9, read-only)
    initial_position_rad: 0.0
    # hard lower joint limit [rad] (-7.9 .. 0, read-only); -270 deg
    position_min_rad: -4.71238898038469
    # hard upper joint limit [rad] (0 .. 7.9, read-only); +270 deg
    position_max_rad: 4.71238898038469
    # joint speed limit [rad/s] (1e-06 .. 10, read-only); 2 deg/s
    speed_limit_rad_s: 0.03490658503988659
    # joint acceleration limit [rad/s^2] (1e-06 .. 100, read-only); 10 deg/s^2
    accel_limit_rad_s2: 0.17453292519943295
    # encoder quantization step [rad] (1e-12 .. 0.01, read-only); 2**-20 rad
    encoder_lsb_rad: 9.5367431640625e-07
    # position loop gain [1/s] (<= 0.5/servo_step_s) (0 .. 5000, read-only)
    position_gain_1_s: 5.0
    # servo integration step [s, simulated] (0.0001 .. 0.1, read-only)
    servo_step_s: 0.005
    # hold when no command arrived for this long [s] (0.01 .. 60, read-only)
    watchdog_s: 0.25
    # set-point error [rad] reported as TRACKING_ERROR (1e-06 .. 1, read-only)
    tracking_error_limit_rad: 0.05
    # demand without motor motion for this long [s] is a stall (TRACKING_ERROR) (0.0001 .. 10,
    # read-only)
    stall_time_s: 0.02
    # link- vs motor-side encoder disagreement [rad] reported as ENCODER (1e-09 .. 1, read-only)
    encoder_mismatch_limit_rad: 0.001
    # servo advance period [s] between bus transfers (0.001 .. 1, read-only)
    update_period_s: 0.05
    # period of /diagnostics [s] (0.05 .. 60, read-only)
    diagnostics_period_s: 1.0
    # fault injection: the terminal answers on neither bus
    fault_no_response: false
    # fault injection: the joint does not move
    fault_stuck: false
    # fault injection: encoder drift rate [rad/s] (-1 .. 1)
    fault_drift_rad_s: 0.0
    # fault injection: dead bus, '' (none), 'a', 'b' or 'ab' (both)
    fault_dead_bus: ''
    # fault injection: word errors in the answers on bus '' (none), 'a' or 'b'
    fault_word_error_bus: ''
    # fault injection: 'parity' (last word's parity bit) or 'sync' (status word sent with a data
    # sync)
    fault_word_error_kind: 'parity'
    # fault injection: every n-th answer on that bus has the word error (1 .. 1000)
    fault_word_error_every: 1
