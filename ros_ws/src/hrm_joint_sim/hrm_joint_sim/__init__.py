"""Joint controllers (1553B remote terminals) and the central controller (bus controller) of the
HRM ground test rig."""
