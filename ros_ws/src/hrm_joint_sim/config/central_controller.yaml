# Central controller parameters (times in simulated seconds). Generated from
# hrm_joint_sim.parameters (tools/parameter_yaml).
/**:
  ros__parameters:
    # joint-bus minor frame = control period [s, simulated] (0.001 .. 1, read-only); 20 Hz control
    # step
    minor_frame_s: 0.05
    # joint-bus major frame [s], a whole multiple of minor_frame_s (0.008 .. 60, read-only); sync +
    # one health mode code per RT
    major_frame_s: 1.0
    # no-response deadline after a command [s, simulated], <= 0.45 * minor_frame_s (0.0001 .. 0.45,
    # read-only); wall-clock mode only; lockstep uses the 1553B timing model
    response_timeout_s: 0.02
    # hold the arm when no new ground command came for this long [s] (0.002 .. 60, read-only)
    watchdog_s: 0.5
    # longest extrapolation of a ground set-point [s] (0 .. 60, read-only)
    command_extrapolation_s: 0.1
    # frames silent on both buses before a joint is offline (FAULT) (1 .. 1000, read-only)
    offline_after_frames: 2
    # joint angles [rad] reported until the first poll (read-only)
    initial_positions_rad: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    # period of /diagnostics [s] (0.05 .. 60, read-only)
    diagnostics_period_s: 1.0
