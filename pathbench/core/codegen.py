"""CasADi Functions compiled to C once per user, and called without per-call conversion.

:func:`compiled` generates C for a CasADi ``Function`` (``casadi.CodeGenerator``),
compiles it with the system C compiler into a shared library in a per-user cache
folder, loads it with ``casadi.external`` and returns it; :class:`BufferedCall` calls a
Function through its buffer interface (``Function.buffer()``), its inputs and outputs
bound once to preallocated NumPy arrays, so a call converts no arguments (measured here:
0.15 µs per call of a small Function, against 16 µs for an ordinary call with a NumPy
argument).

Cache
    ``$PATHBENCH_CACHE``, else ``$XDG_CACHE_HOME/pathbench``, else
    ``~/.cache/pathbench``; one library per generated source, named by a hash of the
    source, the CasADi version, the compiler and its flags (a new CasADi or new code gives
    a new file; nothing is ever overwritten in place). Compilation writes a temporary
    file in the same folder and renames it into place, so two workers compiling the same
    Function at once both end with a complete library.
Compiler
    ``$CC``, else ``cc``, ``gcc`` or ``clang`` on ``PATH``, with ``-O2 -shared -fPIC``.
Turning it off
    ``PATHBENCH_COMPILE=0`` (or ``off``/``no``/``false``) keeps every Function
    interpreted (CasADi's virtual machine): the same results, slower. When no compiler
    is found or compilation fails, the interpreted Function is used and **one** notice
    is printed per run of pathbench: worker processes stay silent (:func:`quiet`), and the
    campaign runner builds the solvers in the parent first, so the parent prints it.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

FLAGS = ("-O2", "-shared", "-fPIC")
_OFF = {"0", "off", "no", "false"}
_LOADED: dict[str, Any] = {}  # library path → loaded external Function
_state = {"noticed": False, "quiet": False, "failed": ""}


def cache_dir() -> Path:
    """The per-user folder of compiled libraries (created on first use)."""
    env = os.environ.get("PATHBENCH_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "pathbench"


def enabled() -> bool:
    """False when ``PATHBENCH_COMPILE`` turns compilation off."""
    return os.environ.get("PATHBENCH_COMPILE", "auto").strip().lower() not in _OFF


def compiler() -> str | None:
    """The C compiler to use: ``$CC`` if set (even when missing: then none), else the first
    of ``cc``, ``gcc``, ``clang`` on ``PATH``."""
    cc = os.environ.get("CC")
    if cc:
        return shutil.which(cc)
    for name in ("cc", "gcc", "clang"):
        found = shutil.which(name)
        if found:
            return found
    return None


def quiet() -> None:
    """Silence the fall-back notice in this process (worker processes call it)."""
    _state["quiet"] = True


def last_failure() -> str:
    """Why the last compilation in this process fell back ('' if none did)."""
    return _state["failed"]


def _notice(why: str) -> None:
    _state["failed"] = why
    if _state["noticed"] or _state["quiet"]:
        return
    _state["noticed"] = True
    print(
        f"pathbench: {why}; solvers run interpreted (same results, slower). "
        "Set PATHBENCH_COMPILE=0 to silence this.",
        file=sys.stderr,
    )


def compiled(fn: Any, patch: Callable[[str], str] | None = None) -> Any:
    """``fn`` compiled to C and loaded (cached per user); ``fn`` itself when compilation
    is off, no compiler is found or compilation fails (with one notice).

    ``patch`` rewrites the generated source before it is hashed and compiled (e.g.
    :func:`lenient_qp`).
    """
    if not enabled():
        return fn
    cc = compiler()
    if cc is None:
        _notice("no C compiler found ($CC, cc, gcc, clang)")
        return fn
    import casadi as ca

    name = fn.name()
    with tempfile.TemporaryDirectory(prefix="pathbench-cg-") as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        cg.add(fn)
        cg.generate(tmp + os.sep)
        src_file = Path(tmp, f"{name}.c")
        source = src_file.read_text()
        if patch is not None:
            try:
                source = patch(source)
            except ValueError as exc:  # generated code this version does not know
                _notice(f"not compiling {name} ({exc})")
                return fn
            src_file.write_text(source)
        key = hashlib.sha256(
            "\0".join((source, ca.__version__, os.path.basename(cc), *FLAGS)).encode()
        ).hexdigest()[:20]
        folder = cache_dir()
        lib = folder / f"{name}-{key}.so"
        if str(lib) in _LOADED:
            return _LOADED[str(lib)]
        if not lib.exists():
            try:
                folder.mkdir(parents=True, exist_ok=True)
                fd, part = tempfile.mkstemp(prefix=f".{name}-", suffix=".so.part", dir=folder)
                os.close(fd)
                cmd = [cc, *FLAGS, str(src_file), "-o", part, "-lm"]
                done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
                if done.returncode != 0:
                    os.unlink(part)
                    first = (done.stderr.strip().splitlines() or ["?"])[0]
                    _notice(f"compiling {name} failed ({first})")
                    return fn
                os.replace(part, lib)  # atomic: a concurrent compile ends the same
            except (OSError, subprocess.SubprocessError) as exc:
                _notice(f"compiling {name} failed ({exc})")
                return fn
    try:
        ext = ca.external(name, str(lib))
    except RuntimeError as exc:
        _notice(f"loading {lib.name} failed ({str(exc).splitlines()[0]})")
        return fn
    _LOADED[str(lib)] = ext
    return ext


_QP_STATUS = re.compile(
    r"if \(d\.status == QP_SUCCESS\) \{;?\s*return 0;\s*\}"
    r" else if \(d\.status == QP_NO_SEARCH_DIR\) \{\s*return 4;\s*\} else \{\s*return -1;\s*\}"
)


def lenient_qp(source: str) -> str:
    """Generated QP solvers return their last iterate instead of failing the whole Function.

    Interpreted, a ``conic`` built with ``error_on_fail: False`` that stops without
    success (e.g. ``qrqp`` cycling between two degenerate active sets until its iteration
    limit, at a point that is already optimal) hands back its iterate; CasADi's generated
    C returns an error code instead, which fails the enclosing Function. This makes the
    compiled code behave as the interpreted one; the caller checks stationarity itself.
    Raises ``ValueError`` if the pattern is not found (a CasADi that generates other code).
    """
    out, n = _QP_STATUS.subn("return 0;", source)
    if n == 0:
        raise ValueError("lenient_qp: no QP status block found in the generated code")
    return out


class BufferedCall:
    """A CasADi Function called through its buffer: dense inputs and outputs bound once.

    ``args[i]`` and ``out[i]`` are 1-D float arrays (column-major for matrices), given
    or allocated here; write the inputs in place, call, and read the outputs in place.
    An output array must not also be an input of the same BufferedCall.
    """

    def __init__(
        self, fn: Any, args: list[np.ndarray] | None = None, out: list[np.ndarray] | None = None
    ) -> None:
        self.fn = fn
        self.args = args or [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self.out = out or [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        for i, a in enumerate(self.args):
            if a.dtype != np.float64 or a.size != fn.nnz_in(i) or not a.flags.c_contiguous:
                raise ValueError(f"{fn.name()}: input {i} needs {fn.nnz_in(i)} contiguous floats")
        for i, a in enumerate(self.out):
            if a.dtype != np.float64 or a.size != fn.nnz_out(i) or not a.flags.c_contiguous:
                raise ValueError(f"{fn.name()}: output {i} needs {fn.nnz_out(i)} contiguous floats")
        for i in range(fn.n_in()):
            if not fn.sparsity_in(i).is_dense():
                raise ValueError(f"{fn.name()}: input {i} is not dense")
        for i in range(fn.n_out()):
            if not fn.sparsity_out(i).is_dense():
                raise ValueError(f"{fn.name()}: output {i} is not dense")
        self._buf, self._eval = fn.buffer()
        #: evaluate without reading the return code (for Functions that cannot fail)
        self.evaluate = self._eval
        for i, a in enumerate(self.args):
            self._buf.set_arg(i, memoryview(a))
        for i, a in enumerate(self.out):
            self._buf.set_res(i, memoryview(a))

    def __call__(self) -> int:
        """Evaluate; the return code (0 on success; on failure the outputs are stale)."""
        self._eval()
        return int(self._buf.ret())
