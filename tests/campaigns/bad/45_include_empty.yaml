# expect: :2: include: expected a file name or a list of them, got []
include: []
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
