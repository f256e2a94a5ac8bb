# expect: :5: trackers.stanly: unknown tracker 'stanly' (did you mean 'stanley'?)
courses: [straight]
speeds_kmh: [10]
trackers:
  stanly: {k: 1}
