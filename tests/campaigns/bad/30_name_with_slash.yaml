# expect: :2: name: expected a plain name (no '/')
name: a/b
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
