"""Setting up: ``pathbench init`` (a folder of one's own from the starter files), ``pathbench
list campaigns`` (the built-in campaigns) and ``pathbench numerics`` (the pinned
floating-point kernels, for a shell that starts workers)."""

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


def numerics(
    describe: bool = typer.Option(
        False, "--describe", help="Print what this process runs on (the manifest's numerics)."
    ),
) -> None:
    """Print the pinned floating-point kernels as shell assignments.

    For processes that load NumPy before pathbench can pin its kernels, such as a Dask
    worker on another machine: ``env $(pathbench numerics) dask worker tcp://HOST:8786``.
    """
    import json

    from pathbench import numerics as nm

    typer.echo(json.dumps(nm.describe(), indent=2) if describe else nm.assignments())
