# expect: :3: sim.control_hz: the period 1/30 s must be a whole multiple of dt = 0.01 s
sim:
  control_hz: 30
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
