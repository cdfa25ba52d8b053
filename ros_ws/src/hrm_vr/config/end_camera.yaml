# Parameters of the end camera (ros2 run hrm_vr end_camera --ros-args --params-file
#   <share>/hrm_vr/config/end_camera.yaml). 640 x 480, 32 deg horizontal field of view.
# Generated from hrm_vr.parameters (tools/parameter_yaml).
/**:
  ros__parameters:
    # simulated time between frames [s] (0.1 = 10 Hz) (0.01 .. 1, read-only)
    frame_period_s: 0.1
    # wall time between /diagnostics messages [s] (0.1 .. 60, read-only)
    diagnostics_period_s: 1.0
