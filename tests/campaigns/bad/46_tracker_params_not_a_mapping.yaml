# expect: :5: trackers.pure_pursuit: expected a mapping, got False
courses: [straight]
speeds_kmh: [10]
trackers:
  pure_pursuit: false
