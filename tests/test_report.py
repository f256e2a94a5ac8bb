"""The report: figures that are real pictures, a self-contained HTML, partial folders."""

from __future__ import annotations

import base64
import re
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image as mpimg

from pathbench.campaign import load_campaign
from pathbench.errors import ConfigError
from pathbench.report.build import build_report
from pathbench.runner import run_campaign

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

    from pathbench.report import plots

    fig, axes = plots.new_figure(1, 2)
    stats = pd.DataFrame({"mean": [0.1, 0.3], "p99": [0.2, 0.9]}, index=["a", "b"])
    out = plots.compute_time(stats, ax=axes[0][1])
    assert out is fig and len(axes[0][1].patches) == 4 and not axes[0][0].patches
    assert plots.compute_time(stats) is not fig


def test_multi_panel_figures_draw_into_given_axes():
    import pandas as pd
    import pytest

    from pathbench.report import plots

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
    from pathbench.report import plots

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
