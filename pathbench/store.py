"""Files: atomic writes and Parquet tables with units in the field metadata."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq


@contextlib.contextmanager
def atomic_path(dest: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``dest``; rename it onto ``dest`` on success.

    A crash while writing never leaves a half-written ``dest``.
    """
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, dest)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def write_text(dest: str | os.PathLike[str], text: str) -> None:
    """Write a text file atomically."""
    with atomic_path(dest) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_json(dest: str | os.PathLike[str], obj: Any) -> None:
    """Write JSON atomically (sorted keys, NaN as null)."""
    write_text(dest, json.dumps(_jsonable(obj), indent=2, sort_keys=True) + "\n")


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if np.isfinite(obj) else None
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    return obj


def table(
    columns: Mapping[str, Any],
    units: Mapping[str, str] | None = None,
    descriptions: Mapping[str, str] | None = None,
    *,
    metadata: Mapping[str, str] | None = None,
    float32: tuple[str, ...] = (),
) -> pa.Table:
    """A pyarrow table whose fields carry ``unit`` and ``description`` metadata.

    Parameters
    ----------
    columns
        ``name -> array-like``.
    units, descriptions
        Per-column unit and meaning (stored as field metadata).
    metadata
        Table-level key/value metadata.
    float32
        Columns to store as float32.
    """
    units = units or {}
    descriptions = descriptions or {}
    arrays = []
    fields = []
    for name, values in columns.items():
        arr = pa.array(np.asarray(values) if not isinstance(values, pa.Array) else values)
        if name in float32 and pa.types.is_floating(arr.type):
            arr = arr.cast(pa.float32())
        meta = {}
        if units.get(name) is not None:
            meta["unit"] = units[name]
        if descriptions.get(name):
            meta["description"] = descriptions[name]
        fields.append(pa.field(name, arr.type, metadata=meta or None))
        arrays.append(arr)
    schema = pa.schema(fields, metadata=dict(metadata or {}) or None)
    return pa.Table.from_arrays(arrays, schema=schema)


def write_parquet(dest: str | os.PathLike[str], tbl: pa.Table) -> None:
    """Write a Parquet file atomically."""
    with atomic_path(dest) as tmp:
        pq.write_table(tbl, tmp)


def write_trace(
    dest: str | os.PathLike[str], trace: Any, meta: Mapping[str, Any] | None = None
) -> None:
    """Write a :class:`~pathbench.trace.Trace` to Parquet with units and descriptions."""
    from pathbench.trace import COLUMNS

    info = {"pathbench": json.dumps(_jsonable({**trace.meta, **(meta or {})}), sort_keys=True)}
    tbl = table(
        trace.columns,
        {k: COLUMNS.get(k, ("", ""))[0] for k in trace.columns},
        {k: COLUMNS.get(k, ("", ""))[1] for k in trace.columns},
        metadata=info,
    )
    write_parquet(dest, tbl)


def field_units(path: str | os.PathLike[str]) -> dict[str, str]:
    """``column -> unit`` read back from a Parquet file's field metadata."""
    schema = pq.read_schema(path)
    out = {}
    for f in schema:
        md = f.metadata or {}
        out[f.name] = md.get(b"unit", b"").decode()
    return out
