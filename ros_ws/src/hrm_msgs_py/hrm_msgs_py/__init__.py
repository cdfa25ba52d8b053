"""HRM ground test links: MIL-STD-1553B and UDP protocols, topic names and QoS, bus monitor."""
