# Parameters of the live 3-D viewer (ros2 run hrm_vr vr_viewer --ros-args --params-file
#   <share>/hrm_vr/config/vr_viewer.yaml). The page is served on 127.0.0.1 only.
/**:
  ros__parameters:
    port: 7000                   # first port tried (the next ones when taken; 0: any free)
    update_rate_hz: 20.0         # most scene updates per wall second sent to the browser
