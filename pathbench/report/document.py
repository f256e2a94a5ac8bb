"""The report as a document: blocks of markdown, tables and figures, rendered as report.md
(PNGs beside it) and a self-contained report.html (figures embedded).

Each block carries the display position of the section that wrote it, so a section may
run late (the findings gather what every other section found) and still be shown early.
Both renderings open with a table of contents of the ``##`` headings (the same anchors in
both), and a table of more than :data:`FOLD_ROWS` rows is folded: in report.md its first
:data:`FOLD_HEAD` rows with a link to the whole table in a file beside report.md, in
report.html a ``<details>`` element the reader opens.
"""

from __future__ import annotations

import base64
import html
import math
import re
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import pandas as pd

from pathbench.plots import runs as plots
from pathbench.results.files import write_text

FORMATS = ("html", "md", "both")
#: a table of more rows than this is folded
FOLD_ROWS = 40
#: rows a folded table shows in report.md
FOLD_HEAD = 10
#: a column (or index) of speeds in km/h: printed as the short numbers they are
SPEED = re.compile(r"^speed(_kmh| \[km/h\])$")


@dataclass
class Report:
    """What :func:`~pathbench.report.build.build_report` wrote."""

    out: FsPath
    figures: list[FsPath] = field(default_factory=list)
    files: list[FsPath] = field(default_factory=list)
    missing: int = 0
    failed: int = 0


def _cell(v: Any, fmt: str) -> str:
    if isinstance(v, float | np.floating):
        return "–" if math.isnan(v) else fmt.format(v)
    return str(v).replace("|", "/")


def md_table(df: pd.DataFrame, fmt: str = "{:.3f}") -> str:
    """A markdown table; floats with ``fmt`` (speeds in km/h as ``{:g}``: 35, not 35.000),
    integers and text as they are."""
    cols = [str(c) for c in df.columns]
    fmts = ["{:g}" if SPEED.match(c) else fmt for c in cols]
    ifmt = "{:g}"  # an index of numbers: speeds, perturbation values
    lines = ["| " + " | ".join([df.index.name or "", *cols]) + " |", "|" + "---|" * (len(cols) + 1)]
    for idx, row in zip(df.index, df.itertuples(index=False, name=None), strict=True):
        # by position: an index may repeat (one course at several speeds)
        cells = [_cell(v, f) for v, f in zip(row, fmts, strict=True)]
        lines.append("| " + " | ".join([_cell(idx, ifmt), *cells]) + " |")
    return "\n".join(lines)


def plain(md: str) -> str:
    """Inline markdown as plain text: code, emphasis and link marks removed."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", md)
    return text.replace("`", "").replace("**", "").replace("\\[", "[").replace("\\]", "]")


class Slugs:
    """Heading anchors as GitHub makes them (lower case; letters, digits, ``-`` and ``_``
    kept, spaces to ``-``; a repeated anchor gets ``-1``, ``-2``, …), so the contents'
    links work in report.md on GitHub and in report.html alike."""

    def __init__(self) -> None:
        self.seen: dict[str, int] = {}

    def __call__(self, heading: str) -> str:
        base = re.sub(r"[^\w\- ]", "", plain(heading).strip().lower()).replace(" ", "-")
        n = self.seen.get(base, 0)
        self.seen[base] = n + 1
        return base if n == 0 else f"{base}-{n}"


@dataclass
class Block:
    """One piece of the document.

    Attributes
    ----------
    kind : str
        ``md`` (markdown text), ``table`` (``text`` is its heading and intro) or ``fig``
        (``text`` is the caption).
    text : str
        Markdown.
    at : float
        Display position (the writing section's, see :mod:`pathbench.report.section`).
    file : str
        ``fig``: the PNG's name; a folded ``table``: the name of the file of all its rows.
    table : str
        ``table``: the markdown table.
    head : str
        A folded ``table``: its first :data:`FOLD_HEAD` rows.
    rows : int
        ``table``: its rows.
    """

    kind: str
    text: str
    at: float
    file: str = ""
    table: str = ""
    head: str = ""
    rows: int = 0


class Document:
    """Blocks of markdown, tables and figures (saved as ``<name>.png`` in ``dest``), shown
    in the order of their :attr:`position`, then of writing."""

    def __init__(self, dest: FsPath) -> None:
        self.dest = dest
        self.blocks: list[Block] = []
        self.figures: list[FsPath] = []
        self.position = 0.0  # set by the builder to the display position of each section

    def text(self, md: str) -> None:
        """Append markdown."""
        self.blocks.append(Block("md", md, self.position))

    def table(self, heading: str, df: pd.DataFrame, intro: str = "") -> None:
        """Append a heading (``## …``, or as given if it starts with ``#``), an optional
        paragraph and a table (folded if it has more than :data:`FOLD_ROWS` rows)."""
        head = heading if heading.startswith("#") else f"## {heading}"
        text = f"{head}\n\n" + (f"{intro}\n\n" if intro else "")
        blk = Block("table", text, self.position, table=md_table(df), rows=len(df))
        if len(df) > FOLD_ROWS:
            blk.head = md_table(df.iloc[:FOLD_HEAD])
            blk.file = _table_file(head.lstrip("#").strip(), self.blocks)
        self.blocks.append(blk)

    def figure(self, name: str, figure: Any, caption: str) -> None:
        """Save ``figure`` as ``<name>.png`` and append it with its caption."""
        path = self.dest / f"{name}.png"
        plots.save(figure, path)
        self.figures.append(path)
        self.blocks.append(Block("fig", caption, self.position, file=path.name))

    def shown(self) -> list[Block]:
        """The blocks in display order, the table of contents after the head (the blocks
        at the first position)."""
        order = sorted(self.blocks, key=lambda b: b.at)  # stable: writing order within
        first = order[0].at if order else 0.0
        n = sum(1 for b in order if b.at == first)
        toc = _contents(order)
        return order[:n] + ([Block("md", toc, first)] if toc else []) + order[n:]

    def markdown(self) -> str:
        out = []
        for b in self.shown():
            if b.kind == "fig":
                out.append(f"![{b.text}]({b.file})\n\n*{b.text}*\n")
            elif b.kind == "table" and b.file:
                out.append(
                    f"{b.text}{b.head}\n\n*The first {FOLD_HEAD} of {b.rows} rows; "
                    f"all of them: [{b.file}]({b.file}).*\n"
                )
            elif b.kind == "table":
                out.append(f"{b.text}{b.table}\n")
            else:
                out.append(b.text)
        return "\n".join(out)

    def html(self, title: str) -> str:
        body = []
        slugs = Slugs()
        for b in self.shown():
            if b.kind == "fig":
                data = base64.b64encode((self.dest / b.file).read_bytes()).decode()
                cap = html.escape(plain(b.text))
                body.append(
                    f'<figure><img alt="{cap}" src="data:image/png;base64,{data}">'
                    f"<figcaption>{inline(b.text)}</figcaption></figure>"
                )
            elif b.kind == "table":
                table = md_to_html(b.table, slugs)
                if b.file:
                    table = (
                        f"<details><summary>{b.rows} rows (click to show)</summary>"
                        f"{table}</details>"
                    )
                body.append(md_to_html(b.text, slugs) + "\n" + table)
            else:
                body.append(md_to_html(b.text, slugs))
        css = (
            "body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
            "img{max-width:100%}table{border-collapse:collapse;margin:1em 0}"
            "td,th{border:1px solid #ccc;padding:3px 8px;font-size:90%}th{background:#eee}"
            "figcaption{font-style:italic;color:#555}code{background:#f3f3f3;padding:0 2px}"
            "summary{cursor:pointer;color:#036}"
        )
        return (
            f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>pathbench: "
            f"{html.escape(title)}</title><style>{css}</style></head><body>\n"
            + "\n".join(body)
            + "\n</body></html>\n"
        )

    def write(self, fmt: str, title: str, stem: str = "report") -> list[FsPath]:
        """Write ``<stem>.md`` (and the files of its folded tables) and/or ``<stem>.html``
        (default: report.md, report.html); returns the files written."""
        files = []
        if fmt in ("md", "both"):
            for b in self.blocks:
                if b.kind == "table" and b.file:
                    write_text(self.dest / b.file, f"{b.text}{b.table}\n")
                    files.append(self.dest / b.file)
            write_text(self.dest / f"{stem}.md", self.markdown())
            files.append(self.dest / f"{stem}.md")
        if fmt in ("html", "both"):
            write_text(self.dest / f"{stem}.html", self.html(title))
            files.append(self.dest / f"{stem}.html")
        return files


def _table_file(heading: str, blocks: list[Block]) -> str:
    """A file name for the rows of a folded table: its heading's anchor (made unique)."""
    base = "table-" + (Slugs()(heading)[:60].strip("-") or "rows")
    taken = {b.file for b in blocks}
    name, n = f"{base}.md", 1
    while name in taken:
        name, n = f"{base}-{n}.md", n + 1
    return name


def _contents(blocks: list[Block]) -> str:
    """The table of contents (markdown) of the ``##`` headings, '' with fewer than two.
    Every heading is counted for the anchors, as GitHub and :func:`md_to_html` do."""
    slugs = Slugs()
    links = []
    for b in blocks:
        for ln in b.text.splitlines() if b.kind != "fig" else []:
            head = re.match(r"^(#{1,6}) (.*)$", ln)
            if head:
                anchor = slugs(head.group(2))
                if len(head.group(1)) == 2:
                    label = plain(head.group(2)).replace("[", "\\[").replace("]", "\\]")
                    links.append(f"- [{label}](#{anchor})")
    if len(links) < 2:
        return ""
    return "**Contents**\n\n" + "\n".join(links) + "\n"


_CODE = re.compile(r"`([^`]+)`")
_LINK = re.compile(r"\[((?:\\.|[^\]\\])*)\]\(([^)\s]+)\)")
_BOLD = re.compile(r"\*\*(?=\S)(.+?)(?<=\S)\*\*")
_EM = re.compile(r"(?<![*\w])\*(?=[^\s*])(.+?)(?<=[^\s*])\*(?![*\w])")


def _link(m: re.Match) -> str:
    label = m.group(1).replace("\\[", "[").replace("\\]", "]")
    return f'<a href="{m.group(2)}">{label}</a>'


def inline(md: str) -> str:
    """One line of markdown as HTML: `code`, **bold**, *emphasis* and [links](href),
    everything else escaped (``_`` inside a word, as in ``pure_pursuit``, stays text)."""
    codes: list[str] = []

    def keep(m: re.Match) -> str:
        codes.append(f"<code>{html.escape(m.group(1), quote=False)}</code>")
        return f"\x00{len(codes) - 1}\x00"

    text = html.escape(_CODE.sub(keep, md), quote=False)
    text = _LINK.sub(_link, text)
    text = _BOLD.sub(r"<strong>\1</strong>", text)
    text = _EM.sub(r"<em>\1</em>", text)
    return re.sub("\x00(\\d+)\x00", lambda m: codes[int(m.group(1))], text)


def _html_table(rows: list[str]) -> str:
    cells = [r.strip().strip("|").split("|") for r in rows if not r.startswith("|---")]
    head, *body = cells
    return (
        "<table><tr>"
        + "".join(f"<th>{inline(c.strip())}</th>" for c in head)
        + "</tr>"
        + "".join(
            "<tr>" + "".join(f"<td>{inline(c.strip())}</td>" for c in r) + "</tr>" for r in body
        )
        + "</table>"
    )


def md_to_html(md: str, slugs: Slugs | None = None) -> str:
    """The markdown the sections write as HTML: headings (with the anchors of
    :class:`Slugs`), paragraphs (consecutive lines joined), ``- `` lists, tables, and inline
    code, bold, emphasis and links everywhere."""
    slugs = slugs or Slugs()
    out: list[str] = []
    para: list[str] = []
    items: list[str] = []
    rows: list[str] = []

    def flush() -> None:
        if para:
            out.append(f"<p>{inline(' '.join(para))}</p>")
        if items:
            out.append("<ul>" + "".join(f"<li>{inline(i)}</li>" for i in items) + "</ul>")
        if rows:
            out.append(_html_table(rows))
        para.clear()
        items.clear()
        rows.clear()

    for line in md.splitlines():
        head = re.match(r"^(#{1,6}) (.*)$", line)
        if head or not line.strip():
            flush()
            if head:
                n, text = len(head.group(1)), head.group(2)
                out.append(f'<h{n} id="{slugs(text)}">{inline(text)}</h{n}>')
        elif line.startswith("|"):
            if para or items:
                flush()
            rows.append(line)
        elif line.startswith("- "):
            if para or rows:
                flush()
            items.append(line[2:])
        else:
            if rows or items:
                flush()
            para.append(line.strip())
    flush()
    return "\n".join(out)
