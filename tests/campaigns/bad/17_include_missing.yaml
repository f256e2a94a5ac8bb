# expect: :2: include: included file not found: nowhere.yaml
include: nowhere.yaml
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
