"""The report as a document: blocks of markdown and figures, rendered as report.md (PNGs
beside it) and a self-contained report.html (figures embedded)."""

from __future__ import annotations

import base64
import html
import math
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import pandas as pd

from pathbench.report import plots
from pathbench.store import write_text

FORMATS = ("html", "md", "both")


@dataclass
class Report:
    """What :func:`~pathbench.report.build.build_report` wrote."""

    out: FsPath
    figures: list[FsPath] = field(default_factory=list)
    files: list[FsPath] = field(default_factory=list)
    missing: int = 0
    failed: int = 0


def md_table(df: pd.DataFrame, fmt: str = "{:.3f}") -> str:
    """A markdown table; floats with ``fmt``, integers and text as they are."""
    cols = [str(c) for c in df.columns]
    lines = ["| " + " | ".join([df.index.name or "", *cols]) + " |", "|" + "---|" * (len(cols) + 1)]
    for idx, row in zip(df.index, df.itertuples(index=False, name=None), strict=True):
        cells = []
        for v in row:  # by position: an index may repeat (one course at several speeds)
            if isinstance(v, float | np.floating):
                cells.append("–" if math.isnan(v) else fmt.format(v))
            else:
                cells.append(str(v).replace("|", "/"))
        lines.append("| " + " | ".join([str(idx), *cells]) + " |")
    return "\n".join(lines)


class Document:
    """Blocks in order: markdown text and figures (saved as ``<name>.png`` in ``dest``)."""

    def __init__(self, dest: FsPath) -> None:
        self.dest = dest
        self.blocks: list[tuple[str, str]] = []  # ("md", text) or ("fig", "caption|file")
        self.figures: list[FsPath] = []

    def text(self, md: str) -> None:
        """Append markdown."""
        self.blocks.append(("md", md))

    def table(self, heading: str, df: pd.DataFrame, intro: str = "") -> None:
        """Append a heading (``## …``, or ``### …`` if it starts with ``#``), an optional
        paragraph and a table."""
        head = heading if heading.startswith("#") else f"## {heading}"
        self.text(f"{head}\n\n" + (f"{intro}\n\n" if intro else "") + md_table(df) + "\n")

    def figure(self, name: str, figure: Any, caption: str) -> None:
        """Save ``figure`` as ``<name>.png`` and append it with its caption."""
        path = self.dest / f"{name}.png"
        plots.save(figure, path)
        self.figures.append(path)
        self.blocks.append(("fig", f"{caption}|{path.name}"))

    def markdown(self) -> str:
        out = []
        for kind, body in self.blocks:
            if kind == "fig":
                cap, name = body.split("|", 1)
                out.append(f"![{cap}]({name})\n\n*{cap}*\n")
            else:
                out.append(body)
        return "\n".join(out)

    def html(self, title: str) -> str:
        body = []
        for kind, content in self.blocks:
            if kind == "fig":
                cap, name = content.split("|", 1)
                data = base64.b64encode((self.dest / name).read_bytes()).decode()
                body.append(
                    f'<figure><img alt="{html.escape(cap)}" src="data:image/png;base64,{data}">'
                    f"<figcaption>{html.escape(cap)}</figcaption></figure>"
                )
            else:
                body.append(_md_to_html(content))
        css = (
            "body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
            "img{max-width:100%}table{border-collapse:collapse;margin:1em 0}"
            "td,th{border:1px solid #ccc;padding:3px 8px;font-size:90%}th{background:#eee}"
            "figcaption{font-style:italic;color:#555}"
        )
        return (
            f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>pathbench: "
            f"{html.escape(title)}</title><style>{css}</style></head><body>\n"
            + "\n".join(body)
            + "\n</body></html>\n"
        )

    def write(self, fmt: str, title: str) -> list[FsPath]:
        """Write report.md and/or report.html; returns the files written."""
        files = []
        if fmt in ("md", "both"):
            write_text(self.dest / "report.md", self.markdown())
            files.append(self.dest / "report.md")
        if fmt in ("html", "both"):
            write_text(self.dest / "report.html", self.html(title))
            files.append(self.dest / "report.html")
        return files


def _md_to_html(md: str) -> str:
    out = []
    rows: list[str] = []

    def flush() -> None:
        if rows:
            cells = [r.strip("|").split("|") for r in rows if not r.startswith("|---")]
            head, *body = cells
            out.append(
                "<table><tr>"
                + "".join(f"<th>{html.escape(c.strip())}</th>" for c in head)
                + "</tr>"
                + "".join(
                    "<tr>" + "".join(f"<td>{html.escape(c.strip())}</td>" for c in r) + "</tr>"
                    for r in body
                )
                + "</table>"
            )
            rows.clear()

    for line in md.splitlines():
        if line.startswith("|"):
            rows.append(line)
            continue
        flush()
        esc = html.escape(line).replace("**", "")
        if line.startswith("# "):
            out.append(f"<h1>{esc[2:]}</h1>")
        elif line.startswith("### "):
            out.append(f"<h3>{esc[4:]}</h3>")
        elif line.startswith("## "):
            out.append(f"<h2>{esc[3:]}</h2>")
        elif line.startswith("- "):
            out.append(f"<li>{esc[2:]}</li>")
        elif line.strip():
            out.append(f"<p>{esc.strip('*')}</p>")
    flush()
    return "\n".join(out)
