# Parameters of the end camera (ros2 run hrm_vr end_camera --ros-args --params-file
#   <share>/hrm_vr/config/end_camera.yaml). 640 x 480, 32 deg horizontal field of view.
/**:
  ros__parameters:
    frame_period_s: 0.1          # simulated seconds between frames: 10 Hz (read-only)
    diagnostics_period_s: 1.0    # wall seconds between /diagnostics messages (read-only)
