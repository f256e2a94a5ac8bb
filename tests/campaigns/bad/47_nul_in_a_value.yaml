# expect: :3: a NUL character (\0) in a text value
courses: [straight]
name: "a\0b"
speeds_kmh: [10]
trackers: {stanley: {}}
