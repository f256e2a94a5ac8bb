# expect: :5: trackers.stanley.k: expected a number, got 'fast'
courses: [straight]
speeds_kmh: [10]
trackers:
  stanley: {k: fast}
