# expect: :3: plugins[0]: cannot read plugin 'not_there.py': No such file or directory
plugins:
  - not_there.py
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
