"""``pathbench status``: a results folder's state and health (thin: the library's
:func:`pathbench.results.health.inspect`, rendered); and the line a waiting run prints."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path as FsPath
from typing import Any

import typer

from pathbench.cli.render import console, new_table, say, show


def waiting(folder: FsPath) -> Callable[[dict[str, Any]], None]:
    """What ``--wait`` prints, once, when another run holds ``folder``."""

    def tell(holder: dict[str, Any]) -> None:
        from pathbench.results.lock import holder_text

        sys.stderr.write(
            f"pathbench: waiting for the run writing {folder}: {holder_text(holder)}\n"
        )
        sys.stderr.flush()

    return tell


def status(
    results: FsPath = typer.Argument(..., metavar="RESULTS", help="Results folder."),
) -> None:
    """Show a results folder's state and list its damaged files.

    Exits 0 if every file in it is intact, 1 if some file is damaged (the next run sets
    damaged records aside and runs their jobs again; see the list).
    """
    from pathbench.core.errors import EXIT_DAMAGED
    from pathbench.results.health import inspect
    from pathbench.results.lock import holder_text

    st = inspect(results)
    head = f"{st.root}: campaign {st.campaign or '?'}, {st.state}"
    if st.holder is not None:
        head += f"; being written by {holder_text(st.holder)}"
    tbl = new_table(head, "status", "records")
    for name, n in st.counts.items():
        tbl.add_row(name, str(n))
    if not st.counts:
        tbl.add_row("(none)", "0")
    if st.jobs is not None:
        missing = f"; {st.missing} still to run" if st.missing is not None else ""
        tbl.caption = f"{st.jobs} jobs in the campaign{missing}"
    show(tbl)
    if st.lost_traces:
        say(f"{st.lost_traces} jobs kept a trace that is gone: the next run runs them again")
    for note in st.notes:
        say(note)
    for d in st.damaged:
        console.print(
            f"damaged: {d.path}: {d.problem} ({d.meaning})", markup=False, highlight=False
        )
    if st.set_aside:
        console.print(
            f"{len(st.set_aside)} damaged part(s) set aside earlier in "
            f"{st.set_aside[0].parent} (kept for inspection; their jobs ran again)",
            markup=False,
            highlight=False,
        )
    if not st.healthy:
        raise typer.Exit(EXIT_DAMAGED)
    console.print("every file is intact")
