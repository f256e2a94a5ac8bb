# expect: :5: trackers.stanley.k[0]: a sweep holds scalars, got [1, 2]
courses: [straight]
speeds_kmh: [10]
trackers:
  stanley: {k: [[1, 2]]}
