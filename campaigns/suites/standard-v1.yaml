# The standard suite, version 1: the protocol `pathbench evaluate` scores a tracker by.
# A suite is a study whose every setting is frozen under its name: `standard-v1` is this
# file, and tests/test_suites.py pins its digest, so a change to any line (courses, speeds,
# starts, conditions, budget, objective, the tie rule's margin) must be a new version
# (`standard-v2.yaml`). Two score cards are comparable exactly when they name the same suite
# version, pathbench version and code digest.
#
# The protocol is the comparison study on CommonRoad's vehicle 2 (campaigns/compare_bmw320i):
# every tracker tuned three times (optimiser seeds 0, 1, 2) with 15 evaluations of the
# paper's four courses at 10, 20 and 35 km/h and a recovery from 0.5 m; tested on held-out
# courses and speeds (15-50 km/h, a 3 km road), on the path and 0.5 m off it, on the nominal
# car and three perturbed ones, with every replicate's gains, on CommonRoad's multi-body
# model (a plant no one here wrote) and with the EKF instead of the true state.
name: standard-v1
description: >-
  pathbench's standard suite, version 1: the fair comparison on CommonRoad vehicle 2 (BMW
  320i), tuned on pathbench's bicycle of it and tested on it (nominal, perturbed, EKF) and
  on CommonRoad's multi-body model.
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
    - {courses: [straight, lane_change, circle, sinusoid], speeds_kmh: [10, 20, 35],
       starts: [on_path]}
    - {courses: [straight], speeds_kmh: [10, 20, 35], starts: [offset]}
  test:
    - courses: [figure_eight, u_turn]
      speeds_kmh: [15, 30]
    - courses: [loop]
      speeds_kmh: [15, 30]
      starts: [on_path]
    - courses:
        - {kind: circle, name: circle_r60, radius: 60, laps: 0.5}
        - {kind: lane_change, name: lane_change_80m, shift: 3.5, transition: 80, lead: 30, tail: 60}
        - {kind: sinusoid, name: sinusoid_100m, amplitude: 2.0, wavelength: 100, periods: 2}
      speeds_kmh: [50]
    - courses: [road_3km]
      speeds_kmh: [50]
      starts: [on_path]
      speed_profile: {curvature: {a_lat_max: 3.0, a_accel_max: 1.5, a_brake_max: 3.0}}
  tuning:
    budget: 15
    population: 5
    seed: 0
    replicates: 3
    objective: {accuracy: rms_cte, comfort: rms_steer_rate, comfort_weight: 0.5}
  uncertainty:
    - {name: "Cα x0.9", plant: {cornering_stiffness_scale: 0.9}}
    - {name: "Cα x1.1", plant: {cornering_stiffness_scale: 1.1}}
    - {name: "mass +10 %", plant: {mass_delta_kg: 109}}
  conditions:
    - {name: "CommonRoad MB", sim: {model: commonroad_mb, commonroad_vehicle: 2}}
    - {name: "EKF, no GNSS", estimator: ekf, seeds: 5}
    - {name: "EKF, 1 Hz GNSS", estimator: ekf, sensors: {gnss_hz: 1}, seeds: 5}
  margin: 0.05
  rank_by: {tracking: rms_cte, recovery: recovery_distance}
