"""The records of a results folder: append-only Parquet part files.

``<root>/records/part-<seq>-<hash>-<n>.parquet`` holds a batch of n finished jobs (``hash``:
of the part's bytes), written atomically by the one process that writes the folder (the
runner's parent, or ``score``), every :data:`FLUSH_N` records or :data:`FLUSH_S` seconds
and at the end of a run. A record lost in a kill is only a job that runs again on resume. A
rerun of a job appends a new record: the latest part wins. Columns:

``id, code, pathbench, status, reason, error, steps, wall_s, has_trace, finished, source``
    as in a record (``source`` is ``external`` for a scored drive, else empty);
``axes, spec``
    JSON text (the job's coordinates and its full spec);
``m:<name>``
    one float64 column per metric.

Readers scan only the columns they need (resume reads ``id, code, status, error``;
``metrics.parquet`` is built from the metric columns), and one record is found through
an index of the parts' ``id`` columns, so nothing ever parses every record. Folders of the
earlier layout (one ``jobs/<id>.json`` per job) are read as they are; the first run into
one moves its records into a part first (:meth:`RecordStore.adopt_legacy`), so a folder
never mixes the two.

A damaged part (cut short, or any byte changed: its bytes no longer match the hash in its
name, :func:`part_damage`) is set aside by the folder's writer into ``records/damaged/`` with
a one-line warning naming it and how many records it held (the count is in its name); its
jobs then have no record and run again. A reader only skips it
(:meth:`RecordStore._damaged`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
import warnings
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from pathbench.campaign.job import RunResult
from pathbench.core import jsonio
from pathbench.core.errors import PathbenchWarning
from pathbench.results.files import DamagedFile, parquet_call, release_arrow_memory

#: where the writer sets a damaged part aside (``records/damaged/``)
DAMAGED_DIR = "damaged"
#: a part is written after this many records …
FLUSH_N = 500
#: … or when the oldest unwritten record is this old [s]
FLUSH_S = 2.0
FIXED = ("id", "code", "pathbench", "status", "reason", "error", "steps", "wall_s",
         "has_trace", "finished", "source", "axes", "spec")  # fmt: skip
M = "m:"


@dataclass(frozen=True)
class Record(RunResult):
    """One finished job as a results folder keeps it: its run's result
    (:class:`~pathbench.campaign.job.RunResult`: id, status, reason, error, metrics, steps,
    wall time) with the job's spec and coordinates, and what made it. A row of a part file
    (:func:`to_table`, :func:`from_row`).

    Attributes
    ----------
    spec, axes : dict
        The job's spec and its coordinates in the campaign.
    has_trace : bool
        Whether ``traces/<id>.parquet`` holds its trace.
    finished : str or None
        When the record was taken (ISO 8601, UTC).
    code, pathbench : str or None
        The code digest and the pathbench version that made it.
    """

    spec: dict[str, Any] = field(default_factory=dict)
    axes: dict[str, Any] = field(default_factory=dict)
    has_trace: bool = False
    finished: str | None = None
    code: str | None = None
    pathbench: str | None = None

    @property
    def source(self) -> str:
        """``external`` for a scored drive (``pathbench score``), else empty."""
        return str(self.spec.get("source") or "")

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Record:
        """A record from its dict form (a ``jobs/<id>.json`` file of the earlier layout);
        unknown keys are ignored, missing ones take their defaults."""
        known = {f.name for f in dataclasses.fields(cls)}
        vals = {k: v for k, v in d.items() if k in known}
        vals["wall_s"] = _num(vals.get("wall_s"))
        vals["reason"] = vals.get("reason") or ""
        vals["steps"] = int(vals.get("steps") or 0)
        for k in ("spec", "axes", "metrics"):
            vals[k] = vals.get(k) or {}
        return cls(**vals)

    def to_dict(self) -> dict[str, Any]:
        """The record as plain data (its fields; the dicts shared, not copied)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def _text(v: Any) -> str | None:
    return None if v is None else str(v)


def _num(v: Any) -> float:
    try:
        return math.nan if v is None else float(v)
    except (TypeError, ValueError):
        return math.nan


def _json(obj: Any) -> str:
    return jsonio.dumps(obj or {})


def to_table(recs: list[Record]) -> pa.Table:
    """A part's table from records."""
    names: list[str] = []
    for r in recs:
        for k in r.metrics:
            if k not in names:
                names.append(k)
    cols: dict[str, pa.Array] = {
        "id": pa.array([r.id for r in recs], pa.string()),
        "code": pa.array([_text(r.code) for r in recs], pa.string()),
        "pathbench": pa.array([_text(r.pathbench) for r in recs], pa.string()),
        "status": pa.array([r.status for r in recs], pa.string()),
        "reason": pa.array([r.reason for r in recs], pa.string()),
        "error": pa.array([_text(r.error) for r in recs], pa.string()),
        "steps": pa.array([r.steps for r in recs], pa.int64()),
        "wall_s": pa.array([r.wall_s for r in recs], pa.float64()),
        "has_trace": pa.array([r.has_trace for r in recs], pa.bool_()),
        "finished": pa.array([_text(r.finished) for r in recs], pa.string()),
        "source": pa.array([r.source for r in recs], pa.string()),
        "axes": pa.array([_json(r.axes) for r in recs], pa.string()),
        "spec": pa.array([_json(r.spec) for r in recs], pa.string()),
    }
    for k in names:
        cols[M + k] = pa.array([_num(r.metrics.get(k)) for r in recs], pa.float64())
    return pa.table(cols)


def from_row(row: Mapping[str, Any]) -> Record:
    """The record of one table row."""
    metrics = {
        k[len(M) :]: (math.nan if v is None else v)
        for k, v in row.items()
        if k.startswith(M) and v is not None
    }
    return Record(
        id=row["id"],
        status=row["status"],
        spec=json.loads(row.get("spec") or "{}"),
        axes=json.loads(row.get("axes") or "{}"),
        metrics=metrics,
        reason=row.get("reason") or "",
        error=row.get("error"),
        steps=int(row.get("steps") or 0),
        wall_s=_num(row.get("wall_s")),
        has_trace=bool(row.get("has_trace")),
        finished=row.get("finished"),
        code=row.get("code"),
        pathbench=row.get("pathbench"),
    )


#: parts this process has read whole and found intact: (path, size, mtime) — a part is
#: never changed once written, so each is verified once per process
_VERIFIED: set[tuple[str, int, int]] = set()


def part_damage(p: Path) -> str | None:
    """Why a part is damaged, or None: its bytes against the hash in its name (any byte
    changed is found); a part named before the hash, read whole with its pages' checksums."""
    from pathbench.results.files import content_hash, parquet_damage

    bits = p.stem.split("-")
    if len(bits) == 4 and len(bits[2]) == 12:
        if content_hash(p) == bits[2]:
            return None
        # what a reader would meet (a part cut short has no footer), else the hash
        return parquet_damage(p, full=False) or "its bytes do not match its name's hash"
    return parquet_damage(p)


def _key(p: Path) -> tuple[str, int, int]:
    st = p.stat()
    return str(p.resolve()), st.st_size, st.st_mtime_ns


class RecordStore:
    """The part files of one folder, with the records not yet written (see module doc)."""

    def __init__(self, root: str | Path) -> None:
        self.dir = Path(root) / "records"
        # the write interval; the environment may shorten it (tests that kill a run)
        self.flush_s = float(os.environ.get("PATHBENCH_RECORDS_FLUSH_S", FLUSH_S))
        self._buf: dict[str, Record] = {}
        self._oldest = 0.0
        self._index: dict[str, tuple[str, int]] = {}
        self._indexed: set[str] = set()
        self._cache: dict[str, pa.Table] = {}
        #: parts whose footer was read; parts a reader skipped as damaged
        self._checked: set[str] = set()
        self._skipped: set[str] = set()
        #: the one process that writes the folder (it holds its lock) sets damaged parts
        #: aside; a reader (a report) only skips them
        self.writer = False

    # -- writing
    def add(self, rec: Record) -> None:
        """Take a finished record; it is written with the next part."""
        if not self._buf:
            self._oldest = time.monotonic()
        self._buf[rec.id] = rec
        if len(self._buf) >= FLUSH_N or time.monotonic() - self._oldest >= self.flush_s:
            self.flush()

    def add_many(self, recs: Iterable[Record]) -> int:
        """Take records and write them at once; returns how many."""
        n = 0
        for rec in recs:
            self._buf[rec.id] = rec
            n += 1
        self.flush()
        return n

    def flush(self) -> None:
        """Write the records taken so far as one part (atomically)."""
        if not self._buf:
            return
        from pathbench.results.files import write_parquet_hashed

        # the next number from the names alone (no part is read: a run of 10⁵ jobs never
        # builds the id index, which only lookups need)
        seq = max((int(p.stem.split("-")[1]) for p in self.part_paths()), default=0) + 1
        # the hash of its bytes: a byte changed anywhere is found (part_damage); the
        # count: a damaged part still tells how many records it held
        n = len(self._buf)
        dest = write_parquet_hashed(
            self.dir,
            lambda h: f"part-{seq:06d}-{h}-{n}.parquet",
            to_table(list(self._buf.values())),
            write_page_checksum=True,
        )
        self._checked.add(dest.name)
        _VERIFIED.add(_key(dest))
        self._buf.clear()

    def verify(self) -> None:
        """Check every part not yet checked by this process (:func:`part_damage`); a
        damaged one is set aside (:meth:`_damaged`). The writer calls it before it reads
        what is done: damage found later would drop records it had counted."""
        for p in self._parts():
            key = _key(p)
            if key in _VERIFIED:
                continue
            why = part_damage(p)
            if why is None:
                _VERIFIED.add(key)
            else:
                self._damaged(p, DamagedFile(why))

    # -- reading
    def part_paths(self) -> list[Path]:
        """Every part file in the folder, damaged or not, in order."""
        return sorted(self.dir.glob("part-*.parquet")) if self.dir.is_dir() else []

    @staticmethod
    def rows_in_name(path: Path) -> int | None:
        """The records a part holds, from its name (None for parts named before the count)."""
        bits = path.stem.split("-")
        return int(bits[3]) if len(bits) == 4 and bits[3].isdigit() else None

    def skip(self, names: set[str]) -> None:
        """Read no part of these names (a reader told they are damaged)."""
        self._skipped |= names

    def _parts(self) -> list[Path]:
        """The intact parts: each new one's footer is read once; a damaged one is set aside."""
        out = []
        for p in self.part_paths():
            if p.name in self._skipped:
                continue
            if p.name not in self._checked and _key(p) not in _VERIFIED:
                try:
                    parquet_call(pq.read_metadata, p)
                except DamagedFile as exc:
                    self._damaged(p, exc)
                    continue
                self._checked.add(p.name)
            out.append(p)
        return out

    def _read(self, p: Path, columns: list[str] | None = None) -> pa.Table | None:
        """A part's columns, or None if it turns out damaged (then it is set aside)."""
        try:
            return parquet_call(pq.read_table, p, columns=columns)
        except DamagedFile as exc:
            self._damaged(p, exc)
            return None

    def _schema(self, p: Path) -> list[str] | None:
        """A part's column names, or None if it turns out damaged (then it is set aside)."""
        try:
            return parquet_call(pq.read_schema, p).names
        except DamagedFile as exc:
            self._damaged(p, exc)
            return None

    def _damaged(self, p: Path, why: Exception) -> None:
        """Set a damaged part aside (the writer moves it to ``records/damaged/``, a reader
        only skips it), with a one-line warning saying ``why``."""
        self._checked.discard(p.name)
        self._indexed.discard(p.name)
        self._cache.pop(p.name, None)
        self._index = {j: w for j, w in self._index.items() if w[0] != p.name}
        n = self.rows_in_name(p)
        held = f"its {n} records" if n is not None else "the records it held"
        if self.writer:
            aside = self.dir / DAMAGED_DIR / p.name
            aside.parent.mkdir(exist_ok=True)
            os.replace(p, aside)
            what = f"set aside as {aside}; {held} are missing and those jobs run again"
        else:
            self._skipped.add(p.name)
            what = f"skipped; {held} are missing until the next run runs those jobs again"
        warnings.warn(f"{p} is damaged ({why}): {what}", PathbenchWarning, stacklevel=4)

    def _refresh(self) -> None:
        """Index the parts written since the last look (a later part's record wins)."""
        for p in self._parts():
            if p.name in self._indexed:
                continue
            tbl = self._read(p, ["id"])
            if tbl is None:
                continue
            for i, jid in enumerate(tbl.column("id").to_pylist()):
                self._index[jid] = (p.name, i)
            self._indexed.add(p.name)

    def ids(self) -> set[str]:
        """Every id with a record (written or not yet)."""
        self._refresh()
        return set(self._index) | set(self._buf)

    def get(self, job_id: str) -> Record | None:
        """One record, or None."""
        if job_id in self._buf:
            return self._buf[job_id]
        self._refresh()
        where = self._index.get(job_id)
        if where is None:
            return None
        name, row = where
        tbl = self._cache.get(name)
        if tbl is None:
            tbl = self._read(self.dir / name)
            if tbl is None:
                return None
            self._cache = {name: tbl}  # one part at a time: memory stays flat
        return from_row(tbl.slice(row, 1).to_pylist()[0])

    def specs(self, job_ids: Iterable[str]) -> Iterator[tuple[str, dict[str, Any]]]:
        """``(id, spec)`` of the latest record of each of ``job_ids`` that has one, read a
        part at a time (its ``id`` column, then only the wanted rows of its ``spec``), so
        memory stays flat however many: no index of every id is built."""
        wanted = dict.fromkeys(job_ids)
        for jid in [j for j in wanted if j in self._buf]:
            wanted.pop(jid)
            yield jid, self._buf[jid].spec
        if not wanted:
            return
        read = [(p, self._read(p, ["id"])) for p in self._parts()]
        parts = [p for p, t in read if t is not None]
        id_cols = [t.column("id") for _, t in read if t is not None]
        if not parts:
            return
        every = pa.chunked_array(id_cols, pa.string())
        if pc.count_distinct(every).as_py() < len(every):  # some id ran twice: latest wins
            yield from self._specs_indexed(list(wanted))
            return
        # one look-up over every part (the set's hash table is built once), a mask a part
        found = pc.is_in(every, value_set=pa.array(list(wanted), pa.string()))
        start = 0
        for p, ids in zip(parts, id_cols, strict=True):
            mask = found.slice(start, len(ids))
            start += len(ids)
            if not pc.any(mask).as_py():
                continue
            tbl = self._read(p, ["spec"])
            if tbl is None:
                continue
            col = tbl.column("spec").filter(mask)
            for jid, text in zip(ids.filter(mask).to_pylist(), col.to_pylist(), strict=True):
                yield jid, json.loads(text or "{}")
            release_arrow_memory()

    def _specs_indexed(self, job_ids: list[str]) -> Iterator[tuple[str, dict[str, Any]]]:
        """:meth:`specs` through the id index (a folder where some job ran twice)."""
        self._refresh()
        by_part: dict[str, list[tuple[int, str]]] = {}
        for jid in job_ids:
            if jid in self._index:
                name, row = self._index[jid]
                by_part.setdefault(name, []).append((row, jid))
        for name, rows in by_part.items():
            tbl = self._read(self.dir / name, ["spec"])
            if tbl is None:
                continue
            col = tbl.column("spec")
            for row, jid in rows:
                yield jid, json.loads(col[row].as_py() or "{}")

    def metric_names(self) -> list[str]:
        """The metric names of every written part, in order of appearance."""
        out: list[str] = []
        for p in self._parts():
            for n in self._schema(p) or []:
                if n.startswith(M) and n[len(M) :] not in out:
                    out.append(n[len(M) :])
        return out

    def table(self, columns: list[str] | None = None) -> pa.Table:
        """The latest record of every id, as one table of ``columns`` (all by default;
        absent metric columns are null). Written parts only: call :meth:`flush` first."""
        tables = []
        for p in self._parts():
            if (have := self._schema(p)) is None:
                continue
            want = (
                have
                if columns is None
                else ["id"] + [c for c in columns if c in have and c != "id"]
            )
            if (t := self._read(p, want)) is not None:
                tables.append(t)
        if not tables:  # no part, or none intact
            return to_table([]).select(["id"] + [c for c in columns or [] if c in FIXED[1:]])
        tbl = pa.concat_tables(tables, promote_options="default")
        if pc.count_distinct(tbl.column("id")).as_py() == tbl.num_rows:
            return tbl  # no id ran twice: no Python list of 10⁵ ids
        last: dict[str, int] = {}
        for i, jid in enumerate(tbl.column("id").to_pylist()):
            last[jid] = i
        return tbl.take(sorted(last.values()))

    def adopt_legacy(self, jobs_dir: Path) -> int:
        """Move a folder's ``jobs/<id>.json`` records (the earlier layout) into a part, then
        remove the JSON files; returns how many."""
        files = sorted(jobs_dir.glob("*.json")) if jobs_dir.is_dir() else []
        recs = []
        for f in files:
            try:
                recs.append(Record.from_dict(json.loads(f.read_text(encoding="utf-8"))))
            except (OSError, ValueError, KeyError, TypeError):
                continue
        n = self.add_many(recs)
        for f in files:
            f.unlink(missing_ok=True)
        return n
