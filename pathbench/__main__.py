"""``python -m pathbench``."""

from pathbench.cli import app

app()
