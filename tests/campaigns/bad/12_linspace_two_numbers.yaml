# expect: :5: trackers.stanley.k.linspace: linspace takes three numbers [a, b, n], got [1, 3]
courses: [straight]
speeds_kmh: [10]
trackers:
  stanley: {k: {linspace: [1, 3]}}
