"""Finding one's way and setting up: ``pathbench list`` (the registered components and the
built-in campaigns), ``pathbench init`` (a folder of one's own from the starter files) and
``pathbench numerics`` (the pinned floating-point kernels, for a shell that starts
workers)."""

from __future__ import annotations

import shlex
from pathlib import Path as FsPath

import typer
from rich.table import Table
from rich.text import Text

from pathbench.cli.render import console, fmt, show
from pathbench.core.errors import ConfigError


def init(
    folder: FsPath = typer.Argument(
        ..., metavar="FOLDER", help="Folder to write into (made if missing)."
    ),
    force: bool = typer.Option(False, "--force", help="Replace files of the same names."),
) -> None:
    """Write a starter campaign, a plugin tracker it runs and the plugin's test into FOLDER."""
    from pathbench.campaign.starter import (
        STARTER_CAMPAIGN,
        STARTER_PLUGIN,
        STARTER_SUITE,
        init_folder,
    )

    for f in init_folder(folder, force=force):
        console.print(f"wrote {f}", markup=False, highlight=False)
    campaign = folder / STARTER_CAMPAIGN
    results = shlex.quote(str(folder / "results"))
    console.print(
        f"next: pathbench run {shlex.quote(str(campaign))} --out {results}",
        markup=False,
        highlight=False,
    )
    plugin, suite = (shlex.quote(str(folder / n)) for n in (STARTER_PLUGIN, STARTER_SUITE))
    card = shlex.quote(str(folder / "results" / "card"))
    console.print(
        f"then score the plugin against the built-ins: pathbench evaluate {plugin} "
        f"--suite {suite} --out {card}",
        markup=False,
        highlight=False,
        soft_wrap=True,
    )


def list_(
    what: str = typer.Argument(
        ...,
        metavar="WHAT",
        help="trackers, speed-controllers, courses, vehicles, metrics or campaigns.",
    ),
) -> None:
    """List the registered components and their defaults."""
    from pathbench.control.speed import SPEED_CONTROLLERS
    from pathbench.control.trackers import TRACKERS
    from pathbench.core.config import describe, field_unit
    from pathbench.core.registry import suggest
    from pathbench.model.courses import COURSES, course_names, load_course
    from pathbench.model.vehicle.params import VEHICLES
    from pathbench.sim.metrics import METRICS

    kinds = ["trackers", "speed-controllers", "courses", "vehicles", "metrics", "campaigns"]
    if what not in kinds:
        raise ConfigError(f"cannot list '{what}'", hint=suggest(what, kinds))
    tbl = Table(title=what)
    if what in ("trackers", "speed-controllers"):
        reg = TRACKERS if what == "trackers" else SPEED_CONTROLLERS
        for col in ("name", "parameters (default)", "description"):
            tbl.add_column(col)
        for name, cls in reg.items():
            params = ", ".join(_param(n, d, field_unit(cls.Params, n))
                               for n, _, d, _ in describe(cls.Params))  # fmt: skip
            doc = (cls.__doc__ or "").strip().splitlines()[0]
            tbl.add_row(name, Text(params), doc)  # Text: "[m]" is no markup
    elif what == "courses":
        for col in ("name", "kind", "length [m]", "description"):
            tbl.add_column(col)
        for name in course_names():
            c = load_course(name)
            tbl.add_row(name, c.kind, f"{c.length:.1f}", c.description)
        tbl.caption = "kinds: " + ", ".join(COURSES.names())
    elif what == "campaigns":
        list_campaigns(tbl)
    elif what == "vehicles":
        for col in ("name", "mass [kg]", "wheelbase [m]", "K_us [rad/(m/s^2)]", "tire"):
            tbl.add_column(col)
        for name, v in VEHICLES.items():
            tbl.add_row(name, fmt(v.mass), fmt(v.wheelbase), f"{v.understeer_gradient:.3g}", v.tire)
    else:
        for col in ("name", "unit", "resolution", "description"):
            tbl.add_column(col)
        for name, m in METRICS.items():
            tbl.add_row(name, m.unit, f"{m.resolution:g}" if m.resolution else "-", m.description)
    show(tbl)


def _param(name: str, default: object, unit: str) -> str:
    """``k=2.5 [1/s]``: a parameter, its default and its unit (none shown for a dimensionless
    number or a field that is not a quantity)."""
    return f"{name}={fmt(default)}" + (f" [{unit}]" if unit not in ("", "-") else "")


def list_campaigns(tbl: Table) -> None:
    """Fill ``pathbench list campaigns``: each built-in campaign, the command that runs it
    and its description."""
    from pathbench.campaign.files import PACKAGE_CAMPAIGNS, builtin_campaigns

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

    from pathbench.core import numerics as nm

    typer.echo(json.dumps(nm.describe(), indent=2) if describe else nm.assignments())
