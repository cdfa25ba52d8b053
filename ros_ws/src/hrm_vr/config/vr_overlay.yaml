# Parameters of the VR overlay (ros2 run hrm_vr vr_overlay --ros-args --params-file
#   <share>/hrm_vr/config/vr_overlay.yaml). One overlay per end-camera image.
# Generated from hrm_vr.parameters (tools/parameter_yaml).
/**:
  ros__parameters:
    # wall time between /diagnostics messages [s] (0.1 .. 60, read-only)
    diagnostics_period_s: 1.0
