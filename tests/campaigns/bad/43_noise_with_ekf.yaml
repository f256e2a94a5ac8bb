# expect: :6: noise: white observation noise and the EKF exclude each other
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
estimator: [truth, ekf]
noise: {position_std: 0.1}
