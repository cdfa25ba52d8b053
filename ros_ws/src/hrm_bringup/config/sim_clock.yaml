# Lockstep clock parameters (the clock node runs on the wall clock; never set use_sim_time).
/**:
  ros__parameters:
    real_time_factor: 1.0   # 0 = unpaced (as fast as the graph goes)
    start_paused: false
    grace_s: 2.0
    start_settle_s: 0.3
    diagnostics_period_s: 1.0
