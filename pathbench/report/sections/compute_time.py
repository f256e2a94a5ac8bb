"""Controller compute time per control step."""

from __future__ import annotations

from pathbench.report import plots
from pathbench.report.section import section


@section("compute_time", order=60)
def compute_time(ctx, doc) -> None:
    """Each tracker's median over jobs of the per-job mean and p99 controller time."""
    ok = ctx.lateral[ctx.lateral["status"] == "ok"]
    if not len(ok) or "ctrl_ms_mean" not in ok:
        return
    ct = ok.groupby("tracker").agg(mean=("ctrl_ms_mean", "median"), p99=("ctrl_ms_p99", "median"))
    ct.index.name = "tracker"
    doc.figure(
        "compute_time",
        plots.compute_time(ct, title="controller compute time per step"),
        "controller compute time per step",
    )
    doc.table("Compute time per control step [ms] (each job's mean and p99, median over jobs)", ct)
