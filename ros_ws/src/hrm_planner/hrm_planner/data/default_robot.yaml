# The project's default 7-DOF arm: the paper's Table 1 (modified D-H, R-perp-R-par-R-perp-R layout)
# with the lengths the paper leaves as symbols a0..a8 filled in for a ground-test arm floating on an
# air-bearing table: two booms a3 = a5 = 1.0 m (the "two arm rods"), short joint housings elsewhere.
# Symbol -> row/column: d1 = a0, d2 = a1, d3 = a2, a_3 (row 4) = a3, d4 = a4, a_4 (row 5) = a5,
# d5 = a6, d6 = a7, d7 = a8.
# The boom radius 0.06 m and housing radius 0.08 m are those of a light tubular arm; the tool point
# sits 0.15 m beyond the last joint housing.
robot:
  dh_modified:
    - {theta_offset_deg: 0,   d_m: 0.30, a_m: 0.0, alpha_deg: 0}     # a0
    - {theta_offset_deg: 90,  d_m: 0.20, a_m: 0.0, alpha_deg: 90}    # a1
    - {theta_offset_deg: 0,   d_m: 0.20, a_m: 0.0, alpha_deg: -90}   # a2
    - {theta_offset_deg: 0,   d_m: 0.10, a_m: 1.0, alpha_deg: 0}     # a4, a3
    - {theta_offset_deg: 0,   d_m: 0.10, a_m: 1.0, alpha_deg: 0}     # a6, a5
    - {theta_offset_deg: -90, d_m: 0.20, a_m: 0.0, alpha_deg: 90}    # a7
    - {theta_offset_deg: 0,   d_m: 0.20, a_m: 0.0, alpha_deg: -90}   # a8
  segment_radius_m: [0.08, 0.08, 0.08, 0.06, 0.06, 0.08, 0.08, 0.06]
  tool_offset_m: [0.0, 0.0, 0.15]
