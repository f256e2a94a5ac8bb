# expect: :4: invalid YAML
courses: [straight]
speeds_kmh: [10
trackers: {stanley: {}}
