"""Bring-up of the whole HRM ground test node graph as separate processes, and the simulated clock."""
