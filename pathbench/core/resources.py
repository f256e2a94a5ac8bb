"""Folders of files shipped with the package: the built-in courses, the built-in campaigns and
the starter folder that ``pathbench init`` writes.

Each lives at the top of the source tree (``courses/``, ``campaigns/``, ``examples/starter/``)
and ships in the wheel as package data under another name (``pathbench.course_files``,
``pathbench.campaign_data``, ``pathbench.example_files``; pyproject.toml maps the folders).
"""

from __future__ import annotations

from pathlib import Path as FsPath

#: the source tree's root when the package runs from a checkout (it holds pyproject.toml)
_ROOT = FsPath(__file__).resolve().parents[2]  # pathbench/core/resources.py


def data_folder(package: str, folder: str) -> FsPath:
    """The folder of the package data ``package``, kept in the checkout as ``folder``.

    Parameters
    ----------
    package
        The name the folder ships under, e.g. ``"pathbench.course_files"``.
    folder
        Its path in the source tree, relative to the root, e.g. ``"courses"``.

    Returns
    -------
    pathlib.Path
        In a source checkout (the package beside ``pyproject.toml``: run from the tree, or
        installed editable) the checkout's own folder — so that a second checkout put first on
        ``PYTHONPATH`` reads its own files, not those an editable install of another checkout
        maps; else the installed package data (a wheel).
    """
    own = _ROOT / folder
    if (_ROOT / "pyproject.toml").is_file() and (own / "__init__.py").is_file():
        return own
    try:
        from importlib.resources import files

        return FsPath(str(files(package)))
    except ModuleNotFoundError:  # neither a checkout nor installed with its data
        return own
