"""The one JSON encoder: strict JSON that any reader accepts (DuckDB, Spark, ``jq``).

Python's ``json`` writes a float NaN or infinity as the bare tokens ``NaN`` and
``Infinity``, which are not JSON: strict readers reject the whole document. Everything
pathbench writes as JSON — a job's canonical spec (whose hash is its id), the records'
``spec`` and ``axes`` columns, manifests, ``study.json``, trace metadata — goes through
:func:`dumps`, which writes them as ``null``. A ``null`` where a number belongs means
*not defined for this run*: a metric with no value (a recovery metric of a run that starts
on the path, a rise time the speed never reached) or an infinite ratio (a lost run's
degradation). NumPy scalars and arrays are written as plain numbers and lists.

A document without NaN or infinity is written exactly as ``json.dumps`` writes it, so job
ids of ordinary specs do not change.

Examples
--------
>>> dumps({"b": float("nan"), "a": [1.5, float("inf")]})
'{"a": [1.5, null], "b": null}'
>>> dumps({"b": 1, "a": 2}, compact=True)
'{"a":2,"b":1}'
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any


def _plain(obj: Any) -> Any:
    """A NumPy scalar or array as a plain value (what ``json`` cannot write itself)."""
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise TypeError(f"not JSON-able: {type(obj).__name__}")


def finite(obj: Any) -> Any:
    """*obj* with every NaN or infinite float replaced by ``None`` (mappings' keys as str)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, Mapping):
        return {str(k): finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite(v) for v in obj]
    if hasattr(obj, "tolist"):  # NumPy scalars and arrays
        return finite(obj.tolist())
    return obj


def dumps(obj: Any, *, compact: bool = False, indent: int | None = None) -> str:
    """Strict JSON of *obj*: sorted keys, NaN and ±inf as ``null``.

    Parameters
    ----------
    obj
        Mappings, sequences, numbers (NumPy's too), strings, booleans, None.
    compact
        No whitespace (the canonical form a job id hashes).
    indent
        Indentation for files a person reads (manifests).
    """
    seps = (",", ":") if compact else None
    try:  # the common case: nothing to replace, one pass in C
        return json.dumps(
            obj, sort_keys=True, separators=seps, indent=indent, allow_nan=False, default=_plain
        )
    except ValueError:  # a NaN or infinity somewhere
        return json.dumps(
            finite(obj), sort_keys=True, separators=seps, indent=indent, allow_nan=False
        )
