# expect: :3: sim.dtt: unknown setting (did you mean 'dt'?)
sim:
  dtt: 0.005
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
