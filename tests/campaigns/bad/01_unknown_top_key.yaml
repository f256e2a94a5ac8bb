# expect: :4: tracker: unknown key (did you mean 'trackers'?)
courses: [straight]
speeds_kmh: [10]
tracker: {stanley: {}}
