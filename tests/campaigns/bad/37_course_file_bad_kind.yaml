# expect: :4: courses[0].kind: unknown course kind 'spiral'
courses:
  - name: spiral
    kind: spiral
speeds_kmh: [10]
trackers: {stanley: {}}
