"""Track files as published: CSV waypoints with a comment header, ``_m`` unit suffixes and
optional width columns (:func:`read_track_csv`), and plain ``x,y`` waypoint files
(:func:`read_waypoints_csv`); errors name the file and the line. The courses built from
them are in :mod:`pathbench.model.courses`.
"""

from __future__ import annotations

import os
from typing import Any, NamedTuple

import numpy as np

from pathbench.core.errors import ConfigError
from pathbench.core.registry import Registry

COURSES: Registry[Any] = Registry("course")


#: the built-in course files (package data ``pathbench.course_files``, the checkout's courses/)


class Track(NamedTuple):
    """A track file's columns: centre line ``x, y`` [m], the ``left``/``right`` widths [m]
    (``None`` without width columns) and each row's line number in the file."""

    x: np.ndarray
    y: np.ndarray
    left: np.ndarray | None
    right: np.ndarray | None
    lines: np.ndarray | None


#: accepted spellings of the width columns (each also with the unit suffix ``_m``)
WIDTH_COLUMNS = {
    "right": ("w_tr_right", "w_right", "width_right"),
    "left": ("w_tr_left", "w_left", "width_left"),
}


def read_track_csv(file: str | os.PathLike[str]) -> Track:
    """Read a track CSV file: ``x,y`` [m] and, if present, the track widths [m].

    Published track files are read as they are: the header may be a comment line
    (``# x_m,y_m,w_tr_right_m,w_tr_left_m``), the columns may carry the unit suffix ``_m``,
    and the widths — distance from the centre line to the right and to the left edge —
    may be called ``w_tr_right``/``w_tr_left``, ``w_right``/``w_left`` or
    ``width_right``/``width_left`` (with or without ``_m``). Other columns are ignored. A
    closed track need not repeat its first point (set ``closed: true``).

    Raises
    ------
    ConfigError
        Missing file or columns, a non-numeric, non-finite or negative value, a duplicate
        consecutive point (each naming its row), or fewer than 3 points.
    """
    from pathbench.core.csvio import read_columns, read_rows

    header = read_rows(file, "waypoint")[0]
    found = {
        side: next((n for n in names if n in header or f"{n}_m" in header), None)
        for side, names in WIDTH_COLUMNS.items()
    }
    want: list[str] = ["x", "y"]
    if found["right"] and found["left"]:
        want += [found["right"], found["left"]]
    elif found["right"] or found["left"]:
        has, lacks = ("right", "left") if found["right"] else ("left", "right")
        raise ConfigError(
            f"a {has} track width column ({found[has]}) but no {lacks} one",
            file=str(file),
            line=1,
            hint=" or ".join(WIDTH_COLUMNS[lacks]),
        )
    units = {c: "m" for c in want}
    cols = read_columns(file, tuple(want), what="waypoint", min_rows=3, units=units)
    x, y, lines = cols["x"], cols["y"], cols["_line"]
    same = np.nonzero(np.hypot(np.diff(x), np.diff(y)) < 1e-9)[0]
    if len(same):
        line = int(lines[same[0] + 1])
        raise ConfigError(
            f"row {line}: the same point as the row before (a duplicate waypoint)",
            file=str(file),
            line=line,
            hint="remove it",
        )
    if len(want) == 2:
        return Track(x, y, None, None, lines)
    right, left = cols[want[2]], cols[want[3]]
    neg = np.nonzero((right < 0) | (left < 0))[0]
    if len(neg):
        line = int(lines[neg[0]])
        raise ConfigError(f"row {line}: a negative track width", file=str(file), line=line)
    return Track(x, y, left, right, lines)


def read_waypoints_csv(file: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """The ``x, y`` columns [m] of a track CSV file (:func:`read_track_csv`)."""
    track = read_track_csv(file)
    return track.x, track.y
