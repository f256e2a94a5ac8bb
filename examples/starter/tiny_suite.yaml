# A tiny suite (seconds on two cores): `pathbench evaluate pure_pursuit_ff.py --suite
# tiny_suite.yaml` scores the plugin against Stanley and pure pursuit by the same protocol
# as the shipped suites (equal-budget tuning, two replicates, a held-out test on the path
# and 0.4 m off it, a perturbed car, the EKF), on short courses. Its card is a preview, not
# a verdict: the shipped suites (`--suite quick`, `--suite standard`) are what cards are
# compared on.
name: tiny
description: equal-budget tuning on a short straight and arc, a held-out tighter, longer arc
vehicle: e2o
trackers: {stanley: {}, pure_pursuit: {}}
speed_controller: {pid: {kp: 0.5, ki: 0.1}}
job_timeout_s: 60
study:
  starts:
    on_path: {}
    offset: {initial_offset: 0.4}
  train:
    - courses: [{kind: straight, name: short, length: 40},
                {kind: circle, name: arc_25m, radius: 25, laps: 0.15}]
      speeds_kmh: [20]
  test:
    - courses: [{kind: circle, name: arc_18m, radius: 18, laps: 0.6}]
      speeds_kmh: [15, 30]
  tuning: {budget: 10, population: 5, seed: 0, replicates: 2}
  uncertainty:
    - {name: "Cα x0.9", plant: {cornering_stiffness_scale: 0.9}}
  conditions:
    - {name: "EKF, no GNSS", estimator: ekf, seeds: 2}
  margin: 0.05
