"""Figures: one function per figure, ``fn(data, ...) -> Figure``, headless (Agg).

Every axis carries its unit. The style lives in :data:`STYLE` and
:func:`new_figure`; change it there.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from pathbench.path import Path
from pathbench.trace import Trace

STYLE: dict[str, Any] = {
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.3,
    "figure.dpi": 110,
    "savefig.dpi": 130,
    "savefig.bbox": "tight",
}
PATH_STYLE = {"color": "0.55", "lw": 3.0, "alpha": 0.45, "label": "reference path"}


def new_figure(
    nrows: int = 1, ncols: int = 1, *, size: tuple[float, float] | None = None, **kwargs: Any
) -> tuple[Figure, Any]:
    """A figure with pathbench's style (does not touch global pyplot state)."""
    with plt.rc_context(STYLE):
        fig = Figure(figsize=size or (3.4 * ncols, 2.6 * nrows), layout="constrained")
        axes = fig.subplots(nrows, ncols, squeeze=False, **kwargs)
    return fig, axes


def save(fig: Figure, dest: Any) -> None:
    """Save a figure as PNG with the house style."""
    with plt.rc_context(STYLE):
        fig.savefig(dest)


def job_figure(trace: Trace, path: Path | None = None, title: str = "") -> Figure:
    """One run: driven line over the path, cte and steering vs distance travelled."""
    with plt.rc_context(STYLE):
        fig = Figure(figsize=(10, 4.2), layout="constrained")
        gs = fig.add_gridspec(2, 2, width_ratios=(1.1, 1.4))
        ax_xy = fig.add_subplot(gs[:, 0])
        ax_e = fig.add_subplot(gs[0, 1])
        ax_d = fig.add_subplot(gs[1, 1], sharex=ax_e)
        if path is not None:
            smp = path.sample(0.25)
            ax_xy.plot(smp["x"], smp["y"], **PATH_STYLE)
        ax_xy.plot(trace["x"], trace["y"], color="C0", lw=1.2, label="driven (CG)")
        if len(trace):
            ax_xy.plot(trace["x"][0], trace["y"][0], "o", color="C2", ms=4, label="start")
        ax_xy.set_aspect("equal", adjustable="datalim")
        ax_xy.set_xlabel("x [m]")
        ax_xy.set_ylabel("y [m]")
        ax_xy.legend(loc="best")
        ax_e.plot(trace["dist"], trace["cte"] * 100.0, color="C0")
        ax_e.axhline(0.0, color="0.3", lw=0.8)
        ax_e.set_ylabel("cross-track error [cm]")
        ax_d.plot(
            trace["dist"], np.degrees(trace["steer_cmd"]), color="C1", lw=1.0, label="command"
        )
        ax_d.plot(trace["dist"], np.degrees(trace["steer"]), color="C0", label="actual")
        ax_d.set_ylabel("road-wheel angle [deg]")
        ax_d.set_xlabel("distance travelled [m]")
        ax_d.legend(loc="best")
        status = trace.meta.get("status")
        if title or status:
            fig.suptitle(f"{title}  [{status}]" if status else title)
    return fig


def cte_grid(
    runs: Mapping[tuple[str, float], Mapping[str, Trace]],
    courses: Sequence[str],
    speeds_kmh: Sequence[float],
    *,
    title: str = "",
) -> Figure:
    """The paper's figure: courses (rows) × speeds (columns), cte vs distance.

    Parameters
    ----------
    runs
        ``(course, speed_kmh) -> {label: trace}``; one line per label.
    courses, speeds_kmh
        Row and column order.
    """
    fig, axes = new_figure(
        len(courses), len(speeds_kmh), size=(3.3 * len(speeds_kmh), 2.1 * len(courses))
    )
    labels: list[str] = []
    for i, course in enumerate(courses):
        for j, kmh in enumerate(speeds_kmh):
            ax = axes[i][j]
            for n, (label, tr) in enumerate(runs.get((course, kmh), {}).items()):
                if label not in labels:
                    labels.append(label)
                c = f"C{labels.index(label) % 10}"
                ls = "-" if tr.meta.get("status") == "ok" else ":"
                ax.plot(
                    tr["dist"], tr["cte"] * 100.0, color=c, ls=ls, label=label, zorder=3 - 0.01 * n
                )
            ax.axhline(0.0, color="0.3", lw=0.6)
            if i == 0:
                ax.set_title(f"{kmh:g} km/h")
            if j == 0:
                ax.set_ylabel(f"{course}\ncte [cm]")
            if i == len(courses) - 1:
                ax.set_xlabel("distance travelled [m]")
    handles, names = axes[0][0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, names, loc="outside lower center", ncols=min(len(names), 6))
    if title:
        fig.suptitle(title)
    return fig
