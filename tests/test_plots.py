"""Figures, read back through matplotlib's objects: labels, legends, where the markers are,
which way the colour maps run."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_rgba

from pathbench.courses import build_course
from pathbench.report import plots, plots_analysis
from pathbench.trace import Trace

#: the long-drive campaign's loop: 10 laps of 235 m, the long-drive layout
LOOP = ("stadium", {"straight": 70.4, "radius": 15.0, "laps": 10})


def _drive(path, amp: float, *, upto: float | None = None, status: str = "ok") -> Trace:
    """A run that weaves ``amp`` [m] about ``path`` (ending at ``upto`` [m], where it runs
    off, if given), sampled every 0.5 m."""
    smp = path.sample(0.5)
    if upto is not None:
        smp = {k: v[smp["s"] <= upto] for k, v in smp.items()}
    s = smp["s"]
    cte = amp * np.sin(s / 7.0)
    if upto is not None:
        cte = cte + 4.0 * np.exp((s - upto) / 5.0)
    x = smp["x"] - cte * np.sin(smp["heading"])
    y = smp["y"] + cte * np.cos(smp["heading"])
    n = len(s)
    meta = {"status": status}
    if upto is not None:
        meta["reason"] = f"cross-track error 5.01 m > 5 m at s = {upto + 0.3:.1f} m"
    return Trace({"t": s / 10.0, "s": s, "dist": s, "x": x, "y": y, "cte": cte,
                  "steer": np.zeros(n), "steer_cmd": np.zeros(n)}, meta)  # fmt: skip


def _luminance(rgba) -> float:
    r, g, b, _ = to_rgba(rgba)
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def _x_markers(fig) -> list:
    return [ln for ax in fig.axes for ln in ax.get_lines() if ln.get_marker() == "x"]


def _inside(line, pad_px: float = 0.0) -> bool:
    """Every marker of ``line``, its whole glyph, within its axes' box and limits."""
    ax = line.axes
    x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
    (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
    if not ((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)).all():
        return False
    box = ax.get_window_extent()
    half = line.get_markersize() * ax.figure.dpi / 72.0 / 2.0 + pad_px
    px = ax.transData.transform(np.column_stack([x, y]))
    lo, hi = px - half, px + half
    return bool(
        (lo[:, 0] >= box.x0 - 0.5).all()
        and (hi[:, 0] <= box.x1 + 0.5).all()
        and (lo[:, 1] >= box.y0 - 0.5).all()
        and (hi[:, 1] <= box.y1 + 0.5).all()
    )


@pytest.mark.parametrize("course", [("lane_change", {}), LOOP])
def test_every_axis_of_the_driven_path_figures_is_labelled_with_its_unit(course):
    """The overview, the cte panel and every zoom: x and y labels, each with a [unit]."""
    path = build_course(*course).path
    fig = plots.driven_paths(path, {"a": _drive(path, 0.2), "b": _drive(path, 0.1)})
    fig.canvas.draw()
    assert len(fig.axes) >= 2
    for ax in fig.axes:
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            assert re.search(r"\S.*\[[^\]]+\]", label), (ax.get_title(), label or "no label")


def _luminances(im) -> tuple[float, float]:
    """Luminance of the colour of the image's lowest and highest value."""
    lo, hi = np.nanmin(im.get_array()), np.nanmax(im.get_array())
    return _luminance(im.cmap(im.norm(lo))), _luminance(im.cmap(im.norm(hi)))


def test_every_heatmap_is_darker_where_better_and_says_so():
    """The report's heatmap (lower error better), the tuning heatmap (lower objective
    better) and the stability map (lower rho, higher damping better): the better end of
    each colour map is the darker, and the colour bar's label states it."""
    cols = pd.MultiIndex.from_tuples([("straight", 10.0), ("circle", 35.0)])
    heat = pd.DataFrame([[0.01, 0.2], [0.02, np.nan]], index=["pp", "st"], columns=cols)
    rows = [{"tracker.k": k, "tracker.kd": kd, "course": "c", "normalised": 1 + k + kd}
            for k in (0.5, 1.0, 2.0) for kd in (0.1, 1.0)]  # fmt: skip
    grid = pd.DataFrame([{"speed_kmh": v, "extra_steer_delay": d, "rho": 0.9 + v * d / 10,
                          "zeta": 1.0 - v * d / 10}
                         for v in (10.0, 30.0) for d in (0.0, 0.1)])  # fmt: skip
    figs = {"summary": (plots.summary_heatmap(heat), True),
            "tune": (plots.tune_heatmap(pd.DataFrame(rows), ["k", "kd"]), True),
            "rho": (plots_analysis.stability_map(grid, "extra_steer_delay"), True),
            "zeta": (plots_analysis.stability_map(grid, "extra_steer_delay", color="zeta"),
                     False)}  # fmt: skip
    for name, (fig, lower_better) in figs.items():
        ax = fig.axes[0]
        im = (ax.images or ax.collections)[0]
        low, high = _luminances(im)
        better, worse = (low, high) if lower_better else (high, low)
        assert better < worse - 0.3, name
        cbar = fig.axes[1]
        assert "darker = better" in cbar.get_ylabel(), (name, cbar.get_ylabel())
