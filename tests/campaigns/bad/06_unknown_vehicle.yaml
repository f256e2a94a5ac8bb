# expect: :2: vehicle.name: unknown vehicle 'e3o' (did you mean 'e2o'?)
vehicle: e3o
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
