# expect: :5: seeds: a seed count must be >= 1, got 0
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
seeds: 0
