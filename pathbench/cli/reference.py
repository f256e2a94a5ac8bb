"""The command-line reference, generated from the typer app (``docs/reference/cli.md``).

Every command, its arguments and options with their help, and its examples, as
``pathbench COMMAND --help`` gives them: written by typer's own markdown generator from the
same app, so the page cannot drift from the program. ``tools/make_docs.py`` writes it;
``tests/test_docs.py`` checks the committed page equals it.
"""

from __future__ import annotations


def cli_reference() -> str:
    """The page (markdown)."""
    import click
    import typer
    from typer.cli import get_docs_for_click

    from pathbench.cli.app import app

    cmd = typer.main.get_command(app)
    ctx = click.Context(cmd, info_name="pathbench")
    body = get_docs_for_click(obj=cmd, ctx=ctx, name="pathbench", title="Command-line reference")
    intro = (
        "Generated from the program by `tools/make_docs.py` (do not edit): what "
        "`pathbench COMMAND --help` prints, every command in one page. Units are in "
        "brackets; km/h and degrees only where an option's name says so."
    )
    head, _, rest = body.strip().partition("\n")
    return f"{head}\n\n{intro}\n{rest}\n"
