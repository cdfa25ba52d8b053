# The air-bearing task with the target configuration inside a box: refused before any motion.
name: infeasible_target
description: Paper task whose target configuration puts the forearm inside a box obstacle.
locked_joints_deg: {1: 0.0, 2: -180.0, 6: 0.0, 7: 90.0}
q_initial_deg: [0, -180, -136.93, -74.31, 24.57, 0, 90]
q_target_deg: [0, -180, -139.92, 40.68, 20.57, 0, 90]
joint_limits_deg: {3: [-165, -90], 4: [-120, 120], 5: [20, 165]}
max_joint_speed_deg_s: 2.0
obstacles:
  - {shape: box, size_m: [0.3, 0.2, 0.2], position_m: [0.3, -1.3, 1.15], rpy_deg: [0, 0, 0]}
