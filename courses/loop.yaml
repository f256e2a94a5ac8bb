kind: stadium
description: closed 235 m loop, 70.4 m straights and 15 m radius turns (the paper's loop-closure drive)
straight: 70.4
radius: 15.0
laps: 1
