"""Simulation notebook: the 7-DOF modified D-H model, the pre-selected minimum distance index,
escape-velocity IK (Pinocchio + coal) and the planner node."""
