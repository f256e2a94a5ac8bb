"""The report: figures that are real pictures, a self-contained HTML, partial folders."""

from __future__ import annotations

import base64
import re
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image as mpimg

from pathbench.campaign.schema import load_campaign
from pathbench.core.errors import ConfigError
from pathbench.execution.runner import run_campaign
from pathbench.report.build import build_report

HERE = Path(__file__).parent
ROOT = HERE.parent


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("smoke")
    run_campaign(load_campaign(ROOT / "campaigns" / "smoke.yaml"), out, workers=2)
    return out


def _is_real_png(path: Path) -> None:
    raw = path.read_bytes()
    assert raw[:8] == b"\x89PNG\r\n\x1a\n", path
    img = mpimg.imread(path)
    assert img.shape[0] > 200 and img.shape[1] > 300
    assert float(np.var(img[..., :3])) > 1e-3, f"{path} looks blank"


def test_report_on_smoke_results(smoke):
    rep = build_report(smoke)
    names = {p.stem for p in rep.figures}
    for trk in ("pure_pursuit", "stanley", "pid", "lqr", "mpc"):
        assert f"cte_{trk}" in names
    assert {"summary_heatmap", "compute_time"} <= names
    for p in rep.figures:
        _is_real_png(p)
    html = (smoke / "report" / "report.html").read_text()
    imgs = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    assert len(imgs) == len(rep.figures)  # every figure embedded: one self-contained file
    assert all(base64.b64decode(i)[:4] == b"\x89PNG" for i in imgs)
    assert "<table>" in html and "Findings" in html
    md = (smoke / "report" / "report.md").read_text()
    for p in rep.figures:
        assert f"]({p.name})" in md and (smoke / "report" / p.name).is_file()
    # findings name each cell's winner or tie, by the ranking's rule (the smoke runs start
    # 0.3 m off the path: recovery runs)
    assert re.search(r"- \S+ 20 km/h \(recovery\): (\*\*\w+\*\* leads by \d+ %|tie: )", md)


def test_report_with_failed_and_missing_jobs(tmp_path):
    plugin = HERE / "plugins" / "faulty.py"
    camp = tmp_path / "c.yaml"
    camp.write_text(f"""
plugins: [{plugin}]
courses: [lane_change]
speeds_kmh: [20, 30]
trackers: {{stanley: {{k: [1.0, 2.0]}}, raises: {{}}}}
""")
    c = load_campaign(camp)
    run_campaign(c, tmp_path / "r", workers=2, only={"speed_kmh": ["20"]})
    rep = build_report(tmp_path / "r", fmt="md")
    assert rep.failed == 1 and rep.missing == 3
    md = (tmp_path / "r" / "report" / "report.md").read_text()
    assert "3 jobs missing" in md and "1 failed" in md
    fails = md.split("## Runs that did not finish")[1]
    assert "RuntimeError" in fails and "| failed |" in fails
    assert not (tmp_path / "r" / "report" / "report.html").exists()


def test_report_errors(tmp_path):
    with pytest.raises(ConfigError, match=r"no metrics\.parquet"):
        build_report(tmp_path)


def _chromium() -> str | None:
    import shutil

    return shutil.which("chromium") or shutil.which("chromium-browser")


def test_report_html_renders_in_headless_chromium(smoke, tmp_path):
    """The self-contained report opens offline in a real browser, with every figure."""
    import subprocess

    browser = _chromium()
    if browser is None:
        pytest.skip(
            "chromium is not installed (make test installs Debian's chromium when run "
            "as root; install it with: apt-get install chromium)"
        )
    build_report(smoke, fmt="html")
    page = (smoke / "report" / "report.html").resolve()
    flags = [
        browser,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
    ]
    dom = subprocess.run(
        [*flags, "--enable-logging=stderr", "--dump-dom", page.as_uri()],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert dom.stdout.count("<img") == len(list((smoke / "report").glob("*.png")))
    assert "Uncaught" not in dom.stderr and "ERROR:CONSOLE" not in dom.stderr
    shot = tmp_path / "shot.png"
    subprocess.run(
        [*flags, "--window-size=1200,1600", f"--screenshot={shot}", page.as_uri()],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    _is_real_png(shot)


def test_report_longitudinal_section(tmp_path):
    run_campaign(load_campaign(ROOT / "campaigns" / "longitudinal.yaml"), tmp_path, workers=2)
    rep = build_report(tmp_path, fmt="md")
    png = tmp_path / "report" / "speed_response.png"
    assert png in rep.figures
    _is_real_png(png)
    md = (tmp_path / "report" / "report.md").read_text()
    assert "## Speed control: step response" in md
    assert "## Speed control: settling time [s] under each plant change" in md
    assert "| 5 % grade |" in md and "| drive force ×0.7 |" in md
    gains = tmp_path / "report" / "adaptive_gains.png"  # the adaptive gains against time
    assert gains in rep.figures
    _is_real_png(gains)
    assert "## Adaptive gains: bounds and time at a bound" in md
    # +180 kg: the PID matched to the paper's rule changes least; the bounded adaptive PID,
    # the PID at its bounds and the PID matched to it alike
    assert "+180 kg changes the settling time least with **pid_matched_paper**" in md
    assert "adaptive_pid: +0.64 s" in md and "pid_at_bound: +0.64 s" in md
    assert "pid_matched: +0.66 s" in md
    assert "## Ranking" not in md  # one tracker: no tracker ranking


def test_single_axes_figures_draw_into_a_given_axes():
    """Figure functions take ax=None (a new figure) or an axes to draw into."""
    import pandas as pd

    from pathbench.plots import runs as plots

    fig, axes = plots.new_figure(1, 2)
    stats = pd.DataFrame({"mean": [0.1, 0.3], "p99": [0.2, 0.9]}, index=["a", "b"])
    out = plots.compute_time(stats, ax=axes[0][1])
    assert out is fig and len(axes[0][1].patches) == 4 and not axes[0][0].patches
    assert plots.compute_time(stats) is not fig


def test_multi_panel_figures_draw_into_given_axes():
    import pandas as pd
    import pytest

    from pathbench.plots import runs as plots

    fig, axes = plots.new_figure(2, 2)
    curves = {"plant.x": pd.DataFrame({"a": [1.0, 2.0]}, index=[0.0, 1.0]),
              "plant.y": pd.DataFrame({"a": [1.0, np.inf]}, index=[0.0, 1.0])}  # fmt: skip
    out = plots.degradation(curves, axes=[axes[1][0], axes[1][1]])
    assert out is fig and axes[1][0].lines and not axes[0][0].lines
    with pytest.raises(ValueError, match="expected 1 × 2 axes, got 1"):
        plots.degradation(curves, axes=[axes[0][0]])


def test_a_section_is_one_registration():
    """A section registered from outside the package appears in the report, in order."""
    from pathbench.report.section import SECTIONS, ordered, section

    @section("test_probe", order=15)
    def probe(ctx, doc):
        """Says how many jobs."""
        doc.text(f"## Probe\n\n{len(ctx.df)} rows\n")

    names = [s.name for s in ordered()]
    assert names.index("overview") < names.index("test_probe") < names.index("paper_figures")
    assert SECTIONS.get("test_probe").description == "Says how many jobs."


def test_the_driven_path_figure_names_the_trackers_that_never_finished(tmp_path, monkeypatch):
    """At the highest speed one tracker diverges (its trace kept) and one raises (no trace):
    the driven-path figure draws the first up to where it diverged and names both, with
    where and how, beside the tracker that finished."""
    from pathbench.plots import runs as plots

    camp = tmp_path / "c.yaml"
    camp.write_text(f"plugins: [{HERE / 'plugins' / 'faulty.py'}]\ncourses: [lane_change]\n"
                    "speeds_kmh: [35]\ntrackers: {pure_pursuit: {}, pid: {kp: 20.0}, "
                    "raises: {after_s: 0.2}}\n")  # fmt: skip
    run_campaign(load_campaign(camp), tmp_path / "r", workers=1)
    drawn, real = [], plots.driven_paths

    def keep(*args, **kwargs):
        drawn.append(real(*args, **kwargs))
        return drawn[-1]

    monkeypatch.setattr(plots, "driven_paths", keep)
    rep = build_report(tmp_path / "r", fmt="md")
    assert "path_lane_change" in {p.stem for p in rep.figures}
    (fig,) = drawn
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "pure_pursuit" in texts
    pid = [t for t in texts if t.startswith("pid (diverged at s = ")]
    assert len(pid) == 1 and pid[0].endswith(" m)"), texts
    assert "raises (failed, not drawn)" in texts, texts
    line = next(ln for ln in fig.axes[0].get_lines() if ln.get_label() == pid[0])
    assert len(line.get_xdata()) > 10 and line.get_marker() == "X"


# --- issue 27: what the reader sees ---------------------------------------------------------


def _doc(tmp_path):
    from pathbench.report.document import Document

    return Document(tmp_path)


def test_failures_show_the_gains_a_tuned_run_used():
    """A tracker run at one (tuned) gain setting: its failed run shows those gains, not
    "default"; a swept tracker shows the gains it was swept over."""
    import pandas as pd

    from pathbench.report.sections.failures import failure_table

    df = pd.DataFrame({
        "id": ["a", "b", "c", "d"], "course": ["arc"] * 4, "speed_kmh": [35.0] * 4,
        "tracker": ["pid", "pid", "stanley", "stanley"],
        "tracker.kp": [0.1549, 0.1549, None, None], "tracker.kd": [0.02, 0.02, None, None],
        "tracker.k": [None, None, 1.0, 3.0], "tracker.k_soft": [None, None, 1.0, 1.0],
        "status": ["diverged", "ok", "ok", "diverged"], "reason": ["cte > 5 m", "", "", "x"],
    })  # fmt: skip
    tbl = failure_table(df, df[df["status"] != "ok"])
    assert tbl.loc["a", "gains"] == "kp=0.1549, kd=0.02"
    assert tbl.loc["d", "gains"] == "k=3"
    assert tbl.loc["a", "speed_kmh"] == "35"
    # a study names its tuned gains: those are shown (the others are the tracker's defaults)
    tbl = failure_table(df, df[df["status"] != "ok"], tuned={"pid": ["kp"]})
    assert tbl.loc["a", "gains"] == "kp=0.1549" and tbl.loc["d", "gains"] == "k=3"


def test_long_drive_judges_only_the_speeds_its_course_was_run_at(tmp_path):
    """A study drives the long road at 50 km/h only, its other courses at 10–35 km/h: the
    road's table has the 50 km/h columns alone and no tracker is "lost (not run)"."""
    from types import SimpleNamespace

    import pandas as pd

    from pathbench.model.courses import build_course
    from pathbench.report.sections.long_drives import long_drives

    rows = []
    for trk, rms in (("lqr", 0.01), ("pid", 0.2)):
        for course, v in (("short", 10.0), ("short", 35.0), ("road", 50.0)):
            rows.append({"id": f"{trk}{course}{v}", "course": course, "speed_kmh": v,
                         "tracker": trk, "status": "ok", "reason": "", "rms_cte": rms,
                         "min_margin_to_edge": 1.0, "course_time": 120.0})  # fmt: skip
    lat = pd.DataFrame(rows)
    paths = {"short": build_course("straight").path,
             "road": build_course("straight", {"length": 1500.0}).path}  # fmt: skip
    ctx = SimpleNamespace(lateral=lat, courses=["short", "road"], speeds=[10.0, 35.0, 50.0],
                          findings=[], course_path=lambda i: paths[lat.set_index("id").at[
                              i, "course"]])  # fmt: skip
    doc = _doc(tmp_path)
    long_drives(ctx, doc)
    md = doc.markdown()
    assert "## Long drive: road" in md and "short" not in md.split("## Long drive: road")[1]
    assert "50 km/h: rms_cte [m]" in md
    assert "10 km/h" not in md and "35 km/h" not in md and "not run" not in md
    (finding,) = ctx.findings
    assert "not run" not in finding and "every tracker finishes at every speed" in finding


def test_html_renders_the_markdown_it_is_given(tmp_path):
    """Inline code, bold, emphasis and links become HTML (no raw backticks or asterisks),
    bullets a list, in paragraphs, list items and table cells alike; ``_`` in a name stays."""
    import pandas as pd

    doc = _doc(tmp_path)
    doc.text("# title\n\nPerturbation axes: `variant`: nominal, soft. A **bold** claim,\n"
             "an *aside* and [the rows](rows.md).\n")  # fmt: skip
    doc.text("## Findings\n\n- **pure_pursuit** leads at `35` km/h\n- a tie\n")
    doc.table("Cells", pd.DataFrame({"who": ["**lqr**", "`q1` 3"]}, index=["a", "b"]))
    page = doc.html("t")
    body = page.split("<body>")[1]
    assert "<code>variant</code>" in body and "<strong>bold</strong>" in body
    assert "<em>aside</em>" in body and '<a href="rows.md">the rows</a>' in body
    assert "`" not in body and "**" not in body
    one = "<p>Perturbation axes: <code>variant</code>: nominal, soft. A <strong>bold</strong>"
    assert one + " claim, an <em>aside</em>" in body  # one paragraph of two lines
    assert ("<ul><li><strong>pure_pursuit</strong> leads at <code>35</code> km/h</li>"
            "<li>a tie</li></ul>") in body  # fmt: skip
    assert "<td><strong>lqr</strong></td>" in body and "<td><code>q1</code> 3</td>" in body


def test_overview_names_each_value_of_a_perturbation_axis_once(tmp_path):
    from types import SimpleNamespace

    import pandas as pd

    from pathbench.report.sections.overview import axis_values, overview

    df = pd.DataFrame({"status": ["ok"] * 3, "variant": ["Cα x0.9", "nominal", "Cα x0.9"],
                       "plant.mass_delta_kg": [150.0, 0.0, 0.0]})  # fmt: skip
    ctx = SimpleNamespace(df=df, manifest={"campaign": "c"}, missing=0, failed=0,
                          res=SimpleNamespace(root=tmp_path), perturbed=["variant"])  # fmt: skip
    doc = _doc(tmp_path)
    overview(ctx, doc)
    md = doc.markdown()
    assert "Perturbation axes: `variant`: nominal, Cα x0.9." in md
    assert "nominal nominal" not in md
    assert axis_values(df, "plant.mass_delta_kg") == "0 (nominal), 150"


def test_compute_time_shows_the_first_call_apart(tmp_path):
    """The first call (warm-up) has its own column, and the table says what mean and p99
    cover; a folder written before ctrl_ms_first says that its mean includes it."""
    from types import SimpleNamespace

    import pandas as pd

    from pathbench.report.sections.compute_time import compute_time

    lat = pd.DataFrame({"tracker": ["lqr", "lqr", "pid"], "status": ["ok"] * 3,
                        "ctrl_ms_mean": [0.03, 0.05, 0.01], "ctrl_ms_p99": [0.04, 0.06, 0.02],
                        "ctrl_ms_first": [4.0, 6.0, 0.2]})  # fmt: skip
    doc = _doc(tmp_path)
    compute_time(SimpleNamespace(lateral=lat), doc)
    md = doc.markdown()
    assert "| tracker | mean | p99 | first call |" in md
    assert "| lqr | 0.040 | 0.050 | 5.000 |" in md and "calls after the first" in md
    assert "above the p99" not in md
    lat.loc[2, "ctrl_ms_mean"] = 0.03  # pid: a few slow calls lift its mean above its p99
    odd = _doc(tmp_path)
    compute_time(SimpleNamespace(lateral=lat), odd)
    assert "For pid the mean lies above the p99: under 1 % of the calls" in odd.markdown()
    old = _doc(tmp_path / "old")
    (tmp_path / "old").mkdir()
    compute_time(SimpleNamespace(lateral=lat.drop(columns="ctrl_ms_first")), old)
    md = old.markdown()
    assert "| tracker | mean | p99 |\n" in md and "the first (the warm-up) included" in md


def test_the_document_has_contents_and_folds_long_tables(tmp_path):
    """A table of contents whose links are the headings' anchors (in report.md and
    report.html alike); a 100-row table folded: ten rows and a link in report.md, the whole
    table in the linked file and in a <details> of report.html."""
    import pandas as pd

    from pathbench.report.document import FOLD_HEAD

    doc = _doc(tmp_path)
    doc.text("# pathbench report: x\n\n3 jobs.\n")
    doc.position = 30
    doc.text("## Ranking, tracking: rms_cte [m]\n\nText.\n")
    doc.table("### rms_cte per cell (tracking)", pd.DataFrame({"v": [1.0]}, index=["a"]))
    big = pd.DataFrame({"speed [km/h]": np.repeat([10.0, 35.0], 50), "rho": np.arange(100.0)})
    doc.table("Linear analysis: every operating point", big.set_index(pd.Index(["lqr"] * 100)))
    doc.table("Linear analysis: every operating point", big.iloc[:45])  # the same heading
    files = doc.write("both", "x")
    md = (tmp_path / "report.md").read_text()
    toc = md.split("**Contents**")[1].split("## ")[0]
    assert md.index("3 jobs.") < md.index("**Contents**") < md.index("## Ranking")
    assert "- [Ranking, tracking: rms_cte \\[m\\]](#ranking-tracking-rms_cte-m)" in toc
    assert "(#linear-analysis-every-operating-point)" in toc
    assert "(#linear-analysis-every-operating-point-1)" in toc
    assert "per cell" not in toc  # a ### heading is under its section's
    fold = md.split("## Linear analysis: every operating point")[1]
    assert fold.count("| lqr |") == FOLD_HEAD and "| lqr | 10 | 0.000 |" in fold
    link = "table-linear-analysis-every-operating-point.md"
    assert f"*The first {FOLD_HEAD} of 100 rows; all of them: [{link}]({link}).*" in fold
    full = (tmp_path / link).read_text()
    assert full.count("| lqr |") == 100 and "| lqr | 35 | 99.000 |" in full
    assert tmp_path / link in files and (tmp_path / link.replace(".md", "-1.md")).is_file()
    page = (tmp_path / "report.html").read_text()
    assert page.count("<details>") == 2 and "<summary>100 rows" in page
    assert page.count("<td>lqr</td>") == 100
    for anchor in re.findall(r'href="#([^"]+)"', page):
        assert f'id="{anchor}"' in page, anchor


def test_sections_are_shown_rankings_and_findings_first(tmp_path):
    """The findings run after every section (they gather what the others found) but are
    shown after the rankings and before the figures of every run and the metric tables."""
    from pathbench.report.section import SECTIONS, ordered

    at = {s.name: s.shown_at for s in ordered()}
    assert at["ranking"] < at["findings"] < at["claims"] < at["metric_tables"]
    assert at["findings"] < at["paper_figures"] and at["findings"] < at["driven_paths"]
    assert SECTIONS.get("findings").order > SECTIONS.get("gain_findings").order
    doc = _doc(tmp_path)
    doc.position = 10
    doc.text("# head\n")
    doc.position = 90
    doc.text("## late, shown early\n")
    doc.position = 50
    doc.text("## middle\n")
    md = doc.markdown()
    assert md.index("# head") < md.index("## middle") < md.index("## late, shown early")
    doc.blocks[1].at = 20
    md = doc.markdown()
    assert md.index("## late, shown early") < md.index("## middle")


def test_speeds_print_as_the_numbers_they_are():
    import pandas as pd

    from pathbench.report.document import md_table

    tbl = pd.DataFrame({"speed [km/h]": [35.0, 12.5], "speed_kmh": [10.0, 20.0],
                        "rms_cte": [0.1, 0.25]}, index=pd.Index([0.9, 1.0], name="x"))  # fmt: skip
    lines = md_table(tbl).splitlines()
    assert lines[2] == "| 0.9 | 35 | 10 | 0.100 |" and lines[3] == "| 1 | 12.5 | 20 | 0.250 |"


def test_smoke_report_reads_in_order(smoke, tmp_path):
    """On a real campaign: rankings and findings come before the figures of every run, the
    contents list the sections, and no paragraph starts in lower case (the linear
    analysis' used to)."""
    build_report(smoke, out=tmp_path, fmt="md")
    md = (tmp_path / "report.md").read_text()
    assert md.index("## Ranking") < md.index("## Findings") < md.index("](cte_pure_pursuit.png)")
    toc = md.split("**Contents**")[1].split("\n## ")[0]
    assert "- [Findings (computed from the numbers)](#findings-computed-from-the-numbers)" in toc
    assert "## Linear analysis against the runs\n\nThe linear closed loop" in md
    lower = [ln for ln in md.splitlines() if ln[:1].isalpha() and ln[:1].islower()]
    assert lower == []
