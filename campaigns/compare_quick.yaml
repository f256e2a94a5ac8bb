# The comparison study reduced to what make run has time for, but complete: every tracker,
# the same protocol and every axis of a verdict as compare.yaml and compare_bmw320i.yaml
# (three tuning replicates, perturbed cars, CommonRoad's multi-body plant, the EKF over
# five seeds), on fewer training and held-out cells and a smaller budget. Its verdicts are
# a preview: the README's headline comes from the full studies (make study-full).
include: compare_bmw320i.yaml
name: compare_quick
description: >-
  The comparison study in brief (make run): CommonRoad vehicle 2, every tracker tuned three
  times with a budget of 10 on 5 training runs, 4 held-out runs, every axis of a verdict.
study:
  train:
    - {courses: [straight, lane_change, circle, sinusoid], speeds_kmh: [35], starts: [on_path]}
    - {courses: [straight], speeds_kmh: [35], starts: [offset]}
  test:
    - courses: [figure_eight]
      speeds_kmh: [30]
    - courses:
        - {kind: circle, name: circle_r60, radius: 60, laps: 0.5}
        - {kind: lane_change, name: lane_change_80m, shift: 3.5, transition: 80, lead: 30, tail: 60}
      speeds_kmh: [50]
      starts: [on_path]
  tuning:
    budget: 10
    population: 5
    seed: 0
    replicates: 3
    objective: {accuracy: rms_cte, comfort: rms_steer_rate, comfort_weight: 0.5}
  uncertainty:
    - {name: "Cα x0.9", plant: {cornering_stiffness_scale: 0.9}}
  conditions:
    - {name: "CommonRoad MB", sim: {model: commonroad_mb, commonroad_vehicle: 2}}
    - {name: "EKF, no GNSS", estimator: ekf, seeds: 5}
