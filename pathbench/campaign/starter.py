"""The starter folder ``pathbench init DIR`` writes: a campaign, a plugin tracker it runs
against built-in ones, the plugin's test and a tiny suite to score it on (the top-level
``examples/starter/``, shipped as ``pathbench.example_files``)."""

from __future__ import annotations

import os
from pathlib import Path as FsPath

from pathbench.core.errors import ConfigError
from pathbench.core.resources import data_folder

#: the starter files (package data ``pathbench.example_files``, the checkout's examples/starter/)
PACKAGE_STARTER = data_folder("pathbench.example_files", "examples/starter")
#: the starter campaign's file name (the next command runs it)
STARTER_CAMPAIGN = "campaign.yaml"
#: the plugin tracker and the tiny suite that scores it (``pathbench evaluate``)
STARTER_PLUGIN = "pure_pursuit_ff.py"
STARTER_SUITE = "tiny_suite.yaml"


def starter_files() -> list[FsPath]:
    """The files :func:`init_folder` copies: the starter folder's ``*.py`` and ``*.yaml``
    files but its ``__init__.py`` (the package's, not the user's)."""
    files = [*PACKAGE_STARTER.glob("*.py"), *PACKAGE_STARTER.glob("*.yaml")]
    return sorted(f for f in files if f.name != "__init__.py")


def init_folder(dest: str | os.PathLike[str], *, force: bool = False) -> list[FsPath]:
    """Write the starter files into ``dest`` (made if missing).

    Parameters
    ----------
    dest
        The folder to write into.
    force
        Replace files of the same names; without it nothing is written if any exists.

    Returns
    -------
    list of pathlib.Path
        The files written, as ``dest / name``.

    Raises
    ------
    ConfigError
        ``dest`` is a file, or (without ``force``) holds a file of a starter file's name.
    """
    folder = FsPath(dest)
    if folder.exists() and not folder.is_dir():
        raise ConfigError("not a folder", file=str(dest))
    sources = starter_files()
    taken = [f.name for f in sources if (folder / f.name).exists()]
    if taken and not force:
        them = "it" if len(taken) == 1 else "them"
        raise ConfigError(
            f"would overwrite {', '.join(taken)}",
            file=str(dest),
            hint=f"give --force to replace {them}",
        )
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for src in sources:
        target = folder / src.name
        tmp = target.with_name(f".{target.name}.tmp")
        tmp.write_bytes(src.read_bytes())
        os.replace(tmp, target)  # a crash leaves no half-written file
        written.append(target)
    return written
