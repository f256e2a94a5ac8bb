kind: sinusoid
description: three periods of a 2.5 m, 50 m sine; curvature of both signs up to 0.039 1/m (paper course 4)
amplitude: 2.5
wavelength: 50.0
periods: 3.0
