# expect: :3: courses[0].radius: must be > 0, got -3.0
courses:
  - {kind: circle, radius: -3}
speeds_kmh: [10]
trackers: {stanley: {}}
