"""Floating-point kernels pinned, so a result does not depend on the CPU it ran on.

Two libraries under NumPy and SciPy choose their machine code by the CPU at load time:
OpenBLAS picks a kernel per CPU family (on x86-64: Haswell, SkylakeX, Zen, …, which sum
dot products in different orders and some with fused multiply-adds), and NumPy dispatches
its ufuncs to AVX2/AVX-512 loops where the CPU has them. The same campaign then gave
different last digits on two machines of this workplace (issue 27: the dynamic MPC's RMS
cross-track error on a U-turn at 30 km/h 0.05459 against 0.05462; ``scipy.linalg.expm``
of its 7 × 7 prediction model is a few BLAS products whose rounding the closed loop
carries through its QPs).

:func:`pin` (called by ``pathbench/__init__.py`` before anything imports NumPy) sets, where
the user has not set them, ``OPENBLAS_CORETYPE`` to a kernel every CPU of the architecture
runs (x86-64: ``Nehalem``, SSE4.2, which every CPU that runs NumPy 2.4 has; aarch64:
``ARMV8``) and
``NPY_DISABLE_CPU_FEATURES`` to NumPy's dispatch targets above its baseline. The rest was
already CPU-independent: the numba-compiled model is built without fast-math (no
contraction into FMA; ``tests/test_jit.py``), and the CasADi-generated C is compiled at
``-O2`` without ``-march`` (no FMA on x86-64's baseline). Child processes (pool workers,
a local Dask cluster's workers) inherit the variables. Our matrices are at most tens of
rows, so the generic kernels cost nothing measurable (an A/B of the sensitive jobs of
``tests/test_numerics.py``, native against pinned: the same CPU time within the noise).

A process that imports NumPy before pathbench (a Dask worker started by ``dask worker``
does) must get the variables from its shell: ``env $(pathbench numerics) dask worker …``
(:func:`assignments`).

``PATHBENCH_NATIVE_MATH=1`` keeps each library's own choice (the last digits may then
differ between CPUs; Reproducibility in docs/getting-started.md gives the measured bound).
:func:`describe` says what a process actually runs, for a results folder's manifest.
"""

from __future__ import annotations

import os
import platform
import sys
from typing import Any

#: per architecture (``platform.machine()``): the variables :func:`pin` sets
PINS: dict[str, dict[str, str]] = {
    "x86_64": {
        "OPENBLAS_CORETYPE": "Nehalem",
        # NumPy >= 2.4 names its targets by x86-64 level; older ones by feature
        "NPY_DISABLE_CPU_FEATURES": "X86_V3,X86_V4,AVX512_ICL,AVX512_SPR,"
        "AVX2,FMA3,AVX512F,AVX512CD,AVX512_SKX,AVX512_CLX,AVX512_CNL",
    },
    "aarch64": {"OPENBLAS_CORETYPE": "ARMV8"},
}
PINS["AMD64"] = PINS["x86_64"]
PINS["arm64"] = PINS["aarch64"]

#: set by :func:`pin`: what it did ("pinned", "native" or why it could not)
_STATE: dict[str, str] = {}


def pin() -> str:
    """Set the generic kernels' variables where unset; say what was done.

    Returns
    -------
    str
        ``"pinned"``, ``"native"`` (``PATHBENCH_NATIVE_MATH=1``), ``"set by the user:
        …"`` (a variable the user set to another value wins), ``"numpy imported first"``
        (too late to choose: a library user's ``import numpy`` before ``import
        pathbench``; set the variables in the shell then) or ``"no pins for <machine>"``.
    """
    if _STATE:
        return _STATE["state"]
    pins = PINS.get(platform.machine())
    if os.environ.get("PATHBENCH_NATIVE_MATH", "") not in ("", "0"):
        state = "native"
    elif pins is None:
        state = f"no pins for {platform.machine()}"
    elif "numpy" in sys.modules and not all(os.environ.get(k) == v for k, v in pins.items()):
        state = "numpy imported first"
    else:
        for key, value in pins.items():
            os.environ.setdefault(key, value)
        own = [f"{k}={os.environ[k]}" for k, v in pins.items() if os.environ[k] != v]
        state = f"set by the user: {', '.join(own)}" if own else "pinned"
    _STATE["state"] = state
    return state


def _openblas_cores() -> dict[str, str]:
    """The kernel each loaded OpenBLAS runs, by library file name (Linux; else empty)."""
    import ctypes

    libs = set()
    try:
        with open("/proc/self/maps", encoding="utf-8") as fh:
            libs = {ln.split()[-1] for ln in fh if "openblas" in ln and ln.rstrip().endswith(".so")}
    except OSError:
        return {}
    out = {}
    for lib in sorted(libs):
        try:
            handle = ctypes.CDLL(lib)
        except OSError:
            continue
        for sym in (
            "scipy_openblas_get_corename64_",
            "scipy_openblas_get_corename",
            "openblas_get_corename64_",
            "openblas_get_corename",
        ):
            fn = getattr(handle, sym, None)
            if fn is not None:
                fn.restype = ctypes.c_char_p
                out[os.path.basename(lib)] = fn().decode()
                break
    return out


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def describe() -> dict[str, Any]:
    """What this process's floating point runs on: CPU, kernels, pins, library versions.

    Loads NumPy and SciPy's linear algebra (to see their OpenBLAS). The manifest of a
    results folder carries it, so a folder says what produced it.
    """
    import numpy as np
    import scipy.linalg  # noqa: F401  (loads SciPy's own OpenBLAS)

    try:
        from numpy._core import _multiarray_umath as umath
    except ImportError:  # NumPy < 2
        from numpy.core import _multiarray_umath as umath
    feats = umath.__cpu_features__
    keys = sorted({k for p in PINS.values() for k in p} | {"PATHBENCH_NATIVE_MATH"})
    return {
        "state": pin(),
        "machine": platform.machine(),
        "cpu": _cpu_model(),
        "openblas_core": _openblas_cores(),
        "numpy_dispatch": [k for k in umath.__cpu_dispatch__ if feats.get(k)],
        "numpy": np.__version__,
        "environment": {k: os.environ[k] for k in keys if k in os.environ},
    }


def assignments() -> str:
    """The pins of this machine as shell assignments, for ``env $(pathbench numerics) …``."""
    return " ".join(f"{k}={v}" for k, v in PINS.get(platform.machine(), {}).items())
