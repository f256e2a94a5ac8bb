"""Assemble a report (report.md with PNGs beside it, and a self-contained report.html)
from a results folder: every registered section in order (see
:mod:`pathbench.report.section`), each with its own data, figures, tables and findings.
Works on partial folders and says what is missing."""

from __future__ import annotations

from pathlib import Path as FsPath

import pandas as pd

from pathbench.core.errors import ConfigError
from pathbench.report import sections as _sections  # noqa: F401  (registration)
from pathbench.report.context import Context
from pathbench.report.document import FORMATS, Document, Report
from pathbench.report.section import ordered
from pathbench.results.files import release_arrow_memory, system_arrow_memory
from pathbench.results.health import check_writable
from pathbench.results.store import ResultsDir


def build_report(
    results: str | FsPath,
    out: str | FsPath | None = None,
    fmt: str = "both",
    claims: list[str | FsPath] | None = None,
) -> Report:
    """Build the report of a results folder.

    Parameters
    ----------
    results
        A results folder (with ``metrics.parquet``).
    out
        Output folder (default ``<results>/report``).
    fmt
        ``html``, ``md`` or ``both``.
    claims
        Claims files to check (default: the campaign's ``claims:``).
    """
    if fmt not in FORMATS:
        from pathbench.core.registry import suggest

        raise ConfigError(
            f"unknown format '{fmt}'", key="--format", hint=suggest(fmt, list(FORMATS))
        )
    res = ResultsDir(results)
    if not res.metrics_path.is_file():
        if res.records.part_paths():  # a run that stopped before it wrote the table
            raise ConfigError(
                "no metrics.parquet yet: the run that made this folder did not finish",
                file=str(results),
                hint=f"`{_rerun(res)}` finishes it and writes it",
            )
        raise ConfigError(
            "no metrics.parquet: not a results folder (run a campaign first)", file=str(results)
        )
    _load_plugins(res)
    dest = FsPath(out) if out else res.root / "report"
    check_writable(dest)  # one line, before any figure is drawn
    if claims:
        from pathbench.studies.claims import load_claims

        for f in claims:
            load_claims(f)  # a bad claims file is refused before any figure is drawn
    doc = Document(dest)
    with system_arrow_memory():  # the report of 10⁵ jobs: ~50 MB less resident
        df = _read_metrics(res)
        release_arrow_memory()  # the decode buffers, before the sections need memory
        ctx = Context(df, res, res.manifest() or {}, claims=[str(c) for c in claims or []])
        del df
        for sec in ordered():
            doc.position = sec.shown_at
            sec.fn(ctx, doc)
    rep = Report(dest, missing=ctx.missing, failed=ctx.failed)
    rep.figures = list(doc.figures)
    rep.files = doc.write(fmt, ctx.manifest.get("campaign", res.root.name))
    return rep


def _rerun(res: ResultsDir) -> str:
    """The command that runs the folder's campaign into it again."""
    camp = (res.manifest() or {}).get("campaign_file") or "CAMPAIGN"
    return f"pathbench run {camp} --out {res.root}"


def _read_metrics(res: ResultsDir) -> pd.DataFrame:
    """``metrics.parquet``; a damaged one is one line saying how to rebuild it."""
    from pathbench.results.files import DamagedFile, parquet_call

    try:
        return parquet_call(pd.read_parquet, res.metrics_path)
    except DamagedFile as exc:
        raise ConfigError(
            f"damaged ({exc})",
            file=str(res.metrics_path),
            hint=f"`{_rerun(res)}` rebuilds it from the records",
        ) from None


def _load_plugins(res: ResultsDir) -> None:
    """Load the plugins of the campaign that made the folder (their sections and metrics
    then appear in its report)."""
    from pathbench.core import yamlio
    from pathbench.core.plugins import load_plugin, read_plugin

    f = res.root / "campaign.yaml"
    if not f.is_file():
        return
    raw = yamlio.load(f)
    base = FsPath((res.manifest() or {}).get("campaign_file") or f).parent
    for spec in (raw.get("plugins") or []) if isinstance(raw, dict) else []:
        load_plugin(read_plugin(str(spec), base))
