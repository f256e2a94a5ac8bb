# expect: :3: courses[0]: a course mapping needs 'kind'
courses:
  - {radius: 20}
speeds_kmh: [10]
trackers: {stanley: {}}
