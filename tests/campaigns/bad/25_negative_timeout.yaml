# expect: :5: job_timeout_s: expected a number of seconds > 0, got -1
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
job_timeout_s: -1
