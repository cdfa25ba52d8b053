"""Ground inspection equipment: 1553B ground-bus controller, UDP relay to the simulation notebook, and MCAP recorder."""
