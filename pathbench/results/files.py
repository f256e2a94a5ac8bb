"""Files: atomic writes, strict JSON, and Parquet tables with units in the field metadata
(what every layer above writes through)."""

from __future__ import annotations

import contextlib
import errno
import itertools
import os
import uuid
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pathbench.core import jsonio

#: a per-process tag of temporary names (with the pid and a counter: unique across
#: processes and machines writing one shared folder)
_TMP_TAG = uuid.uuid4().hex[:8]
_tmp_count = itertools.count()


@contextlib.contextmanager
def _temporary(parent: Path, stem: str, names: str) -> Iterator[Path]:
    """A temporary path ``parent/.<stem>.….tmp``, removed if the block fails; an ``OSError``
    that names no file (pyarrow's write errors) is given ``names``."""
    if not parent.is_dir():
        parent.mkdir(parents=True, exist_ok=True)
    tmp = parent / f".{stem}.{os.getpid()}-{_TMP_TAG}-{next(_tmp_count)}.tmp"
    try:
        yield tmp
    except BaseException as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(exc, OSError) and exc.filename is None:
            exc.filename = names
        raise


@contextlib.contextmanager
def atomic_path(dest: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``dest``; rename it onto ``dest`` on success.

    A crash while writing never leaves a half-written ``dest`` (only a ``.<name>.….tmp``
    file, which :meth:`ResultsDir.clean_temporaries` removes). The temporary file is not
    created here: the writer creates it, with the mode a plain ``open()`` gives.
    """
    dest = Path(dest)
    with _temporary(dest.parent, dest.name, str(dest)) as tmp:
        yield tmp
        os.replace(tmp, dest)


def release_arrow_memory() -> None:
    """Give the system allocator's free pages back to the operating system (after a large
    read inside :func:`system_arrow_memory`)."""
    pa.system_memory_pool().release_unused()


@contextlib.contextmanager
def system_arrow_memory() -> Iterator[None]:
    """Inside, Arrow allocates from the system allocator, and what is freed goes back to
    the operating system on leaving (``release_unused``).

    pyarrow's default allocator (mimalloc) keeps the pages of freed decode buffers: reading
    the 100,000 records of a large run, or its ``metrics.parquet`` for the report, left the
    resident memory ~50 MB higher than the system allocator did. Buffers made inside keep
    their allocator when freed outside. (:func:`release_arrow_memory`
    gives the pages back in the middle of a long read.)
    """
    prev = pa.default_memory_pool()
    pool = pa.system_memory_pool()
    pa.set_memory_pool(pool)
    try:
        yield
    finally:
        pa.set_memory_pool(prev)
        release_arrow_memory()


def torn(path: str) -> bool:
    """Whether a Parquet file lacks its end marker (``PAR1``): cut short."""
    try:
        with open(path, "rb") as f:
            f.seek(-4, os.SEEK_END)
            return f.read(4) != b"PAR1"
    except OSError as exc:
        if exc.errno == errno.EINVAL:  # shorter than the marker
            return True
        raise


def content_hash(path: str | os.PathLike[str]) -> str:
    """The first 12 hex digits of the SHA-256 of a file's bytes."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()[:12]


def write_parquet_hashed(
    folder: str | os.PathLike[str], name: Any, tbl: pa.Table, **options: Any
) -> Path:
    """Write a Parquet file atomically under the name ``name(hash)``, ``hash`` its bytes'
    :func:`content_hash`: any byte changed later, the footer's too (which Parquet's page
    checksums do not cover), no longer matches its name. Returns the path."""
    folder = Path(folder)
    with _temporary(folder, "hashed", str(folder)) as tmp:
        pq.write_table(tbl, tmp, **options)
        dest = folder / name(content_hash(tmp))
        os.replace(tmp, dest)
    return dest


def write_text(dest: str | os.PathLike[str], text: str) -> None:
    """Write a text file atomically."""
    with atomic_path(dest) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_json(dest: str | os.PathLike[str], obj: Any) -> None:
    """Write strict JSON atomically (sorted keys, NaN as null: :mod:`pathbench.core.jsonio`)."""
    write_text(dest, jsonio.dumps(obj, indent=2) + "\n")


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


def write_parquet(dest: str | os.PathLike[str], tbl: pa.Table, **options: Any) -> None:
    """Write a Parquet file atomically (``options`` go to ``pyarrow.parquet.write_table``)."""
    with atomic_path(dest) as tmp:
        pq.write_table(tbl, tmp, **options)


#: how a job's trace is written: it is always read whole, so no column statistics, and
#: no dictionary (sampled floats rarely repeat): 40 % less time, 13 % less disk than the
#: defaults (0.40 against 0.70 ms, 23 against 26.5 kB for a 515-sample trace)
TRACE_OPTIONS: dict[str, Any] = {
    "use_dictionary": False,
    "write_statistics": False,
    "write_page_checksum": True,  # a byte changed inside is found (parquet_damage)
}


def write_job_trace(dest: str | os.PathLike[str], columns: Mapping[str, Any], job_id: str) -> None:
    """Write a job's trace columns (the outcome's ``trace``) atomically to ``dest``, with
    the units and descriptions of :data:`pathbench.sim.trace.COLUMNS` (a worker calls it)."""
    from pathbench.sim.trace import COLUMNS

    units = {k: COLUMNS.get(k, ("", ""))[0] for k in columns}
    descriptions = {k: COLUMNS.get(k, ("", ""))[1] for k in columns}
    tbl = table(columns, units, descriptions, metadata={"job_id": job_id})
    write_parquet(dest, tbl, **TRACE_OPTIONS)


def write_trace(
    dest: str | os.PathLike[str], trace: Any, meta: Mapping[str, Any] | None = None
) -> None:
    """Write a :class:`~pathbench.sim.trace.Trace` to Parquet with units and descriptions."""
    from pathbench.sim.trace import COLUMNS, EXTRA_COLUMNS

    info = {"pathbench": jsonio.dumps({**trace.meta, **(meta or {})})}
    known = {**COLUMNS, **EXTRA_COLUMNS}
    tbl = table(
        trace.columns,
        {k: known.get(k, ("", ""))[0] for k in trace.columns},
        {k: known.get(k, ("", ""))[1] for k in trace.columns},
        metadata=info,
    )
    write_parquet(dest, tbl, **TRACE_OPTIONS)


def field_units(path: str | os.PathLike[str]) -> dict[str, str]:
    """``column -> unit`` read back from a Parquet file's field metadata."""
    schema = pq.read_schema(path)
    out = {}
    for f in schema:
        md = f.metadata or {}
        out[f.name] = md.get(b"unit", b"").decode()
    return out


def parquet_problem(exc: BaseException) -> str:
    """What a damaged Parquet file's read error says, short (pyarrow's first sentence,
    without the file name it repeats)."""
    import re

    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    text = re.sub(r"^Could not open Parquet input source '[^']*': ", "", text)
    return text.split(". ")[0].rstrip(".")


class DamagedFile(ValueError):
    """A Parquet file that cannot be read: its message says why (:func:`parquet_problem`)."""


def parquet_call(fn: Any, *args: Any, **kwargs: Any) -> Any:
    """``fn(*args, **kwargs)``, a pyarrow read: whatever a damaged file makes it raise
    (pyarrow's errors, or a ``UnicodeDecodeError`` from a column name no longer UTF-8) is a
    :class:`DamagedFile`; a fault of the machine stays itself."""
    from pathbench.core.errors import is_machine_fault

    try:
        return fn(*args, **kwargs)
    except Exception as exc:
        if is_machine_fault(exc):
            raise
        raise DamagedFile(parquet_problem(exc)) from exc


def _read_whole(path: str | os.PathLike[str]) -> None:
    pf = pq.ParquetFile(path, page_checksum_verification=True)
    for i in range(pf.num_row_groups):
        pf.read_row_group(i)
    release_arrow_memory()


def parquet_damage(path: str | os.PathLike[str], *, full: bool = True) -> str | None:
    """Why a Parquet file cannot be read, or None if it reads. ``full``: every row group is
    read with its pages' checksums verified (what pathbench writes carries them: a byte
    changed inside is found, not read as a wrong number), a row group at a time (memory
    stays flat); else only the footer. A fault of the machine is raised, not returned."""
    try:
        parquet_call(_read_whole if full else pq.read_metadata, path)
    except DamagedFile as exc:
        return str(exc)
    return None
