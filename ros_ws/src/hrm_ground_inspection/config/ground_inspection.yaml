# Parameters of /ground_inspection (ros2 run hrm_ground_inspection ground_inspection
#   --ros-args --params-file <share>/hrm_ground_inspection/config/ground_inspection.yaml).
# Times are simulated time (the node runs with use_sim_time:=true in the rig).
/**:
  ros__parameters:
    frame_period_s: 0.05          # ground bus frame (20 Hz), read-only
    health_every_frames: 4        # GroundHealth (SA 4) poll every 4th frame, read-only
    response_timeout_s: 0.02      # no-response deadline of one transfer (sim)
    response_timeout_wall_s: 0.01   # ... and at least this much wall time (DDS latency guard)
    command_max_age_s: 0.25       # joint commands older than this are not forwarded
    max_commands_per_frame: 2     # queued JointCommandSets sent per frame
    switch_after_failures: 3      # primary-bus failures before switching the primary bus
    bag_chunk_bytes: 32768        # MCAP chunk size: a crash loses at most one chunk
    bag_flush_period_s: 1.0       # open chunk + metadata.yaml written out this often
    diagnostics_period_s: 1.0
    # UDP link fault injection on the incoming link (hrm_msgs_py.link_faults_node), each
    # settable at run time: ros2 param set /ground_inspection link_fault_loss 0.2
    link_fault_loss: 0.0          # fraction of incoming datagrams lost
    link_fault_duplicate: 0.0     # ... delivered twice
    link_fault_reorder: 0.0       # ... overtaken by the next one (at most 0.5)
    link_fault_corrupt: 0.0       # ... with 1-3 bits flipped (the CRC check must refuse them)
    link_fault_seed: 0            # seed of the draws (the same run, the same faults)
    link_fault_links: ['']        # incoming UDP topics they apply to; [''] = all:
    #   /hrm/udp/notebook_to_inspection
    # key_file defaults to $HRM_KEY_FILE (env.sh sets it); bag_path to outputs/bag_<time>.
