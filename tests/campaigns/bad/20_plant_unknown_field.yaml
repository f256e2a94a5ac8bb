# expect: :3: plant.cornering: unknown parameter
plant:
  cornering: 0.8
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
