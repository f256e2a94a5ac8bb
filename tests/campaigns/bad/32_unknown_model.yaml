# expect: :3: sim.model: expected one of dynamic, kinematic, got 'dynamc' (did you mean 'dynamic'?)
sim:
  model: dynamc
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
