# expect: :5: trackers.stanley.k: empty sweep
courses: [straight]
speeds_kmh: [10]
trackers:
  stanley: {k: []}
