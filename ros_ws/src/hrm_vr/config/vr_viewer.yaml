# Parameters of the live 3-D viewer (ros2 run hrm_vr vr_viewer --ros-args
#   --params-file <share>/hrm_vr/config/vr_viewer.yaml). The page is served on 127.0.0.1
# only.
# Generated from hrm_vr.parameters (tools/parameter_yaml).
/**:
  ros__parameters:
    # first TCP port tried for the page on 127.0.0.1 (the next ones when it is taken; 0: any free
    # port) (0 .. 65535, read-only)
    port: 7000
    # most scene updates sent to the browser per wall second [Hz] (1 .. 60, read-only)
    update_rate_hz: 20.0
