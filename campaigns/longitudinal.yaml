# The paper's longitudinal study: PID vs adaptive PID (modified MIT rule) on a standing-start
# step to 20 km/h, before and after adding three passengers (180 kg). The plant changes; the
# controllers keep the nominal e2o's design values and the same initial gains.
name: longitudinal
description: PID vs adaptive PID, step 0 -> 20 km/h, nominal e2o and +180 kg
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
claims: claims/paper.yaml
