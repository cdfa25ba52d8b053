# Parameters of /ground_inspection (ros2 run hrm_ground_inspection ground_inspection
#   --ros-args --params-file <share>/hrm_ground_inspection/config/ground_inspection.yaml).
# Times are simulated time (the node runs with use_sim_time:=true in the rig).
# key_file defaults to $HRM_KEY_FILE (env.sh sets it); bag_path to outputs/bag_<time>.
# Generated from hrm_ground_inspection.parameters (tools/parameter_yaml).
/**:
  ros__parameters:
    # ground bus frame period [s] (simulated time) (0.005 .. 1, read-only); 20 Hz
    frame_period_s: 0.05
    # poll GroundHealth (SA 4) every this many frames (1 .. 100, read-only)
    health_every_frames: 4
    # no-response deadline of a transfer [s] on the wall clock (lockstep: the 1553B timing model)
    # (0.0001 .. 1)
    response_timeout_s: 0.02
    # on the wall clock, a no-response also needs this much wall time [s] since the command (DDS
    # latency guard; 0 = off) (0 .. 1)
    response_timeout_wall_s: 0.01
    # joint commands older than this [s] are not forwarded (0.005 .. 10)
    command_max_age_s: 0.25
    # queued joint command sets sent per frame (older ones superseded) (1 .. 8)
    max_commands_per_frame: 2
    # consecutive primary-bus failures before the other bus becomes primary (1 .. 1000)
    switch_after_failures: 3
    # MCAP chunk size [bytes]: a crash loses at most one chunk (1024 .. 6.71089e+07, read-only)
    bag_chunk_bytes: 32768
    # write out the open chunk and metadata.yaml this often [s] (0.05 .. 600, read-only)
    bag_flush_period_s: 1.0
    # period of /diagnostics [s] (0.05 .. 60)
    diagnostics_period_s: 1.0
    # fault injection: fraction of incoming UDP datagrams lost (0 = none); settable at run time (0
    # .. 1)
    link_fault_loss: 0.0
    # fault injection: fraction of incoming UDP datagrams delivered twice (0 = none); settable at
    # run time (0 .. 1)
    link_fault_duplicate: 0.0
    # fault injection: fraction of incoming UDP datagrams overtaken by the next one (0 = none);
    # settable at run time (0 .. 0.5)
    link_fault_reorder: 0.0
    # fault injection: fraction of incoming UDP datagrams corrupted by 1-3 bit flips (0 = none);
    # settable at run time (0 .. 1)
    link_fault_corrupt: 0.0
    # fault injection: seed of the draws (the same run, the same faults) (0 .. 2.14748e+09)
    link_fault_seed: 0
    # fault injection: incoming UDP topics the faults apply to; [''] = all of this node's
    # (/hrm/udp/notebook_to_inspection)
    link_fault_links: ['']
