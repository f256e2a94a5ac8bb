"""Figures of long drives and tracks: the track edges, an overview with the worst segments
zoomed, the cross-track error against distance in km with the laps marked.

A course counts as long from :data:`LONG` metres (or from two laps): on it a plain x–y plot
of the whole drive shows nothing but the centre line, so these figures add what a reader
needs — where the run was worst, and what happened there.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from pathbench.model.path import Path
from pathbench.plots.runs import PATH_STYLE, STYLE
from pathbench.sim.trace import Trace

#: a course at least this long [m] gets the long-drive layout
LONG = 1000.0
EDGE_STYLE = {"color": "0.25", "lw": 0.8, "ls": "-", "alpha": 0.8}


def is_long(path: Path) -> bool:
    """Whether ``path`` gets the long-drive layout (≥ :data:`LONG` m or several laps)."""
    return path.length >= LONG or path.laps > 1


def distance_scale(length: float) -> tuple[float, str]:
    """``(divisor, axis label)`` for distance travelled: km from :data:`LONG` metres."""
    if length >= LONG:
        return 1000.0, "distance travelled [km]"
    return 1.0, "distance travelled [m]"


def draw_path(ax: Any, path: Path, *, ds: float = 0.5, label: bool = True) -> None:
    """The reference path (one lap) and, where the course has widths, its track edges."""
    smp = path.sample(ds, one_lap=True)
    style = dict(PATH_STYLE) if label else {k: v for k, v in PATH_STYLE.items() if k != "label"}
    ax.plot(smp["x"], smp["y"], **style)
    w = path.widths(smp["s"])
    if w is None:
        return
    nx, ny = -np.sin(smp["heading"]), np.cos(smp["heading"])
    left, right = w
    ax.plot(
        smp["x"] + left * nx,
        smp["y"] + left * ny,
        **EDGE_STYLE,
        label="track edges" if label else None,
    )
    ax.plot(smp["x"] - right * nx, smp["y"] - right * ny, **EDGE_STYLE)


def where_lost(status: str, reason: Any = "", s_end: float | None = None) -> str:
    """How and where a run that did not finish ended, for a legend: ``"diverged at s =
    812 m"`` (``s`` from the run's ``reason``, else ``s_end`` [m]; km from 1000 m)."""
    m = re.search(r"at s = ([-\d.]+) m", str(reason or ""))
    s = float(m.group(1)) if m else s_end
    if s is None or not np.isfinite(s):
        return str(status)
    return f"{status} at s = " + (f"{s / 1000:.2f} km" if s >= 1000 else f"{s:.0f} m")


def is_lost(trace: Trace) -> bool:
    """Whether the run did not finish (its ``status`` is set and not ``ok``)."""
    return trace.meta.get("status", "ok") != "ok"


def run_label(label: str, trace: Trace) -> str:
    """The legend entry of a drawn run: its label, and where it was lost if it was."""
    if not is_lost(trace):
        return label
    s_end = float(trace["s"][-1]) if len(trace) else None
    return f"{label} ({where_lost(trace.meta['status'], trace.meta.get('reason'), s_end)})"


def draw_run(ax: Any, trace: Trace, color: str, label: str | None, lw: float = 1.1) -> None:
    """A driven line; a lost run's ends in a × where it was lost."""
    end = {"marker": "X", "markevery": [len(trace) - 1], "ms": 9, "mec": "w", "mew": 0.8}
    ax.plot(
        trace["x"],
        trace["y"],
        color=color,
        lw=lw,
        label=label,
        **(end if is_lost(trace) and len(trace) else {}),
    )


def name_undrawn(ax: Any, lost: Mapping[str, str] | None) -> None:
    """Legend-only entries for the runs that were lost and kept no trace."""
    for label, why in (lost or {}).items():
        ax.plot([], [], ls="none", label=f"{label} ({why}, not drawn)")


def finished(traces: Mapping[str, Trace]) -> Mapping[str, Trace]:
    """The runs that finished, or all of them when none did (where to zoom)."""
    done = {k: tr for k, tr in traces.items() if not is_lost(tr)}
    return done or traces


def worst_spots(
    traces: Mapping[str, Trace], k: int = 3, separation: float = 40.0
) -> list[dict[str, Any]]:
    """The ``k`` places where |cte| is largest over all runs, at least ``separation`` [m]
    apart (on a track of several laps one bend is one place): ``x, y`` [m], ``s`` [m],
    ``cte`` [m] and the run's ``label``, worst first."""
    labels = [label for label, tr in traces.items() if len(tr)]
    if not labels:
        return []
    cols = {
        c: np.concatenate([np.asarray(traces[lb][c], dtype=float) for lb in labels])
        for c in ("x", "y", "s", "cte")
    }
    who = np.concatenate([np.full(len(traces[lb]), i) for i, lb in enumerate(labels)])
    size = np.abs(cols["cte"])
    size[~np.isfinite(size)] = -1.0
    spots: list[dict[str, Any]] = []
    for _ in range(k):
        j = int(np.argmax(size))
        if size[j] < 0:
            break
        spots.append(
            {
                "abs": float(size[j]),
                **{c: float(v[j]) for c, v in cols.items()},
                "label": labels[int(who[j])],
            }
        )
        near = np.hypot(cols["x"] - cols["x"][j], cols["y"] - cols["y"][j]) < separation
        size[near] = -1.0
    return spots


def _zoom(ax: Any, path: Path, traces: Mapping[str, Trace], spot: dict[str, Any], n: int) -> None:
    """An x–y window around one worst spot: wide enough for the offset and the edges."""
    draw_path(ax, path, ds=0.1, label=False)
    for m, tr in enumerate(traces.values()):
        draw_run(ax, tr, f"C{m % 10}", None)
    half = max(3.0 * spot["abs"], 1.0)
    w = path.widths(spot["s"])
    if w is not None:
        half = max(half, 1.15 * float(max(w[0], w[1])))
    ax.set_xlim(spot["x"] - half, spot["x"] + half)
    ax.set_ylim(spot["y"] - half, spot["y"] + half)
    ax.set_aspect("equal", adjustable="box")
    lap = int(spot["s"] // path.lap_length) + 1
    s = spot["s"]
    where = (f"s = {s / 1000:.2f} km" if s >= 1000 else f"s = {s:.0f} m") + (
        f", lap {lap}" if path.laps > 1 else ""
    )
    who = f" ({spot['label']})" if len(traces) > 1 else ""
    ax.set_title(f"{n}: {where}\n|cte| {spot['abs'] * 100:.1f} cm{who}")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.plot(spot["x"], spot["y"], "x", color="k", ms=6)


def _laps(ax: Any, path: Path, scale: float) -> None:
    for k in range(1, path.laps):
        ax.axvline(k * path.lap_length / scale, color="0.5", lw=0.7, ls=":")


def _cte_panel(ax: Any, path: Path, traces: Mapping[str, Trace]) -> None:
    """cte against distance (laps dotted); scaled to the finished runs when some were lost
    (their dotted lines run off it where they were lost)."""
    scale, xlabel = distance_scale(path.length)
    for m, tr in enumerate(traces.values()):
        ax.plot(
            tr["dist"] / scale,
            tr["cte"] * 100.0,
            color=f"C{m % 10}",
            lw=0.9,
            ls=":" if is_lost(tr) else "-",
        )
    done = [tr["cte"] * 100.0 for tr in finished(traces).values() if len(tr)]
    if done and len(done) < len(traces):
        lo, hi = min(float(np.min(c)) for c in done), max(float(np.max(c)) for c in done)
        pad = 0.15 * max(hi - lo, 1.0)
        ax.set_ylim(lo - pad, hi + pad)
        ax.text(
            0.99,
            0.03,
            "dotted: lost runs, up to where they were lost (off scale)",
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize=7,
            color="0.35",
        )
    _laps(ax, path, scale)
    ax.axhline(0.0, color="0.3", lw=0.6)
    ax.set_xlabel(xlabel + (" (dotted: laps)" if path.laps > 1 else ""))
    ax.set_ylabel("cross-track error [cm]")


def long_drive(
    path: Path,
    traces: Mapping[str, Trace],
    *,
    title: str = "",
    zooms: int = 3,
    lost: Mapping[str, str] | None = None,
) -> Figure:
    """Several runs on a long course: the track (one lap, with its edges) with the worst
    places of the finished runs numbered, cte against distance in km (laps dotted), and
    each worst place zoomed. A lost run is drawn to where it was lost (× there, named in the
    legend with where); ``lost`` names those lost without a trace ("not drawn")."""
    spots = worst_spots(finished(traces), zooms)
    ncol = max(len(spots), 1)
    smp = path.sample(5.0, one_lap=True)
    span_x, span_y = np.ptp(smp["x"]), np.ptp(smp["y"])
    wide = span_x > 2.5 * max(span_y, 1.0)  # a road more long than wide: the map on its own row
    with plt.rc_context(STYLE):
        if wide:
            aspect = min(max(span_y, 1.0) / span_x, 0.4)
            fig = Figure(figsize=(3.4 * max(ncol, 3), 6.6 + 10.0 * aspect), layout="constrained")
            gs = fig.add_gridspec(3, ncol, height_ratios=(max(3.0 * aspect, 0.3), 1.0, 1.1))
            ax_xy, ax_e = fig.add_subplot(gs[0, :]), fig.add_subplot(gs[1, :])
            zoom_row = 2
        else:
            fig = Figure(figsize=(3.4 * max(ncol, 3), 7.2), layout="constrained")
            gs = fig.add_gridspec(2, ncol, height_ratios=(1.25, 1.0))
            top = gs[0, :].subgridspec(1, 2, width_ratios=(1.0, 1.6))
            ax_xy, ax_e = fig.add_subplot(top[0, 0]), fig.add_subplot(top[0, 1])
            zoom_row = 1
        draw_path(ax_xy, path)
        for m, (label, tr) in enumerate(traces.items()):
            draw_run(ax_xy, tr, f"C{m % 10}", run_label(label, tr), lw=0.9)
        name_undrawn(ax_xy, lost)
        _cte_panel(ax_e, path, traces)
        for n, spot in enumerate(spots, 1):
            ax_xy.annotate(
                str(n),
                (spot["x"], spot["y"]),
                fontsize=9,
                fontweight="bold",
                xytext=(4, 4),
                textcoords="offset points",
            )
            ax_xy.plot(spot["x"], spot["y"], "x", color="k", ms=6)
        ax_xy.set_aspect("equal", adjustable="box" if wide else "datalim")
        ax_xy.set_xlabel("x [m]")
        ax_xy.set_ylabel("y [m]")
        if wide:  # the map is a strip: its legend goes beside the errors
            ax_e.legend(
                *ax_xy.get_legend_handles_labels(),
                loc="upper left",
                bbox_to_anchor=(1.0, 1.0),
                fontsize=7,
            )
        else:
            ax_xy.legend(loc="best", fontsize=7)
        for n, spot in enumerate(spots, 1):
            _zoom(fig.add_subplot(gs[zoom_row, n - 1]), path, traces, spot, n)
        if title:
            fig.suptitle(title)
    return fig


def long_job_figure(trace: Trace, path: Path, title: str = "") -> Figure:
    """One run on a long course: the overview with its worst places, cte and the steering
    angle against distance in km (laps dotted), and the worst places zoomed."""
    fig = long_drive(path, {"driven (CG)": trace}, title=title)
    ax_e = fig.axes[1]
    if "steer" in trace and np.isfinite(trace["steer"]).any():
        scale, _ = distance_scale(path.length)
        ax_d = ax_e.twinx()
        ax_d.plot(trace["dist"] / scale, np.degrees(trace["steer"]), color="C1", lw=0.6, alpha=0.7)
        ax_d.set_ylabel("road-wheel angle [deg]", color="C1")
        ax_d.grid(False)
    status = trace.meta.get("status")
    if status:
        fig.suptitle(f"{title}  [{status}]" if title else f"[{status}]")
    return fig
