"""Bring-up of the whole HRM ground test node graph as separate processes, the simulated clock
and the demo."""
