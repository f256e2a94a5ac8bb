kind: straight
description: 100 m straight line (paper course 1)
length: 100.0
