# expect: :3: noise.position_std: must be >= 0, got -0.1
noise:
  position_std: -0.1
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
