"""Put make run's and make bench's figures into README.md (``make readme``), or check them.

``python tools/update_readme.py`` splices the generated blocks into README.md: "What the
benchmark finds" (cut from make run's reports), the duration of make run
(results/run.json) and the speed table (make bench's results/bench.json), and copies the
README's figures into docs/. ``--check`` (``make readme-check``, the developers' check
before a commit) writes nothing and exits 1 naming every block that differs from what the
results give. These checks compare the README with *this machine's* results, so they are
not part of ``make test``: a user's own ``make run`` gives other timings (and, on another
CPU, other last digits; see the README's "Reproducibility").

``--root DIR`` works on DIR/README.md and DIR/results (the tests use it).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(HERE / "benchmarks"))


def generated(root: Path, readme: str) -> tuple[str, list[str]]:
    """README text with every block that *root*'s results give, and the blocks' names."""
    import speed_table  # benchmarks/ is not a package: found through sys.path

    from pathbench.report.readme import (
        TEST_END,
        TEST_START,
        findings_block,
        run_time_text,
        splice,
        splice_job_counts,
        splice_run_time,
        test_time_text,
    )

    readme = splice_job_counts(readme, root)  # from the campaign files: checked by make test
    res, names = root / "results", ["job counts (campaigns/)"]
    folders = ("compare", "paper", "longitudinal", "identify", "robustness", "long_drive")
    reports = [res / f"{n}/report" for n in folders]
    if (reports[0] / "report.md").is_file() and (reports[1] / "report.md").is_file():
        readme = splice(readme, findings_block(*reports))
        names.append("findings (results/*/report)")
    run = res / "run.json"
    if run.is_file():  # make run's own duration (tools/run_time.py)
        text = run_time_text(json.loads(run.read_text(encoding="utf-8")))
        readme = splice_run_time(readme, text)
        names.append("make run time (results/run.json)")
    suite = res / "test.json"
    if suite.is_file():  # make test's own duration (tools/run_time.py --suite)
        text = test_time_text(json.loads(suite.read_text(encoding="utf-8")))
        readme = splice_run_time(readme, text, (TEST_START, TEST_END))
        names.append("make test time (results/test.json)")
    speed = speed_table.block_from(root)
    if speed is not None:  # the speed table, from make bench's results/bench.json
        readme = speed_table.splice(readme, speed)
        names.append("speed table (results/bench.json)")
    return readme, names


#: (figure under results/, its copy under docs/) for the README's figures
FIGURES = (
    ("compare/report/heatmap_tracking_test.png", "compare_tracking_test.png"),
    ("paper/report/cte_stanley.png", "paper_cte_stanley.png"),
    ("paper/report/summary_heatmap.png", "paper_summary_heatmap.png"),
    ("robustness/report/robustness.png", "robustness.png"),
)


def _figures(root: Path) -> None:
    """Copy the README's figures from make run's results into docs/."""
    import pandas as pd

    from pathbench.report.plots import save
    from pathbench.report.plots_analysis import delay_maps

    for src, dest in FIGURES:  # each README figure from the report that draws it
        fig = root / "results" / src
        if fig.is_file():
            (root / "docs" / dest).write_bytes(fig.read_bytes())
    found = sorted((root / "results/analyze").glob("*/analyze.parquet"))
    maps = {p.parent.name: pd.read_parquet(p) for p in found}
    if maps:  # the stability maps of make run's pathbench analyze runs
        save(delay_maps(maps), root / "docs/analysis_delay_maps.png")


def _changed(old: str, new: str, names: list[str]) -> list[str]:
    """The names of the generated blocks whose text differs between *old* and *new*."""
    import speed_table

    from pathbench.report.readme import END, JOBS, RUN_END, RUN_START, START, TEST_END, TEST_START

    marks = {
        "findings": (START, END),
        "make run time": (RUN_START, RUN_END),
        "make test time": (TEST_START, TEST_END),
        "speed table": (speed_table.START, speed_table.END),
    }

    def cut(text: str, name: str) -> object:
        if name == "job counts":
            return JOBS.findall(text)
        a, b = marks[name]
        return text[text.index(a) : text.index(b)] if a in text and b in text else ""

    return [n for n in names if cut(old, n.split(" (")[0]) != cut(new, n.split(" (")[0])]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 on a difference")
    ap.add_argument("--root", type=Path, default=HERE, help="the checkout (README.md, results/)")
    args = ap.parse_args(argv)
    path = args.root / "README.md"
    old = path.read_text(encoding="utf-8")
    new, names = generated(args.root, old)
    if len(names) == 1:
        print(f"no results in {args.root / 'results'}: run make run (and make bench) first")
        if args.check:
            return 1
    if args.check:
        stale = _changed(old, new, names)
        if stale:
            print(
                f"{path} differs from this machine's results in: {'; '.join(stale)}."
                " Run make readme and commit the README."
            )
            return 1
        print(f"{path} agrees with this machine's results: {'; '.join(names)}")
        return 0
    path.write_text(new, encoding="utf-8")
    _figures(args.root)
    print(f"updated {path}: {'; '.join(names)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
