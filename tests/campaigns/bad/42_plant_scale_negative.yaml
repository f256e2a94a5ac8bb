# expect: :5: plant.cornering_stiffness_scale: expected a factor > 0, got -0.5
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
plant: {cornering_stiffness_scale: [1.0, -0.5]}
