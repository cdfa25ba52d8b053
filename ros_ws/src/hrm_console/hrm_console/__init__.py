"""Operator console of the HRM ground test rig: loads a scenario and commands the rig over the
UDP link."""
