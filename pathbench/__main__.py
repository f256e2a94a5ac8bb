"""``python -m pathbench``."""

from pathbench.cli.app import app

app(prog_name="pathbench")  # help, errors and the completion script name the installed command
