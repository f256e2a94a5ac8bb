kind: figure_eight
description: figure-eight of two 15 m radius loops (paper's future work)
radius: 15.0
