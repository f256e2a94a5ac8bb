"""The world: vehicle parameters and models, paths, courses, road disturbances, sensor noise."""
