"""Simulation notebook: the 7-DOF modified D-H model, the pre-selected minimum distance index and escape-velocity IK (Pinocchio + coal), and the planner node."""
