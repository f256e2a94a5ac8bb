# The paper's longitudinal study: PID vs adaptive PID (modified MIT rule) on a standing-start
# step to 20 km/h, before and after adding three passengers (180 kg). The plant changes; the
# controllers keep the nominal e2o's design values and the same initial gains. Beside them:
# the paper's own rule (no gain bound, no leak), and a fixed PID at the bounded adaptive
# controller's gain bounds (3 x the initial gains): the bound, not the adaptation, may be
# what makes the bounded controller fast.
name: longitudinal
description: PID vs adaptive PID (bounded, and the paper's unbounded rule) and a PID at the adaptive bounds, step 0 -> 20 km/h, nominal e2o and +180 kg
vehicle: e2o
plant: {mass_delta_kg: [0, 180]}
sim: {duration_s: 40.0}
courses: [long_straight]
speeds_kmh: [20]
speed_profile: {step: {v0_kmh: 0, t_step: 1.0}}
trackers: {stanley: {}}
speed_controller:
  pid: {kp: 0.5, ki: 0.1, kd: 0.0}
  adaptive_pid: {kp: 0.5, ki: 0.1, kd: 0.0, gamma_p: 0.1, gamma_i: 0.1, gamma_d: 0.0}
  adaptive_pid_paper: {speed_controller: adaptive_pid, kp: 0.5, ki: 0.1, kd: 0.0, gamma_p: 0.1,
                       gamma_i: 0.1, gamma_d: 0.0, gain_max: null, leak: 0.0}
  pid_at_bound: {speed_controller: pid, kp: 1.5, ki: 0.3, kd: 0.0}
claims: claims/paper.yaml
