kind: lane_change
description: single 3.5 m lane change over 40 m, curvature-continuous (paper course 2)
shift: 3.5
transition: 40.0
lead: 30.0
tail: 50.0
