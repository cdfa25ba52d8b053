# The paper's air-bearing experiment (section 3): joints 1, 2, 6, 7 locked at 0, -180, 0, 90 deg,
# joints 3-5 move within the table's limits at <= 2 deg/s, end accuracy 10 mm, from the initial to
# the target configuration of section 3.2. The obstacle sits where the straight joint-space motion
# (the one every joint follows at the speed limit) sweeps the forearm and wrist through it, so the
# plain tracker collides and the escape-velocity planner has to find another way.
name: paper_fig4
description: >-
  Air-bearing table task of the paper (Fig. 4) with one spherical obstacle in the way of the
  straight joint-space motion.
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
  - {shape: sphere, radius_m: 0.08, position_m: [0.35, -1.8, 2.15]}
