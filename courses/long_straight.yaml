kind: straight
description: 2 km straight for longitudinal (speed-control) experiments
length: 2000.0
