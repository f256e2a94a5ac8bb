# CI smoke campaign: every registered tracker on two short courses, on the true state and
# on the EKF estimate, with a light side wind; well under 20 s.
name: smoke
description: every tracker on a lane change and a short circle at 20 km/h, truth and EKF
vehicle: e2o
sim: {initial_offset: 0.3}
courses:
  - lane_change
  - {kind: circle, name: circle_short, radius: 20, laps: 0.5}
speeds_kmh: [20]
trackers:
  pure_pursuit: {k: [0.2, 0.5]}
  stanley: {k: [1.5, 3.0]}
  pid: {kp: [0.1]}
  lqr: {q1: [1.0]}
  mpc: {w_cte: [10.0]}
  mpc_dynamic: {tracker: mpc, model: dynamic}
  rear_wheel_feedback: {k_e: [0.1]}
speed_controller: pid
estimator: [truth, ekf]
road: {wind_force_n: 100}
job_timeout_s: 60
