name: robustness
description: >
  The five trackers at their default gains, seeing the true state or an EKF estimate
  (wheel encoder + IMU, no GNSS), on a plant whose tyres are 30 % softer or stiffer
  than the design model and whose steering answers up to 0.1 s later. Which tracker
  degrades least?
vehicle: e2o
sim: {initial_offset: 0.5}
courses: [lane_change, sinusoid]
speeds_kmh: [20, 35]
trackers:
  pure_pursuit: {}
  stanley: {}
  pid: {}
  lqr: {}
  mpc: {}
estimator: [truth, ekf]
plant:
  cornering_stiffness_scale: [0.7, 1.0, 1.3]
  extra_steer_delay: [0.0, 0.05, 0.1]
# three sensor-noise draws for the EKF runs (the deterministic truth runs collapse to one)
seeds: 3
