# expect: :6: sensors.imu_hz: the period 1/30 s must be a whole multiple of dt = 0.01 s
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
estimator: ekf
sensors: {imu_hz: 30}
