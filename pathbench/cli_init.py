"""``pathbench init`` and ``pathbench list campaigns``: start a folder of one's own from the
starter files, and name the built-in campaigns."""

from __future__ import annotations

import shlex
from pathlib import Path as FsPath

import typer
from rich.table import Table

from pathbench.cli_render import console


def init(
    folder: FsPath = typer.Argument(..., help="Folder to write into (made if missing)."),
    force: bool = typer.Option(False, "--force", help="Replace files of the same names."),
) -> None:
    """Write a starter campaign, a plugin tracker it runs and the plugin's test into FOLDER."""
    from pathbench.starter import STARTER_CAMPAIGN, init_folder

    for f in init_folder(folder, force=force):
        console.print(f"wrote {f}", markup=False, highlight=False)
    campaign = folder / STARTER_CAMPAIGN
    results = shlex.quote(str(folder / "results"))
    console.print(f"next: pathbench run {shlex.quote(str(campaign))} --out {results}",
                  markup=False, highlight=False)  # fmt: skip


def list_campaigns(tbl: Table) -> None:
    """Fill ``pathbench list campaigns``: each built-in campaign, the command that runs it
    and its description."""
    from pathbench.campaign_files import PACKAGE_CAMPAIGNS, builtin_campaigns

    for col in ("name", "run with", "description"):
        tbl.add_column(col)
    for name, study, description in builtin_campaigns():
        tbl.add_row(name, f"pathbench {'study' if study else 'run'} {name}", description)
    tbl.caption = f"files in {PACKAGE_CAMPAIGNS}; a file of the same name wins"
