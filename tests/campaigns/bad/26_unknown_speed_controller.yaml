# expect: :5: speed_controller.pdi: unknown speed controller 'pdi' (did you mean 'pid'?)
courses: [straight]
speeds_kmh: [10]
trackers: {stanley: {}}
speed_controller: pdi
