# expect: :4: trackers: expected a mapping of tracker names to parameters
courses: [straight]
speeds_kmh: [10]
trackers: {}
