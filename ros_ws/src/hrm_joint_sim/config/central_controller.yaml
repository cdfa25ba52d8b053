# Central controller parameters (times in simulated seconds).
/**:
  ros__parameters:
    minor_frame_s: 0.05          # joint-bus minor frame = 20 Hz control step
    major_frame_s: 1.0           # 20 minor frames; sync + one health mode code per RT
    response_timeout_s: 0.02     # wall-clock mode only; lockstep uses the 1553B timing model
    watchdog_s: 0.5              # HOLD when no new ground command for this long
    command_extrapolation_s: 0.1
    offline_after_frames: 2      # silent on both buses this many frames: offline (FAULT)
    initial_positions_rad: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    diagnostics_period_s: 1.0
