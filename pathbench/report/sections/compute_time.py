"""Controller compute time per control step: the steady calls and the first one."""

from __future__ import annotations

from pathbench.plots import runs as plots
from pathbench.report.section import section


@section("compute_time", order=60)
def compute_time(ctx, doc) -> None:
    """Each tracker's median over jobs of the per-job mean and p99 of the controller calls
    after the first, and of the first call (the warm-up) on its own."""
    ok = ctx.lateral[ctx.lateral["status"] == "ok"]
    if not len(ok) or "ctrl_ms_mean" not in ok:
        return
    agg = {"mean": ("ctrl_ms_mean", "median"), "p99": ("ctrl_ms_p99", "median")}
    first = "ctrl_ms_first" in ok and bool(ok["ctrl_ms_first"].notna().any())
    if first:
        agg["first call"] = ("ctrl_ms_first", "median")
        intro = (
            "Each job's mean and 99th percentile of its controller calls after the "
            "first, and its first call on its own (the warm-up: caches filled, a first "
            "solve); each the median over the finished jobs."
        )
    else:
        intro = (
            "Each job's mean and 99th percentile of all its controller calls, the first "
            "(the warm-up) included, median over the finished jobs: this folder was "
            "written before the first call was measured on its own, so a mean above "
            "the p99 is that one call's doing (run the campaign again to separate "
            "it)."
        )
    ct = ok.groupby("tracker").agg(**agg)
    ct.index.name = "tracker"
    odd = [str(t) for t in ct.index[ct["mean"] > ct["p99"]]]
    if odd:  # a handful of slow calls lift the mean, not the p99
        intro += (
            f" For {', '.join(odd)} the mean lies above the p99: under 1 % of the calls "
            "took far longer than the others (a cache filled later in the run, such as "
            "LQR's gain for a new speed band, or the process preempted on a busy "
            "machine), so the p99 is the better figure of a typical call."
        )
    doc.table("Compute time per control step [ms]", ct, intro)
    doc.figure(
        "compute_time",
        plots.compute_time(ct, title="controller compute time per step"),
        "controller compute time per step" + (" (the first call apart)" if first else ""),
    )
