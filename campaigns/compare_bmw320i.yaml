# The fair comparison on a second car, CommonRoad's vehicle 2 (BMW 320i): the same protocol
# as compare.yaml (every tracker tuned three times on pathbench's bicycle model of the car,
# the held-out test nominal, perturbed, with every replicate's gains and on the EKF), and
# the held-out test once more on CommonRoad's multi-body model of the same car (29 states,
# roll, load transfer, Pacejka tyres: dynamics no tracker's design model has), so the
# report's transfer table says whether a ranking survives a plant no one here wrote.
include: compare.yaml
name: compare_bmw320i
description: >-
  The comparison study on CommonRoad vehicle 2 (BMW 320i): tuned on pathbench's bicycle of
  it, tested on that bicycle (nominal, perturbed, EKF) and on CommonRoad's multi-body model.
vehicle: bmw320i
study:
  uncertainty:
    - {name: "Cα x0.9", plant: {cornering_stiffness_scale: 0.9}}
    - {name: "Cα x1.1", plant: {cornering_stiffness_scale: 1.1}}
    - {name: "mass +10 %", plant: {mass_delta_kg: 109}}
  conditions:
    - {name: "CommonRoad MB", sim: {model: commonroad_mb, commonroad_vehicle: 2}}
    - {name: "EKF, no GNSS", estimator: ekf, seeds: 5}
    - {name: "EKF, 1 Hz GNSS", estimator: ekf, sensors: {gnss_hz: 1}, seeds: 5}
