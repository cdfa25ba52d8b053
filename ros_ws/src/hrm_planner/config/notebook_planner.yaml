# Parameters of the notebook planner node (ros2 run hrm_planner notebook_planner
#   --ros-args --params-file <share>/hrm_planner/config/notebook_planner.yaml).
# Times are simulated seconds (the graph runs with use_sim_time:=true).
# Generated from hrm_planner.parameters (tools/parameter_yaml).
/**:
  ros__parameters:
    # operator HMAC key file (hex, mode 600); empty: $HRM_KEY_FILE or
    # ~/.config/hrm_ground_test/operator.key (read-only)
    key_file: ''
    # control step of the closed loop [s, sim time] (0.001 .. 1, read-only); 20 Hz
    control_period_s: 0.05
    # joint telemetry older than this [s] is stale: the arm holds (0.001 .. 60); 3 control periods
    telemetry_timeout_s: 0.15
    # period of STATUS to the console [s] (0.001 .. 60)
    status_period_s: 0.2
    # START is refused when a joint is further than this from the task's initial configuration
    # [deg] (0 .. 180)
    start_tolerance_deg: 1.0
    # position command = measured + velocity * this [s] (0 .. 1)
    command_lead_s: 0.05
    # after START, the rig must report RUN within this [s] or the task fails (0.001 .. 60)
    rig_run_timeout_s: 2.0
    # operator deadman: a running task whose console sends heartbeats pauses (the arm holds) after
    # this long without an operator datagram [s, sim time]; 0 disables (0 .. 60, read-only)
    operator_timeout_s: 1.0
    # period of the marker array [s] (0.01 .. 60)
    marker_period_s: 0.2
    # period of /diagnostics [s] (0.05 .. 60)
    diagnostics_period_s: 1.0
    # joint commands stay below this fraction of the scenario speed limit, a margin for sampling
    # jitter and servo lag in the measured speeds (0.5 .. 1, read-only)
    command_speed_fraction: 0.97
    # points of the published JointTrajectory (2 .. 10000)
    trajectory_samples: 200
    # where a task's target state comes from: 'scenario' (the VR method: the virtual model's target
    # state, as uploaded) or 'vision' (the machine-vision baseline: the vision node's estimate from
    # the end camera, mark points + PnP + IK) (read-only)
    target_source: 'scenario'
    # the end camera's frame_period_s [s, sim time]: with target_source 'vision' the notebook waits
    # for the frame after the upload (0.01 .. 1, read-only); must match /end_camera's
    # frame_period_s
    camera_frame_period_s: 0.1
    # with target_source 'vision': a task whose target estimate has not come within this [s, wall
    # time] is refused (0.1 .. 600, read-only)
    vision_timeout_s: 10.0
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
    # (/hrm/udp/console_to_notebook, /hrm/udp/inspection_to_notebook)
    link_fault_links: ['']
