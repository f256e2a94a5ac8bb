# expect: :5: trackers.stanley.k: expected a value, a list or one of {linspace, logspace, range: [...]}
courses: [straight]
speeds_kmh: [10]
trackers:
  stanley: {k: {linsapce: [1, 3, 3]}}
