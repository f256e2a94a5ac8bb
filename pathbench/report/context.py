"""What every report section sees: the results table, the nominal lateral runs, the best
gain per tracker and cell, and one cached trace loader."""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import pandas as pd
import pyarrow.parquet as pq

from pathbench.core.errors import PathbenchWarning
from pathbench.report import robustness
from pathbench.results.files import DamagedFile, parquet_call, torn
from pathbench.results.store import ResultsDir
from pathbench.sim.settings import SCENARIOS, scenario_of
from pathbench.sim.trace import Trace


def swept_gains(df: pd.DataFrame) -> list[str]:
    """Tracker parameters that take more than one value among ``df``'s rows."""
    out = []
    for col in df.columns:
        if col.startswith("tracker.") and df[col].dropna().nunique() > 1:
            out.append(col.removeprefix("tracker."))
    return out


def scenario_column(df: pd.DataFrame) -> pd.Series:
    """``tracking``/``recovery`` of each row of a folder written before the ``scenario``
    column existed, from its start settings (absent = on the path)."""
    import math

    zero = pd.Series(0.0, index=df.index)
    off = df["sim.initial_offset"].fillna(0.0) if "sim.initial_offset" in df else zero
    head = df["sim.initial_heading_deg"].fillna(0.0) if "sim.initial_heading_deg" in df else zero
    return pd.Series(
        [scenario_of(float(o), math.radians(float(h))) for o, h in zip(off, head, strict=True)],
        index=df.index,
    )


def rows(df: pd.DataFrame, mask: pd.Series) -> pd.DataFrame:
    """``df[mask]``, but ``df`` itself when the mask keeps every row: the report's views
    (nominal, lateral, primary scenario) are then no copies of a 10⁵-row table. Treat the
    result as read-only, as every view of the context."""
    return df if bool(mask.all()) else df[mask]


def best_runs(runs: pd.DataFrame, metric: str = "rms_cte") -> pd.DataFrame:
    """Each tracker's best finished run (lowest ``metric``) per cell: course, speed, and
    the scenario and split where the folder has them."""
    ok = runs[(runs["status"] == "ok") & runs[metric].notna()] if len(runs) else runs
    if not len(ok):
        return pd.DataFrame()
    keys = ["tracker", *[c for c in ("split", "scenario") if c in ok], "course", "speed_kmh"]
    return ok.loc[ok.groupby(keys, dropna=False)[metric].idxmin()]


@dataclass
class Context:
    """The data of one report.

    Attributes
    ----------
    df : DataFrame
        ``metrics.parquet``: every job of the folder, scored drives included.
    res : ResultsDir
        The folder (traces, records, field units).
    manifest : dict
        Its manifest (campaign name, job count, …).
    findings : list of str
        Findings the sections computed so far (markdown bullets); the findings
        section renders them.
    """

    df: pd.DataFrame
    res: ResultsDir
    manifest: dict[str, Any]
    findings: list[str] = field(default_factory=list)
    claims: list[str] = field(default_factory=list)
    _paths: dict[str, Any] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if "course" in self.df:  # folders (or scored drives) from before the column
            have = self.df.get("scenario")
            derived = scenario_column(self.df)
            # in place: a copy of 10⁵ rows would double the report's memory
            self.df["scenario"] = derived if have is None else have.fillna(derived)

    @cached_property
    def study(self) -> dict[str, Any] | None:
        """The folder's ``study.json`` (tuned gains, budgets), None if not a study's."""
        from pathbench.studies.summary import read_summary

        return read_summary(self.res.root)

    @cached_property
    def variants(self) -> dict[str, str]:
        """Tracker label → registered tracker, for the campaign's named variants
        (``mpc_dynamic: {tracker: mpc, …}``); empty without any."""
        import yaml

        f = self.res.root / "campaign.yaml"
        try:
            raw = yaml.safe_load(f.read_text(encoding="utf-8")) or {}
        except (OSError, yaml.YAMLError):
            return {}
        trk = raw.get("trackers") or {}
        if not isinstance(trk, dict):
            return {}
        return {
            str(k): str(v["tracker"])
            for k, v in trk.items()
            if isinstance(v, dict) and "tracker" in v
        }

    @cached_property
    def scenarios(self) -> list[str]:
        """The scenarios with lateral runs, tracking first."""
        n = self.lateral_all
        have = set(n["scenario"].dropna()) if len(n) and "scenario" in n else set()
        return [s for s in SCENARIOS if s in have]

    @cached_property
    def primary(self) -> str | None:
        """The scenario the figure and gain sections show (tracking if there is one)."""
        return self.scenarios[0] if self.scenarios else None

    @cached_property
    def external(self) -> int:
        """Scored drives in the folder (``source: external``), not jobs of the campaign."""
        return int((self.df["source"] == "external").sum()) if "source" in self.df else 0

    @cached_property
    def missing(self) -> int:
        """Jobs of the campaign without a result yet."""
        ran = len(self.df) - self.external
        return int(self.manifest.get("jobs", ran) - ran)

    @cached_property
    def failed(self) -> int:
        """Jobs that raised, lost their worker or hit their wall-clock limit."""
        df = self.df
        return int((df["status"] == "failed").sum()) + int(
            ((df["status"] == "timeout") & df["error"].notna()).sum()
        )

    @cached_property
    def perturbed(self) -> list[str]:
        """Perturbation axes (see :mod:`pathbench.report.robustness`; a study's: its
        ``variant`` column)."""
        if "variant" in self.df:
            return ["variant"] if self.df["variant"].nunique() > 1 else []
        return robustness.perturbation_axes(self.df)

    @cached_property
    def nominal(self) -> pd.DataFrame:
        """Runs with every perturbation at its nominal value (a study's: variant
        ``nominal``)."""
        if "variant" in self.df:
            return rows(self.df, self.df["variant"] == "nominal")
        return rows(self.df, robustness.nominal_mask(self.df))

    @cached_property
    def lateral_all(self) -> pd.DataFrame:
        """Nominal runs on a course, every scenario."""
        n = self.nominal
        return rows(n, n["course"].notna()) if "course" in n else self.df.iloc[0:0]

    @cached_property
    def lateral(self) -> pd.DataFrame:
        """Nominal runs on a course in the :attr:`primary` scenario (the figure and gain
        sections show these; the ranking shows every scenario, each on its own)."""
        n = self.lateral_all
        if self.primary is None or "scenario" not in n:
            return n
        return rows(n, n["scenario"] == self.primary)

    @cached_property
    def courses(self) -> list[str]:
        return list(dict.fromkeys(self.lateral["course"])) if len(self.lateral) else []

    @cached_property
    def speeds(self) -> list[float]:
        lat = self.lateral
        return sorted(lat["speed_kmh"].dropna().unique()) if len(lat) else []

    @cached_property
    def trackers(self) -> list[str]:
        return list(dict.fromkeys(self.lateral["tracker"])) if len(self.lateral) else []

    @cached_property
    def best(self) -> pd.DataFrame:
        """Each tracker's best finished run (lowest RMS cte) per course and speed, in the
        :attr:`primary` scenario."""
        return best_runs(self.lateral)

    def course_path(self, job_id: str) -> Any:
        """The :class:`~pathbench.model.path.Path` of a job's course, rebuilt from its record's
        spec (None without one), once per course."""
        rec = self.res.record(job_id)
        spec = rec.spec.get("course") if rec is not None else None
        if not spec:
            return None
        key = json.dumps(spec, sort_keys=True)
        if key not in self._paths:
            from pathbench.model.courses import build_course

            self._paths[key] = build_course(spec["kind"], spec["params"]).path
        return self._paths[key]

    def trace(self, job_id: str) -> Trace | None:
        """A job's trace from the folder (None if it kept none)."""
        p = self.res.trace_path(job_id)
        if not p.is_file():
            return None
        try:
            tbl = parquet_call(pq.read_table, p, page_checksum_verification=True)
        except DamagedFile as exc:
            again = "the next run" if torn(str(p)) else "delete it, and the next run"
            warnings.warn(
                f"{p} is damaged ({exc}): left out of the figures; {again} runs its job again",
                PathbenchWarning,
                stacklevel=2,
            )
            return None
        return Trace({c: tbl.column(c).to_numpy().astype(float) for c in tbl.column_names})

    def traces(self, rows: pd.DataFrame, key: Any) -> dict[Any, Trace]:
        """``{key(row): trace}`` for the rows that kept a trace, each tagged with its status."""
        out = {}
        for _, row in rows.iterrows():
            tr = self.trace(row["id"])
            if tr is not None:
                tr.meta["status"] = row["status"]
                out[key(row)] = tr
        return out
