# expect: :3: sim.model: expected one of dynamic, kinematic, commonroad_st, commonroad_std, commonroad_mb, got 'dynamc' (did you mean 'dynamic'?)
sim:
  model: dynamc
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
