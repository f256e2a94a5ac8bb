"""What it costs to extend pathbench: a tracker, a course, a metric and a report section,
each written once in a plugin file of the user's own folder, appear in a campaign, its
results and its report — and no file of the package changes."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pandas as pd

from pathbench.campaign.schema import load_campaign
from pathbench.execution.runner import run_campaign
from pathbench.report.build import build_report

PKG = Path(__file__).parent.parent / "pathbench"

PLUGIN = '''
import math
from dataclasses import dataclass, field

from pathbench.model.courses import COURSES
from pathbench.sim.metrics import metric
from pathbench.model.path import Path
from pathbench.report.section import section
from pathbench.control.trackers.base import TRACKERS, Tracker


@TRACKERS.register("heading_p")
class HeadingP(Tracker):
    """Steers against the heading error and the cross-track error of the CG."""

    @dataclass(frozen=True)
    class Params:
        k: float = field(default=1.0, metadata={"doc": "cross-track gain", "unit": "rad/m"})

    def steer(self, obs, path):
        ref = self.project(obs.x, obs.y, path)
        e_psi = math.remainder(obs.yaw - ref.heading, 2 * math.pi)
        feedforward = math.atan(self.vehicle.wheelbase * ref.curvature)
        return -self.params.k * ref.cte - 1.5 * e_psi + feedforward


@COURSES.register("dogleg")
class Dogleg:
    """A straight, a 90 degree left arc, a straight."""

    @dataclass(frozen=True)
    class Params:
        radius: float = field(default=25.0, metadata={"doc": "arc radius", "unit": "m"})

    @staticmethod
    def build(p):
        return Path.from_segments([("line", 30.0), ("arc", math.pi / 2 * p.radius, 1 / p.radius),
                                   ("line", 30.0)])


@metric("max_steer_cmd", "rad", "largest absolute commanded road-wheel angle", group="effort")
def _max_steer_cmd(tr, ctx):
    return float(abs(tr["steer_cmd"]).max())


@section("plugin_section", order=55)
def plugin_section(ctx, doc):
    """The largest steering command per tracker."""
    tbl = ctx.df.groupby("tracker")[["max_steer_cmd"]].max()
    doc.table("Largest steering command (plugin section)", tbl)
'''

CAMPAIGN = """\
name: extended
plugins: [my_plugin.py]
sim: {initial_offset: 0.3}
courses: [{kind: dogleg, radius: [20, 30]}]
speeds_kmh: [15]
trackers:
  heading_p: {k: [0.3, 0.5]}
  stanley: {}
"""


def _package_digest() -> str:
    h = hashlib.sha256()
    for f in sorted(PKG.rglob("*.py")):
        h.update(f.read_bytes())
    return h.hexdigest()


def test_a_tracker_course_metric_and_section_from_one_plugin_file(tmp_path):
    before = _package_digest()
    (tmp_path / "my_plugin.py").write_text(PLUGIN)
    (tmp_path / "campaign.yaml").write_text(CAMPAIGN)
    camp = load_campaign(tmp_path / "campaign.yaml")
    assert len(camp) == 2 * (2 + 1)  # two radii × (two heading_p gains + stanley)
    assert camp.units["tracker.k"] == "rad/m (heading_p), 1/s (stanley)"
    # worker processes get the plugin as source, like a Dask worker would
    summary = run_campaign(camp, tmp_path / "results", workers=2)
    assert summary.counts["ok"] == len(camp), summary.failures
    df = pd.read_parquet(tmp_path / "results" / "metrics.parquet")
    assert set(df["tracker"]) == {"heading_p", "stanley"}
    assert set(df["course"]) == {"dogleg(radius=20)", "dogleg(radius=30)"}
    # the plugin's metric is a column of every run, computed in the workers
    assert (df["max_steer_cmd"] > 0).all() and (df["max_steer_cmd"] < 0.7).all()
    rep = build_report(tmp_path / "results", fmt="md")
    md = (rep.out / "report.md").read_text()
    section = md.split("## Largest steering command (plugin section)")[1].split("##")[0]
    assert "| heading_p |" in section and "| stanley |" in section
    assert "cte_heading_p.png" in md  # the paper's figure for the new tracker, too
    assert _package_digest() == before
