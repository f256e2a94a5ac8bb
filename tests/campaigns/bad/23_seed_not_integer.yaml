# expect: :5: seeds: seeds are integers, got 'a'
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
seeds: [1, a]
