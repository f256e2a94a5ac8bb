"""Floating-point functions whose compiled form gives CPython's result bit for bit.

numba compiles ``math.hypot`` to the C library's ``hypot``, which differs from CPython's in
the last bit for about 0.3 % of arguments (CPython computes a correctly rounded result with
its own algorithm). :func:`hypot` is that algorithm (``vector_norm`` of CPython's
``Modules/mathmodule.c``, 3.10 and later, for two coordinates) in plain Python: compiled
(:func:`pathbench.core.jit.kernels`) it equals ``math.hypot`` for every argument above the
subnormal range (``tests/test_fmath.py``: random pairs over 600 decades), so a compiled
simulation loop records the same distances as the Python one. The error-free
product is Dekker's (Veltkamp splitting), exact for the scaled arguments, which lie in
[−1, 1]; CPython forms the same exact pair with ``fma`` or the same splitting.

>>> import math
>>> hypot(3.0, 4.0), hypot(1e-300, 1e-300) == math.hypot(1e-300, 1e-300)
(5.0, True)
"""

from __future__ import annotations

import math

_SPLIT = 134217729.0  # 2**27 + 1
_DBL_MIN = 2.2250738585072014e-308


def _two_prod(a: float, b: float) -> tuple[float, float]:
    """``(p, e)`` with ``p = fl(a b)`` and ``p + e = a b`` exactly (Dekker, no overflow)."""
    p = a * b
    t = _SPLIT * a
    a_hi = t - (t - a)
    a_lo = a - a_hi
    t = _SPLIT * b
    b_hi = t - (t - b)
    b_lo = b - b_hi
    e = ((a_hi * b_hi - p) + a_hi * b_lo + a_lo * b_hi) + a_lo * b_lo
    return p, e


def hypot(a: float, b: float) -> float:
    """``√(a² + b²)``, correctly rounded, as CPython's ``math.hypot(a, b)``."""
    x0 = abs(a)
    x1 = abs(b)
    mx = x0 if x0 > x1 else x1
    if math.isinf(x0) or math.isinf(x1):
        return math.inf
    if x0 != x0 or x1 != x1:
        return math.nan
    if mx == 0.0:
        return mx
    _, max_e = math.frexp(mx)
    back = 1.0
    if max_e < -1023:  # subnormal: scale up first (CPython recurses once, the same floats)
        x0 /= _DBL_MIN
        x1 /= _DBL_MIN
        back = _DBL_MIN
        _, max_e = math.frexp(mx / _DBL_MIN)
    scale = math.ldexp(1.0, -max_e)
    csum = 1.0
    frac1 = 0.0
    frac2 = 0.0
    for x in (x0 * scale, x1 * scale):
        hi, lo = _two_prod(x, x)
        s = csum + hi
        frac2 += (csum - s) + hi
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _two_prod(-h, h)
    s = csum + hi
    frac2 += (csum - s) + hi
    csum = s
    frac1 += lo
    x = csum - 1.0 + (frac1 + frac2)
    h += x / (2.0 * h)
    return back * (h / scale)


SIGNATURES = {
    "_two_prod": "UniTuple(float64, 2)(float64, float64)",
    "hypot": "float64(float64, float64)",
}
