"""A study's ``study.json``: what was tuned, how, and with which result; read by the report."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path as FsPath
from typing import Any

import numpy as np

from pathbench.campaign.files import plain
from pathbench.studies.optimiser import TuneResult
from pathbench.studies.study import Block, Study
from pathbench.studies.study_run import StudyResult


def write_summary(dest: FsPath, study: Study, result: StudyResult) -> None:
    from pathbench.results.files import write_json

    tuned = {trk: _tuning(r) for trk, r in result.tuned.items()}
    replicates = {trk: [_tuning(r) for r in reps] for trk, reps in result.replicates.items()}
    write_json(
        dest / "study.json",
        {
            "study": study.name,
            "file": study.file,
            "budget": study.tuning.budget,
            "tuning": dataclasses.asdict(study.tuning),
            "objective": dataclasses.asdict(study.objective),
            "margin": study.margin,
            "rank_by": study.rank_by,
            "variants": [n for n, _ in study.variants],
            "starts": {k: plain(v) for k, v in study.starts.items()},
            "train": [_block_text(b) for b in study.train],
            "test": [_block_text(b) for b in study.test],
            "tuned": tuned,
            "replicates": replicates,
            "conditions": [
                {"name": c.name, "kind": c.kind, "folder": f"conditions/{c.slug}"}
                for c in study.conditions
            ],
            "wall_s": result.wall_s,
            "stages": result.stages,
        },
    )


def _tuning(r: TuneResult) -> dict[str, Any]:
    best = r.best
    return {
        "seed": r.seed,
        "gains": best.gains,
        "objective": best.objective,
        "evaluations": len(r.evaluations),
        "bounds": {b.name: [b.low, b.high, b.scale] for b in r.bounds},
        "at_bound": r.at_bound,
        "history": [e.objective for e in r.evaluations],
        "wall_s": r.wall_s,
    }


def _block_text(b: Block) -> dict[str, Any]:
    courses = [
        c if isinstance(c, str) else c.get("name", c.get("kind"))
        for c in (b.courses if isinstance(b.courses, list) else [b.courses])
    ]
    speeds = plain(b.speeds)
    out = {"courses": courses, "speeds_kmh": speeds, "starts": list(b.starts)}
    if b.profile is not None:
        out["speed_profile"] = plain(b.profile)
    return out


def read_summary(folder: str | FsPath) -> dict[str, Any] | None:
    """A study folder's ``study.json`` (None if the folder is not a study's)."""
    p = FsPath(folder) / "study.json"
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def tuning_flags(history: list[float | None]) -> list[str]:
    """What a tuning's evaluations (J per evaluation, None: a run did not finish) say
    against it: its start was never beaten, most points were infeasible, or it was still
    improving in the last fifth of its budget.

    >>> tuning_flags([-5.1, -5.0, None, None, -4.9])
    ['best is the start (defaults)']
    >>> tuning_flags([-5.0, None, None, -5.2, None, None])
    ['4 of 6 did not finish']
    >>> tuning_flags([-5.0, -5.1, -5.0, -5.1, -5.3])
    ['still improving in the last fifth']
    """
    j = np.array([np.inf if x is None else float(x) for x in history])
    n = len(j)
    if not n:
        return []
    out = []
    if np.isfinite(j[0]) and j[0] <= j.min():
        out.append("best is the start (defaults)")
    bad = int(np.sum(~np.isfinite(j)))
    if 2 * bad >= n:
        out.append(f"{bad} of {n} did not finish")
    head = j[: max(1, int(np.floor(0.8 * n)))]
    if np.isfinite(j.min()) and j.min() < head.min():
        out.append("still improving in the last fifth")
    return out
