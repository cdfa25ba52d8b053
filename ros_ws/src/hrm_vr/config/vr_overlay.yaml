# Parameters of the VR overlay (ros2 run hrm_vr vr_overlay --ros-args --params-file
#   <share>/hrm_vr/config/vr_overlay.yaml). One overlay per end-camera image.
/**:
  ros__parameters:
    diagnostics_period_s: 1.0    # wall seconds between /diagnostics messages (read-only)
