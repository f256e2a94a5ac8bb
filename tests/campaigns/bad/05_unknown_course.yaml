# expect: :4: courses[1]: unknown course 'circel' (did you mean 'circle'?)
courses:
  - straight
  - circel
speeds_kmh: [10]
trackers: {stanley: {}}
