# The air-bearing task with an obstacle that crosses the arm's plane where the upper arm is
# while the tool is already well past it: the arm has to make room by itself, and only an escape
# term that knows the obstacle's velocity gets out of the way in time.
name: moving_obstacle
description: >-
  Paper task; a sphere moves perpendicular to the table plane through the upper arm's place
  around t = 35 s.
locked_joints_deg: {1: 0.0, 2: -180.0, 6: 0.0, 7: 90.0}
q_initial_deg: [0, -180, -136.93, -74.31, 24.57, 0, 90]
q_target_deg: [0, -180, -139.92, 40.68, 20.57, 0, 90]
joint_limits_deg: {3: [-165, -90], 4: [-120, 120], 5: [20, 165]}
max_joint_speed_deg_s: 2.0
goal_tolerance_m: 0.010
goal_joint_tolerance_deg: 0.5
safety_threshold_m: 0.05
time_limit_s: 300
obstacles:
  - {shape: sphere, radius_m: 0.08, position_m: [0.9, -0.56, 0.7], velocity_m_s: [-0.02, 0.0, 0.0]}
