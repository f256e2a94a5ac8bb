"""Scalar hot functions compiled to machine code with numba, cached per user.

:func:`kernels` compiles plain Python functions of floats (the vehicle model's right-hand
side and its RK4 step, :mod:`pathbench.model.vehicle.models`) with ``numba.njit``. The compiled
function computes what its Python source computes, bit for bit: numba's default is IEEE
arithmetic in source order (no fast-math, no fused multiply-add contraction) and the same
C maths library, and ``tests/test_jit.py`` checks it on random inputs. It is faster only
because no Python objects are made between the operations (``make bench`` measures the RK4
step of the dynamic bicycle both ways).

Compilation is lazy: importing this module (or the vehicle models) does not import numba.
The first :func:`kernels` call does, and compiles the functions for their declared
signatures, or loads them from the cache; ``make bench`` measures both, and the memory
numba adds to a process. Arguments are converted to the declared types (an ``int`` becomes
a float), so no call compiles again. A process that never simulates (the campaign runner's
parent, the report) never imports numba (a tuning process does, so that the pool of each of
its generations forks workers that have it).

Cache
    Machine code is kept in ``cache_dir()/numba`` (:func:`pathbench.core.codegen.cache_dir`: the
    same per-user folder as the compiled solvers; a user's own ``NUMBA_CACHE_DIR`` wins).
    numba keys an entry on the function's name, its bytecode, its source file's time stamp and
    the signature, not on the functions it calls; :func:`compile_copy` therefore puts a hash of
    the code of everything it binds (transitively: each function it compiles carries its key)
    into the name, so that editing a helper in another file compiles anew. Forked worker processes
    inherit what their parent loaded. Where no cache folder is writable, each process
    compiles for itself.
Turning it off
    ``PATHBENCH_JIT=0`` (or ``off``/``no``/``false``) returns the Python functions
    themselves: the same results, slower. Without numba installed the same happens; if
    numba cannot compile, a warning says so and the same happens.
"""

from __future__ import annotations

import os
import types
import warnings
from collections.abc import Callable
from typing import Any

from pathbench.core.codegen import cache_dir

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
        python = tuple(f for f, _ in fns)
        try:
            got = _compile(fns) if enabled() else python
        except Exception as exc:  # numba is installed but cannot compile here: say so once
            warnings.warn(
                f"pathbench: {', '.join(f.__name__ for f in python)} run as Python, slower "
                f"(numba could not compile them: {type(exc).__name__}: {exc})",
                stacklevel=2,
            )
            got = python
        _BUILT[fns] = got
    return got


def compile_copy(
    fn: Callable[..., Any],
    env: dict[str, Any],
    *,
    signature: str | None = None,
    name: str | None = None,
    **options: Any,
) -> Any:
    """``fn``'s own code compiled by numba, its module-global names of ``env`` (compiled
    helpers) in place of its module's, cached in :func:`cache_dir` (a user's own
    ``NUMBA_CACHE_DIR`` wins; without a writable folder, for this process only).

    With a ``signature`` it is compiled (or loaded from the cache) at once, else on first
    call; ``name`` keys the cache when one code is compiled against several helpers;
    ``options`` go to ``numba.njit`` (e.g. ``error_model``).
    """
    import numba
    from numba.core import config

    copy = types.FunctionType(fn.__code__, {**fn.__globals__, **env}, fn.__name__, fn.__defaults__)
    key = _key(fn, env)
    # numba keys its cache on the qualname, this function's bytecode and its file, not on the
    # functions it calls: the key of everything bound through env goes into the name
    copy.__qualname__ = f"{name or fn.__qualname__}_{key[:16]}"
    copy.__module__ = fn.__module__
    copy.__doc__ = fn.__doc__
    args = (signature,) if signature is not None else ()
    saved = config.CACHE_DIR
    if not saved:  # a user's own NUMBA_CACHE_DIR wins
        config.CACHE_DIR = str(cache_dir() / "numba")
    try:
        out = numba.njit(*args, cache=True, **options)(copy)
    except RuntimeError:  # no writable cache folder: compile for this process only
        out = numba.njit(*args, **options)(copy)
    finally:
        config.CACHE_DIR = saved
    out._pathbench_key = key
    return out


def _code_key(code: types.CodeType) -> bytes:
    """The bytes that make a code object what it is (nested code objects included)."""
    parts = [code.co_code, repr(code.co_names).encode(), repr(code.co_varnames).encode()]
    for c in code.co_consts:
        parts.append(_code_key(c) if isinstance(c, types.CodeType) else repr(c).encode())
    return b"\0".join(parts)


def _key(fn: Callable[..., Any], env: dict[str, Any]) -> str:
    """A hash of ``fn``'s code and of everything ``env`` binds: a function compiled here
    carries its own key (so a change anywhere below it shows), another function its code,
    anything else its name."""
    import hashlib

    h = hashlib.sha256(_code_key(fn.__code__))
    for k in sorted(env):
        v = env[k]
        sub = getattr(v, "_pathbench_key", None)
        if sub is None:
            code = getattr(getattr(v, "py_func", v), "__code__", None)
            sub = (
                _code_key(code).hex() if code is not None else getattr(v, "__name__", repr(type(v)))
            )
        h.update(f"{k}={sub};".encode())
    return h.hexdigest()


def _compile(fns: tuple[Kernel, ...]) -> tuple[Callable[..., Any], ...]:
    done: dict[str, Any] = {}
    out = []
    for fn, signature in fns:
        # a copy of fn that sees the compiled versions of the earlier functions
        compiled = compile_copy(fn, done, signature=signature)
        done[fn.__name__] = compiled
        out.append(compiled)
    return tuple(out)


_CLOCK: list[Any] = []


def clock_ns() -> Callable[[], int]:
    """A compiled function of no argument returning ``CLOCK_MONOTONIC`` in nanoseconds, the
    clock of :func:`time.perf_counter_ns` (a call to the C library's ``clock_gettime``
    emitted by a numba intrinsic, so that it is cached like any kernel); for compiled code
    to time what it calls."""
    if not _CLOCK:
        from llvmlite import ir
        from numba.core import cgutils, types
        from numba.core.extending import intrinsic

        @intrinsic
        def _monotonic(typingctx: Any) -> Any:
            def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
                i64, i32 = ir.IntType(64), ir.IntType(32)
                ts_t = ir.LiteralStructType([i64, i64])
                fnty = ir.FunctionType(i32, [i32, ts_t.as_pointer()])
                fn = cgutils.get_or_insert_function(builder.module, fnty, "clock_gettime")
                ts = cgutils.alloca_once(builder, ts_t)
                builder.call(fn, [ir.Constant(i32, 1), ts])  # CLOCK_MONOTONIC
                sec = builder.load(cgutils.gep_inbounds(builder, ts, 0, 0))
                nsec = builder.load(cgutils.gep_inbounds(builder, ts, 0, 1))
                return builder.add(builder.mul(sec, ir.Constant(i64, 1_000_000_000)), nsec)

            return types.int64(), codegen

        _CLOCK.append(compile_copy(_clock_source, {"_monotonic": _monotonic}, signature="int64()"))
    return _CLOCK[0]


def _clock_source() -> int:
    """:func:`clock_ns`'s code (``_monotonic`` is bound to the intrinsic when compiled)."""
    return _monotonic()  # noqa: F821
