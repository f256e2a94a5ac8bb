# expect: :5: estimator: unknown estimator 'ekff' (known: truth, ekf) (did you mean 'ekf'?)
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
estimator: ekff
