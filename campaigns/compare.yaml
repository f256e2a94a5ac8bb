# The fair comparison: every registered tracker tuned by the same optimiser, budget and
# objective on the paper's four courses at 10/20/35 km/h, then run with its tuned gains
# on held-out courses and speeds (15-50 km/h, and a 3 km road with the curvature-limited
# speed profile capped at 50 km/h), on the path (tracking) and 0.5 m off it (recovery), on
# the nominal car and on three perturbed ones (the ties); each tracker is tuned three times
# (optimiser seeds 0, 1, 2: the tuned gains are the lowest J, and a held-out winner must win
# with every replicate's gains), and the held-out test runs again with the EKF instead of
# the true state (without GNSS and with 1 Hz GNSS, 5 seeds each). MPC runs twice:
# on the paper's kinematic model and on the dynamic model LQR uses (equal model
# information), so the numbers say what the prediction model is worth.
name: compare
description: >-
  Equal-budget tuning of pure pursuit, Stanley, PID, LQR, MPC (kinematic and dynamic
  prediction model) and rear-wheel feedback on the paper's courses, then a held-out test
  on other courses and speeds, tracking and recovery, nominal and perturbed plants.
vehicle: e2o
sim: {dt: 0.01, control_hz: 50}
trackers:                 # fixed parameters; the tuned gains come from each Params' bounds
  pure_pursuit: {}
  stanley: {}
  pid: {}
  lqr: {}
  mpc: {}                 # the paper's: kinematic prediction model
  mpc_dynamic: {tracker: mpc, model: dynamic}   # LQR's model information
  rear_wheel_feedback: {}
speed_controller: {pid: {kp: 0.5, ki: 0.1}}
job_timeout_s: 120
claims: claims/paper.yaml
study:
  starts:
    on_path: {}                               # scenario: tracking
    offset: {initial_offset: 0.5}             # scenario: recovery
  train:
    - {courses: [straight, lane_change, circle, sinusoid], speeds_kmh: [10, 20, 35],
       starts: [on_path]}
    - {courses: [straight], speeds_kmh: [10, 20, 35], starts: [offset]}
  test:
    # recovery cells are distinct measurements, on curves as well as straights: u_turn and
    # loop open with the same straight (a recovery from 0.5 m is over before they differ),
    # so loop is a tracking cell only; figure_eight's recovery starts on its 15 m arc
    # (tests/test_study.py checks that no two recovery cells share their opening)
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
    - courses: [road_3km]                     # a long drive: 3 km of road, bends to 27 m radius
      speeds_kmh: [50]                        # the cap of the curvature-limited profile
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
    - {name: "mass +10 %", plant: {mass_delta_kg: 90}}
  conditions:               # the held-out test again, each in results/<study>/conditions/
    - {name: "EKF, no GNSS", estimator: ekf, seeds: 5}
    - {name: "EKF, 1 Hz GNSS", estimator: ekf, sensors: {gnss_hz: 1}, seeds: 5}
  margin: 0.05
  rank_by: {tracking: rms_cte, recovery: recovery_distance}
