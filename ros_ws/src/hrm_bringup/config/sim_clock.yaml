# Simulated clock parameters (the clock node runs on the wall clock; never set use_sim_time).
/**:
  ros__parameters:
    real_time_factor: 1.0
    publish_period_s: 0.002
    start_paused: false
    diagnostics_period_s: 1.0
