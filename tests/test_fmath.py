"""fmath.hypot is CPython's math.hypot bit for bit, as Python and compiled."""

from __future__ import annotations

import math
import random

from pathbench.core import fmath
from pathbench.core.jit import kernels


def test_hypot_is_cpythons_bit_for_bit():
    _, compiled = kernels(*((getattr(fmath, k), s) for k, s in fmath.SIGNATURES.items()))
    rng = random.Random(1)
    for _ in range(50_000):
        e = 10.0 ** rng.uniform(-300, 300)
        a = rng.uniform(-10, 10) * e
        b = rng.uniform(-10, 10) * e * rng.choice([1.0, 1e-3, 1e-9, 0.0])
        want = math.hypot(a, b)
        assert fmath.hypot(a, b) == want
        assert compiled(a, b) == want
    for a, b in ((0.0, 0.0), (-0.0, 3.0), (math.inf, math.nan), (1e308, 1e308), (-3.0, 4.0)):
        assert fmath.hypot(a, b) == math.hypot(a, b) == compiled(a, b)
    assert math.isnan(fmath.hypot(math.nan, 1.0)) and math.isnan(compiled(math.nan, 1.0))
