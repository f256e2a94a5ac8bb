"""The sweep grammar, one for campaigns and for ``pathbench tune``.

In a campaign any scalar parameter may be swept: a list, or ``{linspace: [lo, hi, n]}``,
``{logspace: [lo, hi, n]}`` (lo and hi are the values, not exponents), or
``{range: [start, stop, step]}`` (stop included if hit to 1e-9). On the command line
``tune --sweep GAIN=SPEC`` is sugar for the same forms: ``lo:hi:n`` is
``{linspace: [lo, hi, n]}``, ``lo:hi:n:log`` is ``{logspace: …}``, ``a,b,c`` a list.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from pathbench.core.errors import ConfigError
from pathbench.core.registry import suggest
from pathbench.core.yamlio import error

SWEEP_FORMS = ("linspace", "logspace", "range")


def sweep_values(value: Any, key: str, node: Any = None, name: Any = None) -> list[Any]:
    """The values of one (possibly swept) entry ``value`` found at ``node[name]``.

    A scalar gives one value; a list or a ``{linspace|logspace|range: [...]}``
    mapping gives several.

    Raises
    ------
    ConfigError
        Empty sweeps, malformed sweep forms, nested lists.
    """

    def bad(message: str, sub: str = "", hint: str | None = None) -> ConfigError:
        return error(message, node, name, key=key + sub, hint=hint)

    if isinstance(value, list):
        if not value:
            raise bad("empty sweep: give at least one value")
        for i, v in enumerate(value):
            if isinstance(v, list | dict):
                raise error(f"a sweep holds scalars, got {v!r}", value, i, key=f"{key}[{i}]")
        return list(value)
    if not isinstance(value, dict):
        return [value]
    if len(value) != 1 or next(iter(value)) not in SWEEP_FORMS:
        raise bad(
            f"expected a value, a list or one of {{{', '.join(SWEEP_FORMS)}: [...]}}, "
            f"got {dict(value)!r}",
            hint=suggest(str(next(iter(value), "")), list(SWEEP_FORMS)) if value else None,
        )
    form, args = next(iter(value.items()))
    if (
        not isinstance(args, list)
        or len(args) != 3
        or any(isinstance(a, bool) or not isinstance(a, int | float) for a in args)
    ):
        raise bad(f"{form} takes three numbers [a, b, n], got {args!r}", f".{form}")
    a, b, n = args
    if form == "range":
        return _range(a, b, n, bad)
    if not (float(n).is_integer() and n >= 1):
        raise bad(f"{form}: n must be a positive integer, got {n!r}", f".{form}")
    if form == "logspace" and not (a > 0 and b > 0):
        raise bad("logspace bounds must be > 0", f".{form}")
    vals = np.geomspace(a, b, int(n)) if form == "logspace" else np.linspace(a, b, int(n))
    return [tidy(float(v)) for v in vals]


def _range(a: float, b: float, n: float, bad: Any) -> list[Any]:
    if n == 0 or (b - a) / n < 0:
        raise bad(f"range [{a}, {b}, {n}] is empty (step 0 or pointing away)", ".range")
    count = int(math.floor((b - a) / n + 1e-9)) + 1
    if count > 100_000:
        raise bad(f"range gives {count} values", ".range")
    ints = all(isinstance(x, int) for x in (a, b, n))
    return [a + i * n if ints else tidy(a + i * n) for i in range(count)]


def tidy(v: float) -> float:
    """Round away float noise from generated sweep values (12 significant digits)."""
    return float(f"{v:.12g}")


def axes_of(
    node: Any, prefix: str, parent: Any = None, name: Any = None
) -> list[tuple[str, list[Any]]]:
    """``[(key, values), ...]`` of a mapping whose entries may be sweeps (``parent`` and
    ``name``: where ``node`` is, to locate the error if it is no mapping)."""
    if node is None:
        return []
    if not isinstance(node, dict):
        at = (parent, name) if parent is not None else (node, None)
        raise error(f"expected a mapping, got {node!r}", *at, key=prefix)
    return [(k, sweep_values(v, f"{prefix}.{k}", node, k)) for k, v in node.items()]


def combos(axes: list[tuple[str, list[Any]]]) -> Iterable[dict[str, Any]]:
    """Every combination of the axes' values, the first axis outermost."""
    keys = [k for k, _ in axes]
    for values in itertools.product(*[v for _, v in axes]):
        yield dict(zip(keys, values, strict=True))


def parse_sweep(text: str) -> tuple[str, list[float]]:
    """``"k=0.5:8:16"`` (linspace), ``"k=0.1,1,5"`` (list), ``"k=0.1:10:5:log"`` (log-spaced):
    the command line's spelling of the campaign's sweep forms.

    Raises
    ------
    ConfigError
        Malformed text (naming the ``--sweep`` option).
    """
    name, sep, spec = text.partition("=")
    name = name.strip()
    if not sep or not name or not spec.strip():
        raise ConfigError(
            f"expected GAIN=SPEC, got {text!r}",
            key="--sweep",
            hint="e.g. k=0.5:8:16, k=0.1,1,5 or k=0.1:10:5:log",
        )
    try:
        if ":" in spec:
            parts = spec.split(":")
            form = "logspace" if parts[-1] == "log" else "linspace"
            nums = parts[:-1] if form == "logspace" else parts
            if len(nums) != 3:
                raise ValueError
            lo, hi, n = float(nums[0]), float(nums[1]), int(nums[2])
            value: Any = {form: [lo, hi, n]}
        else:
            value = [float(v) for v in spec.split(",") if v.strip()]
    except ValueError:
        raise ConfigError(
            f"cannot read sweep {spec!r}",
            key=f"--sweep {name}",
            hint="lo:hi:n, lo:hi:n:log or a,b,c",
        ) from None
    try:
        return name, [float(v) for v in sweep_values(value, f"--sweep {name}")]
    except ConfigError as exc:
        raise ConfigError(exc.message, key=f"--sweep {name}", hint=exc.hint) from None
