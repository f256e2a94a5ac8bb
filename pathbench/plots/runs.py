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
import matplotlib.ticker
import numpy as np
from matplotlib.figure import Figure

from pathbench.model.path import Path
from pathbench.sim.trace import Trace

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


#: the convention of every heatmap's colour bar: the better end of the scale is the darker
BETTER = "darker = better"


def score_cmap(lower_is_better: bool = True) -> Any:
    """The colour map of every heatmap: viridis, darker where better (at the low end when
    ``lower_is_better``, at the high end otherwise); cells without a value grey. Say so with
    :data:`BETTER` in the colour bar's label."""
    name = "viridis" if lower_is_better else "viridis_r"
    return matplotlib.colormaps[name].with_extremes(bad="0.85")


def new_figure(
    nrows: int = 1,
    ncols: int = 1,
    *,
    size: tuple[float, float] | None = None,
    axes: Any = None,
    **kwargs: Any,
) -> tuple[Figure, Any]:
    """A figure with pathbench's style (does not touch global pyplot state), or — when
    ``axes`` (``nrows × ncols`` of them, nested or flat) are given — those axes and their
    figure, so that a caller can place a pathbench figure inside its own."""
    if axes is not None:
        grid = np.asarray(axes, dtype=object)
        if grid.size != nrows * ncols:
            raise ValueError(f"expected {nrows} × {ncols} axes, got {grid.size}")
        grid = grid.reshape(nrows, ncols)
        return grid.flat[0].figure, grid
    with plt.rc_context(STYLE):
        fig = Figure(figsize=size or (3.4 * ncols, 2.6 * nrows), layout="constrained")
        axes = fig.subplots(nrows, ncols, squeeze=False, **kwargs)
    return fig, axes


def one_axes(ax: Any, size: tuple[float, float]) -> tuple[Figure, Any]:
    """The figure and axes to draw on: ``ax``'s own, or a new styled figure of ``size``."""
    if ax is not None:
        return ax.figure, ax
    fig, axes = new_figure(1, 1, size=size)
    return fig, axes[0][0]


def save(fig: Figure, dest: Any) -> None:
    """Save a figure as PNG with the house style, atomically: a full disk leaves no
    half-written PNG, and its error names the file."""
    import io
    import os

    buf = io.BytesIO()
    with plt.rc_context(STYLE):
        fig.savefig(buf, format=os.path.splitext(str(dest))[1].lstrip(".") or "png")
    tmp = f"{dest}.{os.getpid()}.tmp"
    try:
        with open(tmp, "wb") as f:
            f.write(buf.getbuffer())
        os.replace(tmp, dest)
    except OSError as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        exc.filename = exc.filename or str(dest)
        raise


def lost_strip(
    ax: Any,
    rows: Sequence[tuple[str, Any, Any]],
    *,
    names: bool = True,
    label: str = "",
) -> Any:
    """A strip above ``ax``, on its x axis, with one row per ``(name, colour, xs)``: a ×
    in the row's colour at each x where that run was lost (did not finish). Rows are named
    on the left (``names``) in their colours; ``label`` names the strip. Returns the strip's
    axes (None without rows)."""
    if not rows:
        return None
    with plt.rc_context(STYLE):
        height = 0.06 * len(rows) + 0.05
        strip = ax.inset_axes((0.0, 1.02, 1.0, height), sharex=ax)
        for i, (name, color, xs) in enumerate(rows):
            xs = np.asarray(xs, dtype=float)
            if not len(xs):  # a row kept empty, aligned with another panel's strip
                continue
            strip.plot(
                xs,
                np.full(len(xs), float(i)),
                "x",
                color=color,
                ms=6,
                mew=1.6,
                ls="none",
                label=name,
            )
        strip.set_ylim(len(rows) - 0.5, -0.5)  # the first row on top
        strip.set_yticks(range(len(rows)), [n for n, _, _ in rows] if names else [])
        for tick, (_, color, _) in zip(strip.get_yticklabels(), rows, strict=False):
            tick.set_color(color)
        strip.tick_params(axis="y", length=0, labelsize=7)
        strip.tick_params(axis="x", labelbottom=False)
        strip.grid(axis="y", visible=False)
        strip.set_facecolor("0.96")
        if label:
            strip.set_title(label, fontsize=8, loc="left")
    return strip


def settle(fig: Figure, passes: int = 2) -> None:
    """Lay ``fig`` out ``passes`` times before it is drawn (with a constrained layout; else
    nothing): a strip of :func:`lost_strip` is sized from its axes, which each pass moves,
    so the one pass of a save alone leaves a tall strip over the title above it."""
    engine = fig.get_layout_engine()
    with plt.rc_context(STYLE):
        for _ in range(passes if engine is not None else 0):
            engine.execute(fig)


def job_figure(trace: Trace, path: Path | None = None, title: str = "") -> Figure:
    """One run: driven line over the path (and its track edges), cte and steering vs
    distance travelled; on a long course the long-drive layout
    (:func:`pathbench.plots.track.long_job_figure`)."""
    from pathbench.plots import track as plots_track

    if path is not None and plots_track.is_long(path) and len(trace):
        return plots_track.long_job_figure(trace, path, title)
    with plt.rc_context(STYLE):
        fig = Figure(figsize=(10, 4.2), layout="constrained")
        gs = fig.add_gridspec(2, 2, width_ratios=(1.1, 1.4))
        ax_xy = fig.add_subplot(gs[:, 0])
        ax_e = fig.add_subplot(gs[0, 1])
        ax_d = fig.add_subplot(gs[1, 1], sharex=ax_e)
        if path is not None:
            plots_track.draw_path(ax_xy, path, ds=0.25)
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
        ax_d.set_ylabel("road-wheel angle [deg]")
        ax_d.set_xlabel("distance travelled [m]")
        if len(trace) and np.isfinite(trace["steer"]).any():
            ax_d.plot(
                trace["dist"], np.degrees(trace["steer_cmd"]), color="C1", lw=1.0, label="command"
            )
            ax_d.plot(trace["dist"], np.degrees(trace["steer"]), color="C0", label="actual")
            ax_d.legend(loc="best")
        else:  # a recorded drive without a steering column
            ax_d.text(
                0.5,
                0.5,
                "no steering angle recorded",
                transform=ax_d.transAxes,
                ha="center",
                va="center",
                color="0.4",
            )
        if "loc_err" in trace and np.nanmax(np.abs(trace["loc_err"]), initial=0.0) > 0:
            ax_l = ax_e.twinx()
            ax_l.plot(trace["dist"], trace["loc_err"] * 100.0, color="C3", lw=0.9, alpha=0.8)
            ax_l.set_ylabel("localisation error [cm]", color="C3")
            ax_l.grid(False)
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
    axes: Any = None,
) -> Figure:
    """The paper's figure: courses (rows) × speeds (columns), cte vs distance.

    Parameters
    ----------
    runs
        ``(course, speed_kmh) -> {label: trace}``; one line per label.
    courses, speeds_kmh
        Row and column order.
    """
    from pathbench.plots.track import distance_scale

    size = (3.3 * len(speeds_kmh), 2.1 * len(courses))
    fig, axes = new_figure(len(courses), len(speeds_kmh), size=size, axes=axes)
    labels: list[str] = []
    for i, course in enumerate(courses):
        longest = max(
            (
                float(np.nanmax(tr["dist"], initial=0.0))
                for kmh in speeds_kmh
                for tr in runs.get((course, kmh), {}).values()
                if len(tr)
            ),
            default=0.0,
        )
        scale, xlabel = distance_scale(longest)
        for j, kmh in enumerate(speeds_kmh):
            ax = axes[i][j]
            for n, (label, tr) in enumerate(runs.get((course, kmh), {}).items()):
                if label not in labels:
                    labels.append(label)
                c = f"C{labels.index(label) % 10}"
                ls = "-" if tr.meta.get("status") == "ok" else ":"
                ax.plot(
                    tr["dist"] / scale,
                    tr["cte"] * 100.0,
                    color=c,
                    ls=ls,
                    label=label,
                    zorder=3 - 0.01 * n,
                )
            ax.axhline(0.0, color="0.3", lw=0.6)
            # scale to the runs that finished; a diverged run runs off the panel, marked
            done = [
                tr
                for tr in runs.get((course, kmh), {}).values()
                if tr.meta.get("status") == "ok" and len(tr)
            ]
            if done and len(done) < len(runs.get((course, kmh), {})):
                lo = min(float(np.min(tr["cte"])) for tr in done) * 100.0
                hi = max(float(np.max(tr["cte"])) for tr in done) * 100.0
                pad = 0.15 * max(hi - lo, 1.0)
                ax.set_ylim(lo - pad, hi + pad)
                ax.text(
                    0.98,
                    0.04,
                    "dotted: diverged (off scale)",
                    transform=ax.transAxes,
                    ha="right",
                    va="bottom",
                    fontsize=6,
                    color="0.35",
                )
            if i == 0:
                ax.set_title(f"{kmh:g} km/h")
            if j == 0:
                ax.set_ylabel(f"{course}\ncte [cm]")
            if i == len(courses) - 1 or scale != 1.0:
                ax.set_xlabel(xlabel)
    handles, names = axes[0][0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, names, loc="outside lower center", ncols=min(len(names), 6))
    if title:
        fig.suptitle(title)
    return fig


def gain_label(row: Mapping[str, Any], gains: Sequence[str]) -> str:
    """``"k=0.5"`` or ``"kp=0.1, ki=0.03"`` from a metrics row and the swept gain columns."""
    parts = []
    for g in gains:
        v = row.get(f"tracker.{g}")
        parts.append(f"{g}={v:g}" if isinstance(v, float) else f"{g}={v}")
    return ", ".join(parts) if parts else "default"


def summary_heatmap(
    table: Any,
    *,
    title: str = "",
    ax: Any = None,
    label: str = "RMS cross-track error [cm]",
    scale: float = 100.0,
) -> Figure:
    """A metric per tracker (rows) × (course, speed) (columns), by default the RMS
    cross-track error in cm (``scale`` multiplies the table's SI values for ``label``).

    ``table`` is a DataFrame indexed by tracker with a (course, speed) column
    MultiIndex (each tracker at its best gain); NaN cells (no finished run) are grey.
    """
    data = np.asarray(table.to_numpy(dtype=float)) * scale
    fig, ax = one_axes(ax, (max(6.0, 0.55 * data.shape[1] + 2.5), 0.55 * data.shape[0] + 1.6))
    with plt.rc_context(STYLE):
        masked = np.ma.masked_invalid(data)
        im = ax.imshow(masked, aspect="auto", cmap=score_cmap())
        ax.set_yticks(range(len(table.index)), [str(i) for i in table.index])
        ax.set_xticks(
            range(len(table.columns)),
            [f"{c} {s:g} km/h" for c, s in table.columns],
            rotation=40,
            ha="right",
            fontsize=7,
        )
        ax.grid(False)
        for (i, j), v in np.ndenumerate(data):
            if np.isfinite(v):  # white on a dark cell, black on a light one
                r, g, b, _ = im.cmap(im.norm(v))
                ink = "white" if 0.2126 * r + 0.7152 * g + 0.0722 * b < 0.45 else "black"
                ax.text(j, i, f"{v:.1f}", ha="center", va="center", fontsize=7, color=ink)
        fig.colorbar(im, ax=ax, label=f"{label}\n({BETTER})")
        if title:
            ax.set_title(title)
    return fig


def driven_paths(
    path: Path,
    traces: Mapping[str, Trace],
    *,
    title: str = "",
    axes: Any = None,
    lost: Mapping[str, str] | None = None,
) -> Figure:
    """Driven CG paths over a course, one per label, with a zoom where the finished runs'
    error is largest; on a long course the long-drive layout
    (:func:`pathbench.plots.track.long_drive`).

    A run that did not finish (its trace's ``status``) is drawn up to where it was lost,
    × there, and its legend entry says where; ``lost`` names the runs lost without a trace
    (label → how and where, e.g. ``"diverged at s = 72 m"``): "not drawn" in the legend.
    """
    from pathbench.plots import track as pt

    if pt.is_long(path) and axes is None:
        return pt.long_drive(path, traces, title=title, lost=lost)
    fig, axes = new_figure(1, 2, size=(9.5, 4.0), axes=axes)
    ax, zoom = axes[0][0], axes[0][1]
    for n, a in enumerate((ax, zoom)):
        pt.draw_path(a, path, ds=0.25, label=n == 0)
    for n, (label, tr) in enumerate(traces.items()):
        pt.draw_run(ax, tr, f"C{n % 10}", pt.run_label(label, tr))
        pt.draw_run(zoom, tr, f"C{n % 10}", None)
    pt.name_undrawn(ax, lost)
    spots = pt.worst_spots(pt.finished(traces), 1)
    worst = spots[0] if spots else {"abs": 0.0, "x": 0.0, "y": 0.0}
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="best")
    half = max(3.0 * worst["abs"], 1.0)
    zoom.set_xlim(worst["x"] - half, worst["x"] + half)
    zoom.set_ylim(worst["y"] - half, worst["y"] + half)
    zoom.set_aspect("equal", adjustable="box")
    zoom.set_xlabel("x [m]")
    zoom.set_ylabel("y [m]")
    zoom.set_title(f"zoom where |cte| is largest ({worst['abs'] * 100:.1f} cm)")
    if title:
        fig.suptitle(title)
    return fig


def compute_time(stats: Any, *, title: str = "", ax: Any = None) -> Figure:
    """Controller compute time per step [ms] per tracker: ``mean`` and ``p99`` columns, and
    ``first call`` if ``stats`` has it (log scale)."""
    fig, ax = one_axes(ax, (5.5, 3.0))
    names = list(stats.index)
    x = np.arange(len(names))
    cols = [c for c in ("mean", "p99", "first call") if c in stats]
    w = 0.8 / len(cols)
    for i, c in enumerate(cols):
        ax.bar(x + (i - (len(cols) - 1) / 2) * w, stats[c], w, label=c)
    ax.set_xticks(x, names)
    ax.set_yscale("log")
    ax.set_ylabel("tracker call [ms]")
    ax.legend()
    if title:
        ax.set_title(title)
    return fig


def degradation(
    curves: Mapping[str, Any],
    *,
    units: Mapping[str, str] | None = None,
    metric: str = "rms_cte",
    title: str = "",
    axes: Any = None,
) -> Figure:
    """Median degradation (metric / nominal twin's) against each perturbation axis.

    ``curves`` maps an axis name to a table (rows: axis values, columns: trackers);
    values at which the median run was lost (``inf``) are crosses in a strip above the
    panel (:func:`lost_strip`), one row per tracker that lost any, in its colour.
    """
    n = len(curves)
    fig, axes = new_figure(1, n, size=(3.6 * n, 3.0), axes=axes)
    trackers = list(dict.fromkeys(c for t in curves.values() for c in t.columns))
    losers = [
        t
        for t in trackers
        if any(t in tb and np.isinf(tb[t].to_numpy(dtype=float)).any() for tb in curves.values())
    ]
    colour = {t: f"C{i % 10}" for i, t in enumerate(trackers)}  # one colour per tracker
    with plt.rc_context(STYLE):
        for k, (ax, (axis, table)) in enumerate(zip(axes[0], curves.items(), strict=True)):
            vals = np.asarray(table.to_numpy(dtype=float))
            finite = vals[np.isfinite(vals)]
            top = max(1.5, float(np.max(finite)) * 1.15) if len(finite) else 2.0
            labels = [str(v) for v in table.index]
            x = np.arange(len(labels))
            cols = list(table.columns)
            for j, trk in enumerate(cols):
                y = vals[:, j]
                ax.plot(
                    x,
                    np.where(np.isfinite(y), y, np.nan),
                    marker="o",
                    ms=4,
                    color=colour[trk],
                    label=trk,
                )
            lost = [
                (t, colour[t], x[np.isinf(vals[:, cols.index(t)])] if t in cols else x[:0])
                for t in losers
            ]
            lost_strip(ax, lost, names=k == 0, label="× = median run lost" if k == 0 else "")
            ax.set_yscale("log")
            lo = min(0.8, float(np.min(finite)) * 0.9) if len(finite) else 0.8
            ax.set_ylim(lo, top)
            ticks = [t for t in (0.5, 0.8, 1, 1.5, 2, 3, 5, 10, 20, 50, 100) if lo <= t <= top]
            ax.set_yticks(ticks, [f"{t:g}" for t in ticks])
            ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            ax.axhline(1.0, color="0.4", lw=0.8, ls="--")
            ax.set_xticks(x, labels)
            ax.set_xlim(-0.4, len(labels) - 0.6)
            unit = (units or {}).get(axis, "")
            ax.set_xlabel(f"{axis} [{unit}]" if unit else axis)
            ax.set_ylabel(f"{metric} / nominal [-]")
        handles = {
            h.get_label(): h for ax in axes[0] for h in ax.get_lines() if h.get_label() in colour
        }
        fig.legend(
            list(handles.values()),
            list(handles),
            loc="outside lower center",
            ncols=min(len(handles), 6),
        )
        fig.suptitle(title or f"degradation of {metric}")
    if losers:
        settle(fig)
    return fig
