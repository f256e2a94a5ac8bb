"""Linear analysis: the closed loop of each tracker, stability maps."""
