# expect: :1: missing required key 'courses'
speeds_kmh: [10]
trackers: {stanley: {}}
