# expect: :6: trackers.stanley.kk: unknown parameter (did you mean 'k'?)
courses: [straight]
speeds_kmh: [10]
trackers:
  stanley:
    kk: 1.0
