"""``pathbench list campaigns``: name the built-in campaigns."""

from __future__ import annotations

from rich.table import Table


def list_campaigns(tbl: Table) -> None:
    """Fill ``pathbench list campaigns``: each built-in campaign, the command that runs it
    and its description."""
    from pathbench.campaign_files import PACKAGE_CAMPAIGNS, builtin_campaigns

    for col in ("name", "run with", "description"):
        tbl.add_column(col)
    for name, study, description in builtin_campaigns():
        tbl.add_row(name, f"pathbench {'study' if study else 'run'} {name}", description)
    tbl.caption = f"files in {PACKAGE_CAMPAIGNS}; a file of the same name wins"
