# expect: :5: trackers.stanley.k: expected a number, got True
courses: [straight]
speeds_kmh: [10]
trackers:
  stanley: {k: yes}
