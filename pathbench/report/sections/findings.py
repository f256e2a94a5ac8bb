"""The findings the other sections computed from the numbers, in one list."""

from __future__ import annotations

from pathbench.report.section import section


@section("findings", order=90, shown_at=32)
def findings(ctx, doc) -> None:
    """Every finding of the sections before it (shown after the rankings)."""
    if ctx.findings:
        doc.text("## Findings (computed from the numbers)\n\n" + "\n".join(ctx.findings) + "\n")
