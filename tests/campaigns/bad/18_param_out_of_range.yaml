# expect: :5: trackers.pure_pursuit.d: must be > 0, got 0.0
courses: [straight]
speeds_kmh: [10]
trackers:
  pure_pursuit: {d: 0}
