# Joint controller parameters (one process per joint; pass -p joint_index:=N on the command line,
# it also names the node joint_controller_N). Defaults: the paper's air-bearing joints.
/**:
  ros__parameters:
    initial_position_rad: 0.0
    position_min_rad: -4.71238898038469   # -270 deg, hard limit
    position_max_rad: 4.71238898038469    # +270 deg, hard limit
    speed_limit_rad_s: 0.03490658503988659  # 2 deg/s
    accel_limit_rad_s2: 0.17453292519943295  # 10 deg/s^2
    encoder_lsb_rad: 9.5367431640625e-07    # 2**-20 rad
    position_gain_1_s: 5.0
    servo_step_s: 0.005
    watchdog_s: 0.25
    tracking_error_limit_rad: 0.05
    stall_time_s: 0.02                  # demand without motion this long: a stall
    encoder_mismatch_limit_rad: 0.001   # link- vs motor-side encoder: ENCODER fault
    update_period_s: 0.05
    diagnostics_period_s: 1.0
    fault_no_response: false
    fault_stuck: false
    fault_drift_rad_s: 0.0
    fault_dead_bus: ''                  # dead transceivers: 'a', 'b' or 'ab'
    fault_word_error_bus: ''            # word errors in the answers on bus 'a' or 'b'
    fault_word_error_kind: parity       # parity (last word) or sync (status word as data sync)
    fault_word_error_every: 1           # every n-th answer on that bus
