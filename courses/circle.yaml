kind: circle
description: two counter-clockwise laps of a 20 m radius circle (paper course 3)
radius: 20.0
laps: 2.0
direction: left
