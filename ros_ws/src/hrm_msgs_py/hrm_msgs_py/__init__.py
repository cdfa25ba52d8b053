"""MIL-STD-1553B and UDP link protocols, topic names and QoS, and the 1553B bus monitor node of the HRM ground test rig."""
