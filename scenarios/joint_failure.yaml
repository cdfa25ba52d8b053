# Extension key joint_failures: a joint declared failed mid-run is locked at its angle.
name: joint_failure
description: The three-obstacle 7-DOF task with joint 2 failing (locked where it is)
  at t = 4 s; the six remaining joints finish the three-dimensional task.
q_initial_deg: [3.546, 135.139, -106.752, 134.595, -56.451, -23.002, 98.311]
q_target_deg: [-12.798, 144.066, -191.791, 180.227, -49.585, -53.65, 150.228]
max_joint_speed_deg_s: 5.0
time_limit_s: 120.0
obstacles:
- shape: box
  size_m: [0.094, 0.096, 0.07]
  position_m: [0.6616, -0.6068, 0.762]
  rpy_deg: [7.9, -54.7, 89.3]
- shape: capsule
  radius_m: 0.039
  length_m: 0.127
  position_m: [0.5835, -0.534, 0.6536]
  rpy_deg: [0.1, -76.1, -2.1]
- shape: sphere
  radius_m: 0.078
  position_m: [0.0304, -0.7807, 0.1092]
joint_failures:
- {joint: 2, t_s: 4.0}
