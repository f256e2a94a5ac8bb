# expect: :2: courses[0].kind: unknown course kind
courses: [{kind: [circle]}]
speeds_kmh: [10]
trackers: {stanley: {}}
