# expect: :5: sensors: sensors are read only by the EKF (add 'estimator: ekf' (or a sweep [truth, ekf]))
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
sensors: {gnss_hz: 1}
