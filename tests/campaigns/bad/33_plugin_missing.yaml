# expect: :3: plugins[0]: plugin file not found: not_there.py
plugins:
  - not_there.py
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
