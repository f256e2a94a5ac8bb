"""Put make run's and make bench's figures into the README and the docs (``make readme``).

``python tools/update_readme.py`` fills every generated block of README.md and the pages
of docs/, wherever its markers are: the README's headline and the findings page (cut from
make run's reports), the example plugin's score cards (results/evaluate/), the durations
of make run and make test (results/run.json,
results/test.json), the speed table (make bench's results/bench.json) and the campaigns'
job counts; it copies the figures the pages show into docs/. ``--check`` (``make
readme-check``, the developers' check before a commit) writes nothing and exits 1 naming
every block that differs from what the results give. These compare the docs with *this
machine's* results, so they are not part of ``make test``: a user's own ``make run`` gives
other timings. (The job counts come from the campaign files alone: ``make test`` checks
those.)

``--root DIR`` works on DIR/README.md, DIR/docs and DIR/results (the tests use it).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(HERE / "benchmarks"))

#: (figure under results/, its copy under docs/) for the pages' figures
FIGURES = (
    ("compare/report/heatmap_tracking_test.png", "compare_tracking_test.png"),
    ("paper/report/cte_stanley.png", "paper_cte_stanley.png"),
    ("paper/report/summary_heatmap.png", "paper_summary_heatmap.png"),
    ("robustness/report/robustness.png", "robustness.png"),
)


def pages(root: Path) -> list[Path]:
    """The README and every docs page (the generated references aside)."""
    docs = sorted(p for p in (root / "docs").rglob("*.md") if "reference" not in p.parts)
    return [root / "README.md", *docs]


def blocks(root: Path) -> list[tuple[str, tuple[str, str], Callable[[], str]]]:
    """(name, (start, end) markers, the block with its markers) that *root*'s results
    give; a block whose results are missing is left out."""
    import speed_table  # benchmarks/ is not a package: found through sys.path

    from pathbench.report import readme as rd

    res = root / "results"
    folders = ("compare", "paper", "longitudinal", "identify", "robustness", "long_drive",
               "compare_bmw320i")  # fmt: skip
    reports = [res / f"{n}/report" for n in folders]
    out = []
    if (reports[0] / "report.md").is_file() and (reports[1] / "report.md").is_file():
        out.append(("findings (results/*/report)", (rd.START, rd.END),
                    lambda: rd.findings_block(*reports)))  # fmt: skip
        out.append(("headline (results/compare/report)", (rd.HEAD_START, rd.HEAD_END),
                    lambda: rd.headline_block({"compare": reports[0],
                                               "compare_bmw320i": reports[-1]})))  # fmt: skip
    timed = (("make run time (results/run.json)", "run.json", rd.run_time_text,
              (rd.RUN_START, rd.RUN_END)),
             ("make test time (results/test.json)", "test.json", rd.test_time_text,
              (rd.TEST_START, rd.TEST_END)),
             ("make study-full time (results/study_full.json)", "study_full.json",
              rd.study_time_text, (rd.STUDY_START, rd.STUDY_END)))  # fmt: skip
    for name, file, text, marks in timed:
        if (res / file).is_file():
            record = json.loads((res / file).read_text(encoding="utf-8"))
            out.append((name, marks, lambda t=text, r=record, m=marks: m[0] + t(r) + m[1]))
    cards = [res / f"evaluate/{s}/scorecard.json" for s in ("quick", "standard")]
    cards = [c for c in cards if c.is_file()]
    if cards:  # the example plugin's score cards (make run: quick; make study-full: standard)
        out.append(("score cards (results/evaluate/*/scorecard.json)",
                    (rd.CARD_START, rd.CARD_END), lambda: rd.scorecard_block(cards)))  # fmt: skip
    speed = speed_table.block_from(root)
    if speed is not None:  # the speed table, from make bench's results/bench.json
        out.append(("speed table (results/bench.json)",
                    (speed_table.START, speed_table.END), lambda: speed))  # fmt: skip
    return out


def generated(root: Path, text: str, found: list) -> tuple[str, list[str]]:
    """*text* with every block of *found* whose markers it holds, and those blocks' names;
    the job counts always."""
    from pathbench.report.readme import splice, splice_job_counts

    text, names = splice_job_counts(text, root), []
    for name, marks, block in found:
        if marks[0] in text and marks[1] in text:
            text = splice(text, block(), marks)
            names.append(name)
    return text, names


def _figures(root: Path) -> None:
    """Copy the pages' figures from make run's results into docs/."""
    import pandas as pd

    from pathbench.plots.analysis import delay_maps
    from pathbench.plots.runs import save

    for src, dest in FIGURES:  # each figure from the report that draws it
        fig = root / "results" / src
        if fig.is_file():
            (root / "docs" / dest).write_bytes(fig.read_bytes())
    found = sorted((root / "results/analyze").glob("*/analyze.parquet"))
    maps = {p.parent.name: pd.read_parquet(p) for p in found}
    if maps:  # the stability maps of make run's pathbench analyze runs
        save(delay_maps(maps), root / "docs/analysis_delay_maps.png")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 on a difference")
    ap.add_argument("--root", type=Path, default=HERE, help="the checkout (README.md, results/)")
    args = ap.parse_args(argv)
    found = blocks(args.root)
    if not found:
        print(
            f"no results in {args.root / 'results'}: run make run, make study-full (and make "
            "bench) first"
        )
    stale, filled = [], []
    for page in pages(args.root):
        old = page.read_text(encoding="utf-8")
        new, names = generated(args.root, old, found)
        filled += names
        if new == old:
            continue
        rel = page.relative_to(args.root)
        if args.check:
            stale.append(f"{rel} ({', '.join(names) or 'job counts (campaigns/)'})")
        else:
            page.write_text(new, encoding="utf-8")
            print(f"updated {rel}")
    if args.check:
        if stale:
            print(f"differs from this machine's results: {'; '.join(stale)}."
                  " Run make readme and commit.")  # fmt: skip
            return 1
        if not found:
            return 1
        print(f"the README and the docs agree with this machine's results: {'; '.join(filled)}")
        return 0
    _figures(args.root)
    return 0


if __name__ == "__main__":
    sys.exit(main())
