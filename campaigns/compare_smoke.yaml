# A small comparison study (seconds): two trackers tuned with the same budget on a short
# straight and arc, tested on a tighter arc and a faster speed, on the path and 0.4 m off;
# tuned twice (seeds 0 and 1), and the test run again on the EKF (two seeds).
name: compare-smoke
description: equal-budget tuning of Stanley and pure pursuit on short courses, held-out test
vehicle: e2o
trackers: {stanley: {}, pure_pursuit: {}}
speed_controller: {pid: {kp: 0.5, ki: 0.1}}
job_timeout_s: 60
claims: claims/paper.yaml
study:
  starts:
    on_path: {}
    offset: {initial_offset: 0.4}
  train:
    - courses: [{kind: straight, name: short, length: 40},
                {kind: circle, name: arc_25m, radius: 25, laps: 0.15}]
      speeds_kmh: [20]
  test:
    - courses: [{kind: circle, name: arc_18m, radius: 18, laps: 0.15}]
      speeds_kmh: [15, 30]
  tuning: {budget: 10, population: 5, seed: 0, replicates: 2}
  conditions:
    - {name: "EKF, no GNSS", estimator: ekf, seeds: 2}
  uncertainty:
    - {name: "Cα x0.9", plant: {cornering_stiffness_scale: 0.9}}
  margin: 0.05
