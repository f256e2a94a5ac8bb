"""The claims table: each claim of the claims file(s), its verdict and the numbers."""

from __future__ import annotations

from pathlib import Path as FsPath

import pandas as pd

from pathbench.report.section import section


def claims_files(ctx) -> list[FsPath]:
    """The claims files of a report: ``--claims`` if given, else the campaign's
    ``claims:`` key (relative to the campaign file)."""
    if ctx.claims:
        return [FsPath(c) for c in ctx.claims]
    from pathbench.core import yamlio

    f = ctx.res.root / "campaign.yaml"
    if not f.is_file():
        return []
    raw = yamlio.load(f)
    named = raw.get("claims") if isinstance(raw, dict) else None
    if not named:
        return []
    base = FsPath(ctx.manifest.get("campaign_file") or f).parent
    return [base / n for n in (named if isinstance(named, list) else [named])]


@section("claims", order=33)
def claims(ctx, doc) -> None:
    """Each claim: verdict (holds / partly / does not hold / not testable here), numbers."""
    from pathbench.studies.claims import NOT, PARTLY, evaluate, load_claims
    from pathbench.studies.verdicts import MARGIN

    files = claims_files(ctx)
    if not files:
        return
    margin = float((ctx.study or {}).get("margin", MARGIN))
    rows = []
    for f in files:
        for v in evaluate(load_claims(f), ctx.df, margin):
            why = ""
            if v.verdict in (NOT, PARTLY):  # a claim that fails says why, or that no one knows
                why = v.claim.reason or "no reason established yet"
            if v.claim.caveat:
                why = (why + " " if why else "") + f"Caveat: {v.claim.caveat}"
            rows.append(
                {
                    "claim": v.claim.quote,
                    "verdict": v.verdict,
                    "numbers": v.numbers,
                    "known reason": why or "-",
                }
            )
    tbl = pd.DataFrame(rows)
    tbl.index = range(1, len(tbl) + 1)
    tbl.index.name = "#"
    counts = tbl["verdict"].value_counts()
    doc.table(
        "The paper's claims, checked on these results",
        tbl,
        ", ".join(f"{n} {k}" for k, n in counts.items())
        + f" (claims file{'s' if len(files) > 1 else ''}: "
        + ", ".join(f.name for f in files)
        + "). Ties are called by the ranking's rule.",
    )
    from pathbench.results.files import write_text

    write_text(
        doc.dest / "claims.md",
        "| # | claim | verdict | numbers | known reason |\n|---|---|---|---|---|\n"
        + "\n".join(
            f"| {i} | {r['claim']} | {r['verdict']} | {r['numbers']} | {r['known reason']} |"
            for i, r in zip(tbl.index, rows, strict=True)
        )
        + "\n",
    )
