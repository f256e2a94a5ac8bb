# expect: :5: sensors: sensors are read only by the EKF (add the estimator ekf)
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
sensors: {gnss_hz: 1}
