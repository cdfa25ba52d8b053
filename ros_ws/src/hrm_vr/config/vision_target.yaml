# The vision baseline node (ros2 run hrm_vr vision_target) has no parameters of its
# own: it answers each task the notebook loads with an estimate from the first camera
# frame after it. Generated from hrm_vr.parameters (tools/parameter_yaml).
/**:
  ros__parameters: {}
