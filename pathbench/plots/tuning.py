"""Figures of tuning: an objective against a swept gain (``pathbench tune``'s sensitivity),
the two-gain heatmap, and a study's best objective against the evaluations spent."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from pathbench.plots.runs import (
    BETTER,
    STYLE,
    lost_strip,
    new_figure,
    one_axes,
    plt,
    score_cmap,
    settle,
)


def _unit(metric: str) -> str:
    from pathbench.sim.metrics import METRICS

    return METRICS.get(metric).unit if metric in METRICS else "-"


def _group_title(by: Sequence[str], key: tuple) -> str:
    """``"lane_change, 35 km/h"``: a group's values, speeds with their unit."""
    return ", ".join(
        f"{v:g} km/h" if b == "speed_kmh" else (f"{v:g}" if isinstance(v, float) else str(v))
        for b, v in zip(by, key, strict=True)
    )


def sensitivity(
    table: Any, gains: Sequence[str], by: Sequence[str], objective: str, axes: Any = None
) -> Figure:
    """Objective vs the first swept gain, one panel per group; the gains at which a run did
    not finish are × in a strip above the panel (:func:`lost_strip`), on their line's row.

    Other swept gains give one line per value combination.
    """
    groups = list(table.groupby(list(by)).groups)
    n = len(groups)
    ncols = min(n, 3)
    nrows = int(np.ceil(n / ncols))
    fig, axes = new_figure(nrows, ncols, size=(3.4 * ncols, 2.5 * nrows), axes=axes)
    g0 = f"tracker.{gains[0]}"
    others = [f"tracker.{g}" for g in gains[1:]]
    with plt.rc_context(STYLE):  # the house style for the titles and labels set here
        lost_any = False
        for idx, key in enumerate(groups):
            ax = axes[idx // ncols][idx % ncols]
            key = key if isinstance(key, tuple) else (key,)
            sub = table
            for b, v in zip(by, key, strict=True):
                sub = sub[sub[b] == v]
            lines = sub.groupby(others) if others else [((), sub)]
            lost = []
            for n_line, (okey, part) in enumerate(lines):
                part = part.sort_values(g0)
                good = part[np.isfinite(part["objective"])]
                okey = okey if isinstance(okey, tuple) else (okey,)
                label = ", ".join(f"{g}={v:g}" for g, v in zip(gains[1:], okey, strict=False))
                color = f"C{n_line % 10}"
                ax.plot(good[g0], good["objective"], "o-", ms=3, color=color, label=label or None)
                bad = part[~np.isfinite(part["objective"])]
                if len(bad):
                    lost.append((label or "did not finish", color, bad[g0]))
            strip = lost_strip(ax, lost)
            lost_any = lost_any or strip is not None
            (strip or ax).set_title(_group_title(by, key))
            ax.set_xlabel(gains[0])
            ax.set_ylabel(f"{objective} [{_unit(objective)}]")
            if idx == 0 and others:
                ax.legend(fontsize=6)
        for idx in range(n, nrows * ncols):
            axes[idx // ncols][idx % ncols].set_visible(False)
        if lost_any:
            fig.suptitle("× above a panel: a run did not finish at that gain", fontsize=8)
    if lost_any:
        settle(fig)
    return fig


def tune_heatmap(table: Any, gains: Sequence[str], ax: Any = None) -> Figure:
    """Worst normalised objective over all groups, for two swept gains (∞ shown grey)."""
    ga, gb = (f"tracker.{g}" for g in gains[:2])
    worst = table.groupby([ga, gb])["normalised"].max().unstack(gb)
    data = np.array(worst.to_numpy(dtype=float))
    data[~np.isfinite(data)] = np.nan
    fig, ax = one_axes(ax, (5.5, 4.0))
    with plt.rc_context(STYLE):
        im = ax.imshow(np.ma.masked_invalid(data), aspect="auto", origin="lower", cmap=score_cmap())
        ax.set_yticks(range(len(worst.index)), [f"{v:.3g}" for v in worst.index])
        ax.set_xticks(range(len(worst.columns)), [f"{v:.3g}" for v in worst.columns])
        ax.set_ylabel(gains[0])
        ax.set_xlabel(gains[1])
        ax.grid(False)
        fig.colorbar(
            im, ax=ax, label=f"worst objective / group best [-]\n({BETTER}; grey: did not finish)"
        )
    return fig


def tuning_history(
    histories: Mapping[str, Sequence[float]], *, title: str = "", ax: Any = None
) -> Figure:
    """Best objective found so far against the evaluations spent, one line per tracker;
    the evaluations at which some training run did not finish (J infinite) are × in a strip
    above (:func:`lost_strip`), on the tracker's row."""
    with plt.rc_context(STYLE):
        fig, ax = one_axes(ax, (7.5, 4.0))
        lost = []
        for name, hist in histories.items():
            h = np.asarray(hist, dtype=float)
            best = np.minimum.accumulate(np.where(np.isfinite(h), h, np.inf))
            x = np.arange(1, len(h) + 1)
            (line,) = ax.plot(
                x,
                np.where(np.isfinite(best), best, np.nan),
                lw=2,
                label=name,
                drawstyle="steps-post",
            )
            ax.plot(x, np.where(np.isfinite(h), h, np.nan), ".", color=line.get_color(), alpha=0.5)
            if (~np.isfinite(h)).any():
                lost.append((name, line.get_color(), x[~np.isfinite(h)]))
        strip = lost_strip(ax, lost, label="× = did not finish (a training run was lost)")
        ax.set_xlabel("evaluations spent")
        ax.set_ylabel("objective J [-] (lower is better)")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        head = title or "equal-budget tuning: best J so far (dots: every evaluation)"
        if strip is None:
            ax.set_title(head)
        else:  # the strip sits where the title would: the title goes above it
            fig.suptitle(head, fontsize=9)
    if strip is not None:
        settle(fig)
    return fig
