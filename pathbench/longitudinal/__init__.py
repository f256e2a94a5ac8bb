"""Speed control: plant identification, plant models, PID design, matched baselines."""
