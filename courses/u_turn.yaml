kind: u_turn
description: 30 m straight, 180 degree turn of 12 m radius, 30 m straight back (paper's future work)
radius: 12.0
lead: 30.0
