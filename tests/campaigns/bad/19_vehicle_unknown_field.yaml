# expect: :4: vehicle.mas: unknown parameter (did you mean 'mass'?)
vehicle:
  name: e2o
  mas: 950
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
