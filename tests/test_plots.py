"""Figures, read back through matplotlib's objects: labels, legends, where the markers are,
which way the colour maps run."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_rgba

from pathbench.model.courses import build_course
from pathbench.plots import analysis as plots_analysis
from pathbench.plots import runs as plots
from pathbench.plots import tuning as plots_tuning
from pathbench.sim.trace import Trace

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
    """The lines drawn as × markers, in every axes of ``fig`` and the axes inset in them."""
    every = [a for ax in fig.axes for a in (ax, *ax.child_axes)]
    return [ln for ax in every for ln in ax.get_lines() if ln.get_marker() == "x"]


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
    fig.draw_without_rendering()
    assert len(fig.axes) >= 2
    for ax in fig.axes:
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            assert re.search(r"\S.*\[[^\]]+\]", label), (ax.get_title(), label or "no label")


def test_the_driven_path_figures_name_every_lost_run_and_mark_where_it_was_lost():
    """A diverged run with a trace is drawn up to where it was lost, × at its end, its
    legend entry says where; one without a trace is named "not drawn"; the zoom is where
    the finished runs are worst, not at the divergence."""
    for course, upto in ((("lane_change", {}), 60.0), (LOOP, 812.0)):
        path = build_course(*course).path
        traces = {"pure_pursuit": _drive(path, 0.2), "lqr": _drive(path, 0.1),
                  "stanley": _drive(path, 0.3, upto=upto, status="diverged")}  # fmt: skip
        fig = plots.driven_paths(path, traces, lost={"pid": "diverged at s = 40 m"})
        texts = [t.get_text() for ax in fig.axes for lg in [ax.get_legend()] if lg
                 for t in lg.get_texts()]  # fmt: skip
        where = f"s = {upto + 0.3:.0f} m" if upto < 1000 else f"s = {(upto + 0.3) / 1e3:.2f} km"
        assert f"stanley (diverged at {where})" in texts, texts
        assert "pid (diverged at s = 40 m, not drawn)" in texts, texts
        assert "pure_pursuit" in texts and "lqr" in texts
        ov = fig.axes[0]
        st = [ln for ln in ov.get_lines() if ln.get_label().startswith("stanley")]
        assert len(st) == 1 and list(st[0].get_markevery()) == [len(traces["stanley"]) - 1]
        assert st[0].get_marker() == "X"
        zoom = fig.axes[-1]
        cx, cy = np.mean(zoom.get_xlim()), np.mean(zoom.get_ylim())
        end = traces["stanley"]
        assert np.hypot(cx - end["x"][-1], cy - end["y"][-1]) > 5.0
        assert np.diff(zoom.get_xlim())[0] < 5.0  # sized to the finished runs' 0.2 m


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
            "tune": (plots_tuning.tune_heatmap(pd.DataFrame(rows), ["k", "kd"]), True),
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


def test_lost_robustness_runs_are_in_a_strip_one_row_per_tracker_in_its_colour():
    """Three trackers lost at the same perturbation value: three × markers, each in its
    tracker's colour on its own row (the row named after it), whole inside the axes and
    the figure, none on top of another; the data panel's scale is the finished runs'."""
    idx = ["0", "0.05", "0.1", "0.2"]
    t1 = pd.DataFrame({"pure_pursuit": [1.0, 1.2, 1.8, np.inf],
                       "stanley": [1.0, 1.5, np.inf, np.inf],
                       "pid": [1.0, 1.1, 1.3, np.inf], "lqr": [1.0, 1.05, 1.2, 2.5]},
                      index=idx)  # fmt: skip
    t2 = pd.DataFrame({"pure_pursuit": [1.0, 1.1], "stanley": [1.0, 1.2],
                       "pid": [1.0, 1.4], "lqr": [1.0, 1.0]}, index=["0", "1"])  # fmt: skip
    fig = plots.degradation({"plant.delay": t1, "noise": t2})
    fig.draw_without_rendering()
    data_axes = fig.axes[:2]
    colour = {ln.get_label(): ln.get_color() for ln in data_axes[0].get_lines()
              if ln.get_label() in t1.columns}  # fmt: skip
    assert set(colour) == set(t1.columns)
    marks = _x_markers(fig)
    want = {("pure_pursuit", 3), ("stanley", 2), ("stanley", 3), ("pid", 3)}
    got = {(ln.get_label(), int(x)) for ln in marks for x in ln.get_xdata()}
    assert got == want
    fig_box = fig.bbox
    seen = []
    for ln in marks:
        assert ln.axes not in data_axes  # not among the finished runs' ratios
        assert to_rgba(ln.get_color()) == to_rgba(colour[ln.get_label()])
        assert _inside(ln)
        ax = ln.axes
        rows = {t.get_text(): t.get_position()[1] for t in ax.get_yticklabels()}
        if ax in data_axes[0].child_axes:  # the first panel's strip names its rows
            assert rows[ln.get_label()] == pytest.approx(ln.get_ydata()[0])
        px = ax.transData.transform(np.column_stack([ln.get_xdata(), ln.get_ydata()]))
        assert fig_box.contains(*px.min(axis=0)) and fig_box.contains(*px.max(axis=0))
        seen.extend(map(tuple, px))
    gaps = [np.hypot(a[0] - b[0], a[1] - b[1]) for i, a in enumerate(seen) for b in seen[:i]]
    assert min(gaps) > 8.0  # pixels: no × over another
    top = max(data_axes[0].get_ylim())
    assert 2.5 <= top < 3.0  # the largest finished ratio (2.5), no room kept for markers


def test_tuning_history_puts_the_unfinished_evaluations_in_their_own_labelled_strip():
    """Each evaluation that did not finish is a × at its evaluation number, in a strip of
    its own (named "did not finish"), on its tracker's row in its colour; the J axis keeps
    the finite values' range."""
    hist = {
        "pure_pursuit": [2.0, np.inf, 1.5, 1.4, np.inf],
        "stanley": [1.0, 0.8, np.inf, 0.7, 0.6],
        "lqr": [0.5, 0.4, 0.45, 0.3, 0.35],
    }
    fig = plots_tuning.tuning_history(hist)
    fig.draw_without_rendering()
    main = fig.axes[0]
    colour = {ln.get_label(): ln.get_color() for ln in main.get_lines() if ln.get_label() in hist}
    marks = _x_markers(fig)
    got = {(ln.get_label(), int(x)) for ln in marks for x in ln.get_xdata()}
    assert got == {("pure_pursuit", 2), ("pure_pursuit", 5), ("stanley", 3)}
    strip = marks[0].axes
    assert strip is not main and all(ln.axes is strip for ln in marks)
    label = " ".join([strip.get_ylabel(), *(strip.get_title(loc=w) for w in ("left", "center"))])
    assert "did not finish" in label, label
    rows = {t.get_text(): t.get_position()[1] for t in strip.get_yticklabels()}
    for ln in marks:
        assert _inside(ln)
        assert to_rgba(ln.get_color()) == to_rgba(colour[ln.get_label()])
        assert rows[ln.get_label()] == pytest.approx(ln.get_ydata()[0])
    assert set(rows) == {"pure_pursuit", "stanley"}
    assert max(main.get_ylim()) < 2.5  # the largest finite J is 2.0
    s_box, m_box = strip.get_window_extent(), main.get_window_extent()
    assert s_box.y0 >= m_box.y1 or s_box.y1 <= m_box.y0  # a strip of its own: no overlap


def test_the_sensitivity_figure_puts_the_unfinished_gains_in_a_strip_on_their_lines_rows():
    """Two lines (kd values), both lost at the largest k: a × for each on its line's row, in
    its colour, inside a strip above the panel; the objective axis keeps the finite range."""
    rows = [{"course": "c", "speed_kmh": 35.0, "tracker.k": k, "tracker.kd": kd,
             "objective": np.inf if k == 4.0 or (k == 2.0 and kd == 1.0) else k * (1 + kd)}
            for k in (0.5, 1.0, 2.0, 4.0) for kd in (0.1, 1.0)]  # fmt: skip
    by = ["course", "speed_kmh"]
    fig = plots_tuning.sensitivity(pd.DataFrame(rows), ["k", "kd"], by, "rms_cte")
    fig.draw_without_rendering()
    main = fig.axes[0]
    colour = {ln.get_label(): ln.get_color() for ln in main.get_lines()}
    marks = [ln for ln in _x_markers(fig) if len(ln.get_xdata())]
    got = {(ln.get_label(), float(x)) for ln in marks for x in ln.get_xdata()}
    assert got == {("kd=0.1", 4.0), ("kd=1", 2.0), ("kd=1", 4.0)}
    for ln in marks:
        assert ln.axes is not main and _inside(ln)
        assert to_rgba(ln.get_color()) == to_rgba(colour[ln.get_label()])
        names = {t.get_text(): t.get_position()[1] for t in ln.axes.get_yticklabels()}
        assert names[ln.get_label()] == pytest.approx(ln.get_ydata()[0])
    assert max(main.get_ylim()) < 2.5  # the largest finite objective is 2.2


def test_a_tall_strip_leaves_the_title_above_it_clear():
    """Drawn once, as when saved: with five trackers' rows in the strip, the figure's title
    overlaps neither the strip's own title nor its rows."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    rng = np.random.default_rng(0)
    hist = {f"tracker_{i}": list(np.where(rng.random(15) < 0.3, np.inf, rng.normal(-5, 0.5, 15)))
            for i in range(7)}  # fmt: skip
    curves = {"plant.delay": pd.DataFrame({f"t{i}": [1.0, 1.5, np.inf] for i in range(6)},
                                          index=["0", "0.05", "0.1"])}  # fmt: skip
    for fig in (plots_tuning.tuning_history(hist), plots.degradation(curves)):
        FigureCanvasAgg(fig).draw()
        renderer = fig.canvas.get_renderer()
        title = fig.get_suptitle() and fig._suptitle.get_window_extent(renderer)
        assert title, "the title is the figure's, above the strip"
        strip = fig.axes[0].child_axes[0]
        assert len(strip.get_yticklabels()) >= 5
        for text in [strip.title, strip._left_title, *strip.get_yticklabels()]:
            if text.get_text():
                assert not title.overlaps(text.get_window_extent(renderer)), text.get_text()
        assert not title.overlaps(strip.get_window_extent(renderer))


def test_the_numbers_on_a_heatmap_contrast_with_their_cells():
    """Two outliers stretch the scale: a cell well above the mean is still dark, and its
    number is white, as on every dark cell (black on every light one)."""
    cols = pd.MultiIndex.from_tuples([(f"c{j}", 10.0) for j in range(6)])
    values = [[0.03, 0.04, 0.05, 0.06, 0.04, 0.05], [0.49, 1.99, 0.04, 0.05, 0.03, 1.9]]
    table = pd.DataFrame(values, index=["a", "b"], columns=cols)
    fig = plots.summary_heatmap(table)
    ax = fig.axes[0]
    im = ax.images[0]
    texts = ax.texts
    assert len(texts) == 12
    for t in texts:
        j, i = t.get_position()
        cell = _luminance(im.cmap(im.norm(im.get_array()[int(i), int(j)])))
        assert abs(_luminance(t.get_color()) - cell) > 0.4, (t.get_text(), cell)
