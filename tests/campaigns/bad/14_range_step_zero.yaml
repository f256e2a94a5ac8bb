# expect: :5: trackers.stanley.k.range: range [1, 3, 0] is empty
courses: [straight]
speeds_kmh: [10]
trackers:
  stanley: {k: {range: [1, 3, 0]}}
