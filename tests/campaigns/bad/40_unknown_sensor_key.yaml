# expect: :6: sensors.gyro_bais: unknown parameter
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
estimator: ekf
sensors: {gyro_bais: 0.001}
