# The paper's simulation study: four courses at 10, 20 and 35 km/h, each of the five
# trackers at three values of its main gain, each started on the path and 0.5 m off it
# (4 x 3 x 5 x 3 x 2 = 360 jobs).
name: paper
description: >-
  Simulation study of "Design and Implementation of Path Trackers for Ackermann Drive
  based Vehicles": pure pursuit, Stanley, PID, LQR and MPC on the straight, lane-change,
  circle and sinusoid courses at 10, 20 and 35 km/h, three gains each.
vehicle: e2o
sim:
  dt: 0.01
  control_hz: 50
  # every run twice: on the path (scenario tracking) and 0.5 m left of it (recovery)
  initial_offset: [0.0, 0.5]  # m
courses: [straight, lane_change, circle, sinusoid]
speeds_kmh: [10, 20, 35]
trackers:
  pure_pursuit: {k: [0.2, 0.5, 1.0], d: 2.0}
  stanley: {k: [0.5, 1.5, 3.0]}
  pid: {kp: [0.05, 0.1, 0.2], ki: 0.03, kd: 0.1}
  lqr: {q1: [0.3, 1.0, 3.0], r: 10.0}
  mpc: {w_cte: [1.0, 10.0, 100.0], horizon: 20}
speed_controller: {pid: {kp: 0.5, ki: 0.1}}
job_timeout_s: 120
claims: claims/paper.yaml
