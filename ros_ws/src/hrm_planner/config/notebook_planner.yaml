# Parameters of the notebook planner node (ros2 run hrm_planner notebook_planner
#   --ros-args --params-file <share>/hrm_planner/config/notebook_planner.yaml).
# Times are simulated seconds (the graph runs with use_sim_time:=true).
/**:
  ros__parameters:
    key_file: ''                 # '' = $HRM_KEY_FILE or ~/.config/hrm_ground_test/operator.key
    control_period_s: 0.05       # 20 Hz closed loop (read-only)
    command_speed_fraction: 0.97 # margin under the speed limit for measured speeds (read-only)
    telemetry_timeout_s: 0.15    # 3 control periods: older telemetry -> hold + fault
    status_period_s: 0.2         # STATUS to the console at 5 Hz
    start_tolerance_deg: 1.0     # START refused when the arm is further from q_initial
    command_lead_s: 0.05         # position command = measured + velocity * lead
    rig_run_timeout_s: 2.0       # after START the rig must report RUN within this
    operator_timeout_s: 1.0      # deadman: no heartbeat (once armed) this long -> PAUSED; 0 off
    marker_period_s: 0.2
    diagnostics_period_s: 1.0
    trajectory_samples: 200
    # UDP link fault injection on the incoming links (hrm_msgs_py.link_faults_node), each
    # settable at run time: ros2 param set /notebook_planner link_fault_loss 0.2
    link_fault_loss: 0.0          # fraction of incoming datagrams lost
    link_fault_duplicate: 0.0     # ... delivered twice
    link_fault_reorder: 0.0       # ... overtaken by the next one (at most 0.5)
    link_fault_corrupt: 0.0       # ... with 1-3 bits flipped (the CRC check must refuse them)
    link_fault_seed: 0            # seed of the draws (the same run, the same faults)
    link_fault_links: ['']        # incoming UDP topics they apply to; [''] = all:
    #   /hrm/udp/console_to_notebook
    #   /hrm/udp/inspection_to_notebook
    # Where a task's target state comes from: 'scenario' (the VR method: the virtual model's
    # target state, as uploaded) or 'vision' (the machine-vision baseline: /vision_target's
    # estimate from the end camera). With 'vision' the notebook waits for the camera frame
    # after the upload (the end camera's frame_period_s) and refuses a task without an estimate.
    target_source: scenario       # (read-only)
    camera_frame_period_s: 0.1    # must match /end_camera's frame_period_s (read-only)
    vision_timeout_s: 10.0        # wall seconds (read-only)
