"""The results folder of a campaign (:class:`ResultsDir`) and the code digest each record
carries."""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa

from pathbench.campaign.job import Outcome
from pathbench.results.files import (
    atomic_path,
    field_units,
    system_arrow_memory,
    torn,
    write_job_trace,
    write_json,
)
from pathbench.results.records import Record

#: source that cannot change a job's result: the report, figures, command line, starter
#: files, the judging of made results (tie rule, claims, robustness, study reference, the
#: score card), the evaluation's orchestration (what it runs is in the jobs' specs) and the
#: stepping API (simulate does not use it)
PRESENTATION = (
    "report/", "plots/", "cli/", "__main__.py", "campaign/starter.py", "studies/verdicts.py",
    "studies/claims.py", "studies/robust.py", "studies/reference.py", "studies/scorecard.py",
    "studies/evaluate.py", "studies/suites.py", "sim/controller.py",
)  # fmt: skip


def _affects_results(rel: str) -> bool:
    return not rel.startswith(PRESENTATION)


@functools.cache
def code_digest(root: Path | None = None) -> str:
    """A short hash of the pathbench source that makes results (every ``.py`` file but the
    :data:`PRESENTATION` ones). Each record carries it, so that a rerun does not reuse a
    result that other code made (a job's id names what was run, not the code that ran it),
    while editing a report section or a figure reruns nothing."""
    root = root or Path(__file__).resolve().parents[1]  # the package: pathbench/results/..
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        rel = p.relative_to(root).as_posix()
        if _affects_results(rel):
            h.update(rel.encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:12]


def run_digest(plugins: Sequence[tuple[str, str | None]] = ()) -> str:
    """The digest of the code that makes a campaign's results: :func:`code_digest`, and with
    plugin files, their sources too (an edited plugin reruns its jobs; a plugin given as a
    module name is not read, so only pathbench's code counts for it)."""
    sources = [src for _, src in plugins if src is not None]
    if not sources:
        return code_digest()
    h = hashlib.sha256(code_digest().encode())
    for src in sources:
        h.update(hashlib.sha256(src.encode()).digest())
    return h.hexdigest()[:12]


# --------------------------------------------------------------------------- results folder
class ResultsDir:
    """The results layout of one campaign::

        <root>/campaign.yaml              the resolved campaign as run
        <root>/manifest.json              versions, campaign hash, counts, times
        <root>/records/part-<seq>-<random>-<n>.parquet
                                          the finished jobs, n per part
                                          (:mod:`pathbench.results.records`)
        <root>/traces/<id>.parquet        a job's trace at the control rate (as the
                                          trace policy keeps them)
        <root>/metrics.parquet            one row per job, built from the records

    Every file is written atomically; a job's trace is written before its record, so a
    record on disk means the job is complete. One process writes a folder at a time
    (:meth:`writing`); damaged files are set aside, and their jobs run again. Folders of
    the earlier layout (``jobs/<id>.json``) are read as they are and moved to parts by the
    next run.
    """

    def __init__(self, root: str | os.PathLike[str]) -> None:
        from pathbench.results.records import RecordStore

        self.root = Path(root)
        self.jobs_dir = self.root / "jobs"  # the earlier layout, read only
        self.traces_dir = self.root / "traces"
        self.records = RecordStore(self.root)
        #: the code digest this folder's new records carry (:func:`run_digest`: the runner
        #: sets a campaign's, with its plugins)
        self.code = code_digest()

    # -- paths
    def job_path(self, job_id: str) -> Path:
        """A record's file in the earlier layout (one JSON per job)."""
        return self.jobs_dir / f"{job_id}.json"

    def trace_path(self, job_id: str) -> Path:
        return self.traces_dir / f"{job_id}.parquet"

    @property
    def manifest_path(self) -> Path:
        return self.root / "manifest.json"

    @property
    def metrics_path(self) -> Path:
        return self.root / "metrics.parquet"

    # -- state
    def manifest(self) -> dict[str, Any] | None:
        """The manifest, or None if there is none yet."""
        try:
            data = json.loads(self.manifest_path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        # a damaged one (not an object, or one that names no campaign) is no manifest
        return data if isinstance(data, dict) and data.get("campaign_hash") else None

    def record(self, job_id: str) -> Record | None:
        """A finished job's record, or None (missing or unreadable)."""
        rec = self.records.get(job_id)
        if rec is not None:
            return rec
        try:
            return Record.from_dict(json.loads(self.job_path(job_id).read_text(encoding="utf-8")))
        except (OSError, ValueError, KeyError, TypeError):
            return None

    def specs(self, job_ids: list[str]) -> Iterator[tuple[str, dict[str, Any]]]:
        """``(id, spec)`` of each of ``job_ids`` with a record, a part at a time (records of
        the earlier layout one by one)."""
        ids = list(job_ids)
        if not self.jobs_dir.is_dir():
            yield from self.records.specs(ids)
            return
        seen = set()
        for jid, spec in self.records.specs(ids):
            seen.add(jid)
            yield jid, spec
        for jid in ids:
            if jid not in seen and (rec := self.record(jid)) is not None:
                yield jid, rec.spec

    def finished_ids(self) -> set[str]:
        """Ids of every job with a record."""
        legacy = {p.stem for p in self.jobs_dir.glob("*.json")} if self.jobs_dir.is_dir() else set()
        return self.records.ids() | legacy

    def states(self) -> dict[str, dict[str, Any]]:
        """``id → {status, error, code, source, has_trace}`` of every record, from a scan of those
        columns (what resume and the counts need, without reading whole records)."""
        self.flush()
        cols = ["status", "error", "code", "source", "has_trace"]
        tbl = self.records.table(cols)
        out = {
            jid: dict(zip(cols, vals, strict=True))
            for jid, *vals in zip(*(tbl.column(c).to_pylist() for c in ["id", *cols]), strict=True)
        }
        if self.jobs_dir.is_dir():  # a folder of the earlier layout, not yet moved
            for p in self.jobs_dir.glob("*.json"):
                rec = self.record(p.stem)
                if rec is not None and p.stem not in out:
                    out[p.stem] = {
                        "status": rec.status,
                        "error": rec.error,
                        "code": rec.code,
                        "source": rec.source,
                        "has_trace": rec.has_trace,
                    }
        return out

    def clean_temporaries(self) -> int:
        """Remove half-written temporary files left by a killed run."""
        n = 0
        for d in (self.root, self.jobs_dir, self.traces_dir, self.records.dir):
            if d.is_dir():
                for p in d.glob(".*.tmp"):
                    p.unlink(missing_ok=True)
                    n += 1
        return n

    # -- writing
    @contextlib.contextmanager
    def writing(
        self, *, wait: bool = False, on_wait: Callable[[dict[str, Any]], None] | None = None
    ) -> Iterator[ResultsDir]:
        """Hold the folder as its one writer inside: it is checked writable first (one
        line, exit 2, before any job: :func:`~pathbench.results.health.check_writable`),
        then locked (:func:`~pathbench.results.lock.folder_lock`: another live writer is
        refused, or waited for), and damaged parts found inside are set aside."""
        from pathbench.results.health import check_writable
        from pathbench.results.lock import folder_lock

        check_writable(self.root, ("records", "traces"))
        with folder_lock(self.root, wait=wait, on_wait=on_wait):
            was, self.records.writer = self.records.writer, True
            try:
                yield self
            finally:
                self.records.writer = was

    def prepare(self) -> int:
        """Make the folders; move records of the earlier layout into a part (returns how
        many were moved), so that a folder never mixes the two."""
        self.traces_dir.mkdir(parents=True, exist_ok=True)
        self.records.dir.mkdir(parents=True, exist_ok=True)
        if self.records.writer:
            self.records.verify()  # damaged parts set aside before anything is counted
        moved = self.records.adopt_legacy(self.jobs_dir)
        if self.jobs_dir.is_dir() and not any(self.jobs_dir.iterdir()):
            self.jobs_dir.rmdir()
        return moved

    def traces_gone(self, states: Mapping[str, Mapping[str, Any]]) -> set[str]:
        """Jobs of ``states`` (:meth:`states`) whose record says a trace was kept, with no
        trace file (deleted, or set aside as damaged)."""
        with_trace = [j for j, st in states.items() if st.get("has_trace")]
        if not with_trace or not self.traces_dir.is_dir():
            return set(with_trace)
        on_disk = {p.name for p in os.scandir(self.traces_dir)}
        return {j for j in with_trace if f"{j}.parquet" not in on_disk}

    def set_aside_damaged_traces(self) -> int:
        """Move traces cut short (no Parquet end marker: a copy cut off, a bad disk) to
        ``traces/damaged/``, with a one-line warning; their jobs then run again (the
        runner reruns a job whose kept trace is gone). Returns how many."""
        import warnings

        from pathbench.core.errors import PathbenchWarning
        from pathbench.results.records import DAMAGED_DIR

        if not self.traces_dir.is_dir():
            return 0
        bad = [
            p for p in os.scandir(self.traces_dir) if p.name.endswith(".parquet") and torn(p.path)
        ]
        for p in bad:
            aside = self.traces_dir / DAMAGED_DIR / p.name
            aside.parent.mkdir(exist_ok=True)
            os.replace(p.path, aside)
            warnings.warn(
                f"{p.path} is damaged (cut short): set aside as {aside}; its job runs again",
                PathbenchWarning,
                stacklevel=2,
            )
        return len(bad)

    def flush(self) -> None:
        """Write the records taken so far (the runner calls it at the end of a run)."""
        self.records.flush()

    def write_outcome(self, job: Any, outcome: Outcome) -> Record:
        """Write a job's trace (if any), then take its record; returns the record."""
        from pathbench import __version__

        jid = job.job_id
        if outcome.trace is not None:
            write_job_trace(self.trace_path(jid), outcome.trace, jid)
        elif not outcome.trace_written:  # none kept: no older or orphaned trace stays
            self.trace_path(jid).unlink(missing_ok=True)
        rec = Record(
            id=jid,
            status=outcome.status,
            spec=job.spec,
            axes=job.axes,
            metrics=outcome.metrics,
            reason=outcome.reason,
            error=outcome.error,
            steps=outcome.steps,
            wall_s=outcome.wall_s,
            has_trace=outcome.has_trace,
            finished=now_iso(),
            code=self.code,
            pathbench=__version__,
        )
        self.records.add(rec)
        return rec

    def adopt(self, src: ResultsDir, job_ids: list[str]) -> int:
        """Copy the finished records (and traces, where kept) of ``job_ids`` from ``src``
        that this folder lacks, trace first; returns how many were copied."""
        import shutil

        if src.root.resolve() == self.root.resolve():
            return 0
        have, mine = src.finished_ids(), self.finished_ids()
        recs = []
        for jid in job_ids:
            if jid in have and jid not in mine:
                rec = src.record(jid)
                if rec is None:
                    continue
                self.prepare()
                if src.trace_path(jid).exists():
                    with atomic_path(self.trace_path(jid)) as tmp:
                        shutil.copyfile(src.trace_path(jid), tmp)
                recs.append(rec)
        return self.records.add_many(recs) if recs else 0

    def external_records(self) -> list[Record]:
        """Records of scored external drives (``source: external``), oldest first."""
        ids = [jid for jid, st in self.states().items() if st.get("source") == "external"]
        out = [r for r in (self.record(j) for j in ids) if r is not None]
        return sorted(out, key=lambda r: (r.finished or "", r.id))

    def write_metrics(
        self,
        jobs: Sequence[Any],
        units: Mapping[str, str],
        axes: Mapping[str, Sequence[Any]] | None = None,
    ) -> int:
        """Build ``metrics.parquet`` from the records of ``jobs`` (in their order), followed
        by every scored external drive in the folder, in slices
        (:func:`~pathbench.results.metrics_file.write_metrics_file`); returns the number of rows."""
        from pathbench.results.metrics_file import write_metrics_file

        with system_arrow_memory():  # it reads every record's metric columns
            return write_metrics_file(self, jobs, units, axes)

    def status_counts(self, job_ids: Iterable[str]) -> Counter[str]:
        """How many of ``job_ids`` have a record of each status (a scan of two columns)."""
        if self.jobs_dir.is_dir():  # a folder of the earlier layout, not yet moved
            states = self.states()
            return Counter(states[j]["status"] for j in job_ids if j in states)
        self.flush()
        import pyarrow.compute as pc

        tbl = self.records.table(["status"])
        wanted = pa.array(list(dict.fromkeys(job_ids)), pa.string())
        status = tbl.column("status").filter(pc.is_in(tbl.column("id"), value_set=wanted))
        return Counter({d["values"]: d["counts"] for d in pc.value_counts(status).to_pylist()})

    def write_manifest(self, info: Mapping[str, Any]) -> None:
        import platform

        from pathbench import __version__
        from pathbench.core import numerics
        from pathbench.results.provenance import git_commit, package_versions

        data = {
            "pathbench": __version__,
            "git_commit": git_commit(),
            "python": platform.python_version(),
            "platform": platform.platform(),
            "packages": package_versions(),
            "numerics": numerics.describe(),
            **info,
        }
        write_json(self.manifest_path, data)


def now_iso() -> str:
    """The time now, UTC, to the second (ISO 8601): every time stamp a folder carries."""
    import datetime

    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def add_external(res: ResultsDir, job: Any, scored: Any) -> int:
    """Write a scored drive (:class:`~pathbench.studies.score.ScoreResult`) into a results folder
    as a job with ``source: external`` and rebuild ``metrics.parquet`` (the folder's jobs
    in their order, then the external drives). Returns the number of rows."""
    with res.writing():
        return _add_external(res, job, scored)


def _add_external(res: ResultsDir, job: Any, scored: Any) -> int:
    from types import SimpleNamespace

    import pyarrow.parquet as pq

    res.prepare()
    trace = scored.trace
    outcome = Outcome(
        id=job.job_id,
        status=trace.meta["status"],
        reason=trace.meta["reason"],
        metrics={k: float(v) for k, v in scored.metrics.items()},
        steps=len(trace),
        trace=trace.columns,
    )
    res.write_outcome(job, outcome)
    jobs: list[Any] = []
    units: dict[str, str] = {}
    if res.metrics_path.is_file():
        units = field_units(res.metrics_path)
        for jid in pq.read_table(res.metrics_path, columns=["id"]).column("id").to_pylist():
            rec = res.record(jid)
            if rec is not None and rec.source != "external":
                jobs.append(SimpleNamespace(job_id=jid, axes=rec.axes))
    units.setdefault("speed_kmh", "km/h")
    return res.write_metrics(jobs, units)
