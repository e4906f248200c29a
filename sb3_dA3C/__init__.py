"""sb3_dA3C."""
