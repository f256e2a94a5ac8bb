"""Scalar hot functions compiled to machine code with numba, cached per user.

:func:`kernels` compiles plain Python functions of floats (the vehicle model's right-hand
side and its RK4 step, :mod:`pathbench.vehicle.models`) with ``numba.njit``. The compiled
function computes what its Python source computes, bit for bit: numba's default is IEEE
arithmetic in source order (no fast-math, no fused multiply-add contraction) and the same
C maths library, and ``tests/test_jit.py`` checks it on random inputs. It is faster only
because no Python objects are made between the operations: one RK4 step of the dynamic
bicycle takes about 1 µs instead of 6 µs.

Compilation is lazy: importing this module (or the vehicle models) does not import numba;
the first :func:`kernels` call does (about 0.3 s and 100 MB of memory), and compiles the
functions for their declared signatures (about 1.5 s, or 0.1 s from the cache). Arguments
are converted to the declared types (an ``int`` becomes a float), so no call compiles
again. A process that never simulates (the campaign runner's parent, the report) never
imports numba.

Cache
    Machine code is kept in ``cache_dir()/numba`` (:func:`pathbench.codegen.cache_dir`: the
    same per-user folder as the compiled solvers), keyed by numba from the source file's
    time stamp and the argument types, so a process loads it in milliseconds instead of
    compiling for about a second. Forked worker processes inherit what their parent
    compiled.
Turning it off
    ``PATHBENCH_JIT=0`` (or ``off``/``no``/``false``) returns the Python functions
    themselves: the same results, about five times slower in the vehicle model. Without
    numba installed the same happens.
"""

from __future__ import annotations

import os
import types
from collections.abc import Callable
from typing import Any

from pathbench.codegen import cache_dir

_OFF = {"0", "off", "no", "false"}
Kernel = tuple[Callable[..., Any], str]
_BUILT: dict[tuple[Kernel, ...], tuple[Callable[..., Any], ...]] = {}


def enabled() -> bool:
    """False when ``PATHBENCH_JIT`` turns the compilation off or numba is not installed."""
    if os.environ.get("PATHBENCH_JIT", "auto").strip().lower() in _OFF:
        return False
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def kernels(*fns: Kernel) -> tuple[Callable[..., Any], ...]:
    """The functions compiled, once per process.

    A function may call the ones before it by their module-global names: in the compiled
    code those names are the compiled functions. When the JIT is off (:func:`enabled`),
    the Python functions themselves.

    Parameters
    ----------
    fns
        ``(function, signature)`` pairs: module-level functions of floats, ints, bools,
        tuples and NumPy arrays only (what numba's ``nopython`` mode accepts), and numba
        signature strings such as ``"float64(float64[::1], float64)"``.
    """
    got = _BUILT.get(fns)
    if got is None:
        got = _BUILT[fns] = _compile(fns) if enabled() else tuple(f for f, _ in fns)
    return got


def _compile(fns: tuple[Kernel, ...]) -> tuple[Callable[..., Any], ...]:
    import numba
    from numba.core import config

    done: dict[str, Any] = {}
    out = []
    saved = config.CACHE_DIR
    if not saved:  # a user's own NUMBA_CACHE_DIR wins
        config.CACHE_DIR = str(cache_dir() / "numba")
    try:
        for fn, signature in fns:
            # a copy of fn that sees the compiled versions of the earlier functions
            env = {**fn.__globals__, **done}
            copy = types.FunctionType(fn.__code__, env, fn.__name__, fn.__defaults__)
            copy.__qualname__ = fn.__qualname__
            copy.__module__ = fn.__module__
            copy.__doc__ = fn.__doc__
            # compiled (or loaded from the cache, whose folder is fixed here) at once
            compiled = numba.njit(signature, cache=True)(copy)
            done[fn.__name__] = compiled
            out.append(compiled)
    finally:
        config.CACHE_DIR = saved
    return tuple(out)
