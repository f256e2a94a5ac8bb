"""A results folder's health: can this process write it, and is what it holds intact.

:func:`check_writable` runs before any job (a folder the user cannot write is one line,
exit 2, not a traceback after the first job); :func:`inspect` is ``pathbench status``:
the runs' state, the records' counts, the jobs still missing, and every damaged file
(a part, a trace, ``metrics.parquet``, the manifest) with what it means and how to go on.
"""

from __future__ import annotations

import contextlib
import os
import uuid
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pathbench.core.errors import ConfigError, is_machine_fault
from pathbench.results.files import parquet_damage, torn


def check_writable(root: str | os.PathLike[str], subdirs: tuple[str, ...] = ()) -> None:
    """Make ``root`` and its ``subdirs`` and write a probe file in each, or raise.

    Raises
    ------
    ConfigError
        One line naming the first folder this process cannot write, and why (no
        permission, a read-only file system, no space), with what to do.
    """
    for d in (Path(root), *(Path(root) / s for s in subdirs)):
        probe = d / f".probe-{os.getpid()}-{uuid.uuid4().hex[:6]}.tmp"
        try:
            d.mkdir(parents=True, exist_ok=True)
            fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            os.close(fd)
            probe.unlink()
        except OSError as exc:
            other = isinstance(exc, FileExistsError | NotADirectoryError)
            if not is_machine_fault(exc) and not other:
                raise
            raise ConfigError(
                f"cannot write here ({exc.strerror or exc})",
                file=str(d),
                hint="choose another folder with --out, or make this one writable",
            ) from None


@dataclass
class Damage:
    """A damaged file: where, what is wrong, and what it means."""

    path: Path
    problem: str
    meaning: str


@dataclass
class FolderStatus:
    """What ``pathbench status`` shows of a results folder (see :func:`inspect`)."""

    root: Path
    campaign: str | None = None
    state: str = "empty"
    holder: dict[str, Any] | None = None
    jobs: int | None = None
    counts: dict[str, int] = field(default_factory=dict)
    #: jobs of the campaign with no intact record
    missing: int | None = None
    #: jobs whose record says a trace was kept, with no trace file (the next run reruns them)
    lost_traces: int = 0
    damaged: list[Damage] = field(default_factory=list)
    set_aside: list[Path] = field(default_factory=list)
    #: what else the user should know (no metrics.parquet yet, a study not finished)
    notes: list[str] = field(default_factory=list)

    @property
    def healthy(self) -> bool:
        """No damaged file."""
        return not self.damaged


def inspect(root: str | os.PathLike[str]) -> FolderStatus:
    """The health of a results folder (nothing in it is changed): every part and trace is
    read whole (:func:`~pathbench.results.records.part_damage`, :func:`parquet_damage`),
    and the counts are of the intact records only.

    Parameters
    ----------
    root
        The results folder.

    Raises
    ------
    ConfigError
        ``root`` is not a results folder (no manifest, records or metrics).
    """
    from pathbench.results.lock import read_holder
    from pathbench.results.records import DAMAGED_DIR, part_damage
    from pathbench.results.store import ResultsDir

    res = ResultsDir(root)
    st = FolderStatus(res.root)
    if not any(p.exists() for p in (res.manifest_path, res.records.dir, res.metrics_path)):
        raise ConfigError(
            "not a results folder (no manifest.json, records/ or metrics.parquet)",
            file=str(root),
            hint="run a campaign into it first, e.g. pathbench run campaigns/smoke.yaml",
        )
    _manifest(res, st)
    st.holder = read_holder(res.root)
    if st.state == "running" and st.holder is None:
        st.state = "interrupted (no run holds the folder: rerun to resume)"
    bad = set()
    for part in res.records.part_paths():
        if (why := part_damage(part)) is not None:
            n = res.records.rows_in_name(part)
            held = f"its {n} records" if n is not None else "its records"
            lost = f"{held} are lost: the next run runs those jobs again"
            st.damaged.append(Damage(part, why, lost))
            bad.add(part.name)
    for trace in sorted(res.traces_dir.glob("*.parquet")) if res.traces_dir.is_dir() else []:
        if (why := parquet_damage(trace)) is not None:
            again = (
                "the next run runs this job again"
                if torn(str(trace))
                else "damaged inside: delete it and the next run runs this job again"
            )
            st.damaged.append(Damage(trace, why, again))
    if res.metrics_path.is_file() and (why := parquet_damage(res.metrics_path)) is not None:
        lost = "the next run rebuilds it from the records"
        st.damaged.append(Damage(res.metrics_path, why, lost))
    aside = res.records.dir / DAMAGED_DIR
    st.set_aside = sorted(aside.iterdir()) if aside.is_dir() else []
    _records(res, st, bad)
    _notes(res, st)
    return st


def _records(res: Any, st: FolderStatus, bad: set[str]) -> None:
    """The counts of the intact records, the jobs still to run, the traces lost."""
    res.records.skip(bad)
    with _quiet():
        states = res.states()
    st.counts = dict(sorted(Counter(s["status"] for s in states.values()).items()))
    ids = _campaign_ids(res)
    if ids is not None:
        st.jobs = len(ids)
        st.missing = len(set(ids) - set(states))
    st.lost_traces = len(res.traces_gone(states))


def _notes(res: Any, st: FolderStatus) -> None:
    has_records = bool(res.records.part_paths())
    if has_records and not res.metrics_path.is_file():
        st.notes.append(
            "no metrics.parquet yet (the run that made this folder did not finish): "
            "the next run writes it"
        )
    if (res.root / "tune").is_dir() and not (res.root / "study.json").is_file():
        st.notes.append(
            "a study that has not finished (no study.json): rerun its pathbench study to resume"
        )
    if st.state == "empty" and (has_records or res.metrics_path.is_file()):
        st.state = "unknown (no manifest.json)"


def _manifest(res: Any, st: FolderStatus) -> None:
    if not res.manifest_path.is_file():
        return
    man = res.manifest()
    if man is None:
        st.damaged.append(
            Damage(
                res.manifest_path,
                "not a manifest (no JSON object naming a campaign)",
                "the next run writes it anew; nothing else is lost",
            )
        )
        return
    st.campaign = man.get("campaign")
    st.state = str(man.get("state") or "unknown")
    st.jobs = man.get("jobs")


def _campaign_ids(res: Any) -> list[str] | None:
    """The ids of the folder's campaign (from its ``campaign.yaml``), or None."""
    from pathbench.campaign.joblist import job_ids
    from pathbench.campaign.schema import load_campaign

    path = res.root / "campaign.yaml"
    if not path.is_file():
        return None
    try:
        return list(job_ids(load_campaign(path).jobs))
    except (ConfigError, OSError):
        return None


@contextlib.contextmanager
def _quiet() -> Any:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield
