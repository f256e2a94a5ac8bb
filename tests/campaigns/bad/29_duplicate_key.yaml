# expect: :4: duplicate key 'speeds_kmh'
courses: [straight]
speeds_kmh: [10]
speeds_kmh: [20]
trackers: {stanley: {}}
