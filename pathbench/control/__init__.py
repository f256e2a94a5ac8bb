"""What drives: the observation, lateral trackers, speed controllers, state estimation."""
