# expect: :5: road.bank: unknown disturbance (did you mean 'bank_deg'?)
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
road: {bank: 2}
