"""Ground inspection equipment: 1553B ground-bus BC, UDP relay to the notebook, MCAP recorder."""
