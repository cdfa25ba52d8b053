# Lockstep clock parameters (the clock node runs on the wall clock; never set
# use_sim_time). Generated from hrm_bringup.parameters (tools/parameter_yaml).
/**:
  ros__parameters:
    # simulated seconds per wall second (1.0 = wall clock, 0 = unpaced: as fast as the graph goes);
    # settable at run time (0 .. 1000)
    real_time_factor: 1.0
    # start with simulated time frozen (set paused:=false to run) (read-only)
    start_paused: false
    # wall seconds a participant may hold the graph without a report before it is dropped (dead or
    # hung) (0.05 .. 600, read-only)
    grace_s: 2.0
    # wall seconds between the last admission before the start and the first instant (DDS endpoint
    # matching between the participants) (0 .. 10, read-only)
    start_settle_s: 0.3
    # period of /diagnostics [s] (0.05 .. 60, read-only)
    diagnostics_period_s: 1.0
