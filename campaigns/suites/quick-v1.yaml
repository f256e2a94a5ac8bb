# The quick suite, version 1: the standard suite's protocol on fewer cells and a smaller
# budget (make run's comparison study, campaigns/compare_quick), for a first look at a
# tracker in a few minutes; a card on it is a preview of one on `standard`. Frozen like
# every suite (tests/test_suites.py pins its digest; a change is `quick-v2.yaml`).
name: quick-v1
description: >-
  pathbench's quick suite, version 1: CommonRoad vehicle 2, every tracker tuned three times
  with a budget of 10 on 5 training runs, 4 held-out runs, every axis of a verdict.
vehicle: bmw320i
sim: {dt: 0.01, control_hz: 50}
trackers:
  pure_pursuit: {}
  stanley: {}
  pid: {}
  lqr: {}
  mpc: {}
  mpc_dynamic: {tracker: mpc, model: dynamic}
  rear_wheel_feedback: {}
speed_controller: {pid: {kp: 0.5, ki: 0.1}}
job_timeout_s: 120
study:
  starts:
    on_path: {}
    offset: {initial_offset: 0.5}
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
  margin: 0.05
  rank_by: {tracking: rms_cte, recovery: recovery_distance}
