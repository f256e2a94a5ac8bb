# expect: :4: speeds_kmh: speeds must be > 0 km/h, got -5
courses: [straight]
speeds_kmh: [10,
  -5]
trackers: {stanley: {}}
