# expect: :3: plant.mass_delta_kg: the mass would be -95 kg
plant:
  mass_delta_kg: [0, -1000]
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
