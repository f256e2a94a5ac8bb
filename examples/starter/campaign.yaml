# A starter campaign (pathbench init writes it, with the plugin beside it): the plugin tracker
# of pure_pursuit_ff.py against the built-in pure pursuit and Stanley, on the built-in 20 m
# circle (two laps) at three speeds. Run it, then report it:
#   pathbench run campaign.yaml --out results
#   pathbench report results
# Edit freely: courses and trackers by name (pathbench list courses, pathbench list trackers),
# a list under a gain is a sweep.
name: starter
description: pure pursuit with understeer feed-forward (a plugin) against pure pursuit and Stanley on the 20 m circle
plugins: [pure_pursuit_ff.py]
vehicle: e2o
courses: [circle]
speeds_kmh: [10, 20, 30]
trackers:
  pure_pursuit: {k: 0.3, d: 2.0}
  pure_pursuit_ff: {k: 0.3, d: 2.0, k_ff: [0.0, 1.0]}   # k_ff 0: pure pursuit, step for step
  stanley: {}
