# expect: :3: speeds_kmh: expected a speed in km/h, got 'fast'
courses: [straight]
speeds_kmh: [fast]
trackers: {stanley: {}}
