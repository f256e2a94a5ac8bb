"""``metrics.parquet``: one row per finished job of a campaign, in campaign order, then
the folder's scored external drives.

It is built from one columnar scan of the records' parts (status, reason, error, steps,
wall time, metrics: Arrow, ~0.6 kB a job) and written in slices of :data:`BATCH` jobs, so
that the jobs' coordinates are never all held as Python objects at once: the report of
10⁵ jobs and the end of a run of 10⁵ jobs stay within a few tens of MB of the columns
themselves.

A job's coordinates are those of the campaign as it is now, not the ones stored with its
record: a record reused from an earlier campaign whose job had the same spec (a plant axis
added at its neutral value leaves the spec, and so the id, unchanged) would otherwise lack
the new axes. A coordinate column's type comes from all the values the axis takes (numbers
→ float64, all booleans → bool, else strings), so it is the same in every slice.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

#: jobs per written slice
BATCH = 5_000

DESCRIPTIONS = {
    "id": "job id (hash of the job spec)",
    "status": "ok | diverged | timeout | failed",
    "reason": "why the run ended",
    "error": "error text of a failed job",
    "steps": "simulation steps integrated",
    "wall_s": "wall time of the job in its worker",
}


def write_metrics_file(
    res: Any,
    jobs: Sequence[Any],
    units: Mapping[str, str],
    axes: Mapping[str, Sequence[Any]] | None = None,
) -> int:
    """Write ``res.metrics_path`` (atomically) from the records of ``jobs``; returns the
    number of rows.

    Parameters
    ----------
    res
        The :class:`~pathbench.results.store.ResultsDir`.
    jobs
        The campaign's jobs, in order (each with ``job_id`` and ``axes``; a lazy
        :class:`~pathbench.campaign.joblist.JobList` builds only those with a record).
    units
        Units of the coordinate columns.
    axes
        The values each axis takes (``Campaign.axes``); read from ``jobs`` if not given.
    """
    from pathbench.campaign.joblist import AxisValues, job_ids
    from pathbench.results.files import atomic_path, table
    from pathbench.results.records import M
    from pathbench.sim.metrics import METRICS

    res.flush()
    names = res.records.metric_names()
    base = ["status", "reason", "error", "steps", "wall_s", "source"]
    tbl = res.records.table(base + [M + n for n in names])
    tbl_ids = tbl.column("id")
    ext_ids = tbl_ids.filter(pc.equal(tbl.column("source"), "external")).to_pylist()
    ext_axes = {j: rec.axes if (rec := res.record(j)) else {} for j in ext_ids}
    if axes is None:
        values = AxisValues()
        for job in jobs:
            values.add(job.axes)
        axes = values.result()
    kinds = _kinds(axes, ext_axes.values())
    metric_cols = list(METRICS.names()) + [n for n in names if n not in METRICS]
    unit_map = {**units, "wall_s": "s", **{n: m.unit for n, m in METRICS.items()}}
    desc = {**DESCRIPTIONS, **{n: m.description for n, m in METRICS.items()}}

    def piece(ids: list[str], at: list[int], coords: list[Mapping[str, Any]]) -> pa.Table:
        rows = tbl.take(pa.array(at, pa.int64()))
        cols: dict[str, Any] = {"id": pa.array(ids, pa.string())}
        for k, kind in kinds.items():
            cols[k] = _typed([a.get(k) for a in coords], kind)
        cols["status"] = rows.column("status")
        cols["reason"] = rows.column("reason").fill_null("")
        cols["error"] = rows.column("error")
        for k in metric_cols:
            c = M + k
            cols[k] = (
                rows.column(c).cast(pa.float64())
                if c in rows.column_names
                else pa.array(np.full(len(ids), np.nan))
            )
        cols["steps"] = rows.column("steps").fill_null(0).cast(pa.int64())
        cols["wall_s"] = rows.column("wall_s").cast(pa.float64())
        return table({k: _one_chunk(v) for k, v in cols.items()}, unit_map, desc)

    n = 0
    with atomic_path(res.metrics_path) as tmp:
        writer = None
        for ids, at, coords in _slices(jobs, job_ids(jobs), tbl_ids, ext_ids, ext_axes):
            t = piece(ids, at, coords)
            if writer is None:
                writer = pq.ParquetWriter(tmp, t.schema)
            writer.write_table(t)
            n += len(ids)
        if writer is None:  # no row: the columns all the same
            pq.write_table(piece([], [], []), tmp)
        else:
            writer.close()
    return n


def _slices(
    jobs: Sequence[Any],
    ids: Sequence[str],
    have: pa.Array,
    ext_ids: list[str],
    ext_axes: Mapping[str, Mapping[str, Any]],
) -> Iterator[tuple[list[str], list[int], list[Mapping[str, Any]]]]:
    """``(ids, rows in the records' table, coordinates)`` of the jobs with a record
    (``have``: the table's ids), :data:`BATCH` jobs at a time, then of the external
    drives."""
    ext = set(ext_ids)
    for start in range(0, len(ids), BATCH):
        part = list(ids[start : start + BATCH])
        rows = pc.index_in(pa.array(part, pa.string()), value_set=have).to_pylist()
        out = [
            (i, jid, r)
            for i, (jid, r) in enumerate(zip(part, rows, strict=True))
            if r is not None and jid not in ext
        ]
        if out:
            yield (
                [jid for _, jid, _ in out],
                [r for _, _, r in out],
                [jobs[start + i].axes for i, _, _ in out],
            )
    if ext_ids:
        rows = pc.index_in(pa.array(ext_ids, pa.string()), value_set=have).to_pylist()
        yield list(ext_ids), rows, [ext_axes[j] for j in ext_ids]


def _kinds(axes: Mapping[str, Sequence[Any]], more: Any) -> dict[str, str]:
    """``column → bool | num | str`` from every value an axis takes."""
    values: dict[str, list[Any]] = {k: list(v) for k, v in axes.items()}
    for a in more:
        for k, v in a.items():
            values.setdefault(k, []).append(v)
    out = {}
    for k, vals in values.items():
        present = [v for v in vals if v is not None]
        if present and all(isinstance(v, bool) for v in present):
            out[k] = "bool"
        elif present and all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in present
        ):
            out[k] = "num"
        else:
            out[k] = "str"
    return out


def _typed(vals: list[Any], kind: str) -> pa.Array:
    if kind == "bool":
        return pa.array(vals, pa.bool_())
    if kind == "num":
        return pa.array([math.nan if v is None else float(v) for v in vals], pa.float64())
    return pa.array([None if v is None else str(v) for v in vals], pa.string())


def _one_chunk(v: Any) -> Any:
    return v.combine_chunks() if isinstance(v, pa.ChunkedArray) else v
