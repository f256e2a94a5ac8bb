"""Numeric CSV columns with errors that name the file and the row."""

from __future__ import annotations

import csv
import math
import os

import numpy as np

from pathbench.core.errors import ConfigError


def read_rows(
    file: str | os.PathLike[str], what: str = "data"
) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """The lower-cased header of a CSV file and its non-blank rows with their line numbers.

    A header written as a comment (``# x_m,y_m,…``, as published track files are) is read
    as the header.

    Raises
    ------
    ConfigError
        The file cannot be read.
    """
    try:
        fh = open(file, newline="", encoding="utf-8")  # noqa: SIM115
    except FileNotFoundError:
        raise ConfigError("file not found", file=str(file)) from None
    except OSError as exc:
        raise ConfigError(f"cannot read {what}: {exc.strerror}", file=str(file)) from None
    with fh:
        reader = csv.reader(fh)
        first = next(reader, [])
        if first and first[0].lstrip().startswith("#"):
            first = [first[0].lstrip()[1:], *first[1:]]
        header = [h.strip().lower() for h in first]
        rows = [(reader.line_num, row) for row in reader if row and any(c.strip() for c in row)]
    return header, rows


def read_columns(
    file: str | os.PathLike[str],
    columns: tuple[str, ...],
    *,
    what: str = "data",
    increasing: str | None = None,
    min_rows: int = 1,
    units: dict[str, str] | None = None,
) -> dict[str, np.ndarray]:
    """Read named numeric columns from a CSV file with a header row.

    Parameters
    ----------
    file
        The CSV file.
    columns
        Column names required (case-insensitive); other columns are ignored.
    what
        What the file holds, for messages (``"waypoints"``, ``"log"``).
    increasing
        A column that must strictly increase (e.g. time).
    min_rows
        Fewest data rows accepted.
    units
        A column's unit [e.g. ``{"x": "m"}``]: the column may also be spelled with that unit
        as a suffix (``x_m``), as published files do. Other suffixes are not accepted (a
        ``speed_kmh`` is not a speed in m/s).

    The result also holds ``"_line"``: each row's line number in the file.

    Raises
    ------
    ConfigError
        Unreadable file, missing column, non-numeric or non-finite value,
        non-increasing ``increasing`` column, too few rows — naming file and row.
    """
    name = str(file)
    header, body = read_rows(file, what)
    idx = []
    for need in columns:
        spellings = [need] + ([f"{need}_{units[need]}"] if units and need in units else [])
        found = [h for h in spellings if h in header]
        if not found:
            raise ConfigError(
                f"missing column '{need}' (columns: {', '.join(header) or 'none'})",
                file=name,
                line=1,
                hint=" or ".join(f"'{h}'" for h in spellings),
            )
        idx.append(header.index(found[0]))
    inc = columns.index(increasing) if increasing else None
    rows: list[list[float]] = []
    lines: list[int] = []
    for line, row in body:
        try:
            vals = [float(row[i]) for i in idx]
        except (ValueError, IndexError):
            raise ConfigError(
                f"row {line}: expected numbers in {','.join(columns)}, got {','.join(row)!r}",
                file=name,
                line=line,
            ) from None
        if not all(math.isfinite(v) for v in vals):
            raise ConfigError(f"row {line}: NaN or infinite value", file=name, line=line)
        if inc is not None and rows and vals[inc] <= rows[-1][inc]:
            raise ConfigError(
                f"row {line}: {increasing} {vals[inc]:g} does not increase (previous "
                f"{rows[-1][inc]:g})",
                file=name,
                line=line,
            )
        rows.append(vals)
        lines.append(line)
    if len(rows) < min_rows:
        raise ConfigError(f"need at least {min_rows} {what} rows, got {len(rows)}", file=name)
    data = np.array(rows, dtype=float).reshape(-1, len(columns))
    out = {c: data[:, i] for i, c in enumerate(columns)}
    out["_line"] = np.array(lines, dtype=int)
    return out
