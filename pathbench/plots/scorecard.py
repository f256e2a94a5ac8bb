"""The score card's figure: a tracker's value in every held-out cell against the best
built-in's, one panel per scenario (tracking: RMS cte; recovery: recovery distance)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from pathbench.plots.runs import new_figure, settle

#: bar colour of each outcome of the plugin (its bar), the best built-in's bar in grey
COLOURS = {
    "win": "#1a7f37",
    "tie": "#4a7bb7",
    "loss": "#c0392b",
    "depends": "#d4a017",
    "incomplete": "#999999",
    "none finished": "#999999",
}
BUILTIN = "#bbbbbb"


def against_best(
    panels: Mapping[str, Sequence[Mapping[str, Any]]],
    tracker: str,
    units: Mapping[str, str],
    axes: Any = None,
) -> Figure:
    """One horizontal bar pair per cell on a logarithmic axis: ``tracker``'s nominal value
    (coloured by its outcome with the true state, ``true_state``) above the best built-in's
    (grey, named at its end); a lost run (did not finish, or never reached what the metric
    measures) has no bar but a cross and the word; each cell's label gives both outcomes
    (true state / every condition), the legend the colours.

    ``panels``: scenario → cells, each a mapping with ``cell``, ``metric``, ``value``,
    ``best_builtin``, ``best_value``, ``outcome`` and ``true_state``; ``units``: metric →
    unit.
    """
    names = [k for k, v in panels.items() if v]
    n = max(len(names), 1)
    heights = [max(len(panels[k]), 1) for k in names] or [1]
    fig, ax = new_figure(
        n,
        1,
        size=(8.0, 1.2 + 0.55 * sum(heights)),
        axes=axes,
        gridspec_kw={"height_ratios": heights},
    )
    grid = np.atleast_1d(ax).ravel()
    for a, scen in zip(grid, names, strict=True):
        _panel(a, scen, panels[scen], tracker, units)
    fig.suptitle(f"{tracker} against the best built-in in each held-out cell (nominal)")
    settle(fig)
    return fig


def _panel(
    ax: Any, scen: str, cells: Sequence[Mapping[str, Any]], tracker: str, units: Mapping[str, str]
) -> None:
    """One scenario's cells on a logarithmic axis (values of one cell can be 100× apart); a
    lost run has no bar, only a cross at the axis's start and the word."""
    from matplotlib.patches import Patch

    metric = cells[0]["metric"]
    finite = [v for c in cells for v in (c["value"], c["best_value"]) if math.isfinite(v) and v > 0]
    lo, hi = (min(finite), max(finite)) if finite else (1e-3, 1.0)
    left = lo / 3.0
    y = np.arange(len(cells))[::-1] * 1.0
    for yi, c in zip(y, cells, strict=True):
        colour = COLOURS.get(c.get("true_state") or c["outcome"], "#999999")
        for dy, value, col, label in (
            (0.18, c["value"], colour, tracker),
            (-0.18, c["best_value"], BUILTIN, c["best_builtin"]),
        ):
            if label == "-":
                ax.text(left, yi + dy, "  no built-in ranked", va="center", fontsize=7)
                continue
            if not math.isfinite(value):
                ax.plot([left * 1.15], [yi + dy], marker="x", color=col, ms=6, mew=2)
                ax.text(left * 1.3, yi + dy, f" {label}: lost", va="center", fontsize=7)
                continue
            v = max(value, left)
            ax.barh(yi + dy, v - left, left=left, height=0.34, color=col, edgecolor="white")
            ax.text(v, yi + dy, f" {label} {value:.3g}", va="center", fontsize=7)
    labels = [
        f"{c['cell']} ({c.get('true_state') or c['outcome']} / {c['outcome']})" for c in cells
    ]
    ax.set_yticks(y, labels, fontsize=8)
    ax.set_xscale("log")
    ax.set_xlim(left, hi * 40.0)  # room for the labels
    ax.set_ylim(-0.6, len(cells) - 0.4)
    ax.set_xlabel(f"{metric} [{units.get(metric, '-')}], log scale (lower is better)")
    ax.set_title(f"{scen}: label = outcome with the true state / under every condition", fontsize=9)
    ax.grid(axis="x", alpha=0.3, which="both")
    shown = dict.fromkeys(c.get("true_state") or c["outcome"] for c in cells)
    handles = [
        Patch(color=COLOURS.get(k, "#999999"), label=f"{tracker}: {k} (true state)") for k in shown
    ]
    handles.append(Patch(color=BUILTIN, label="the best built-in"))
    ax.legend(
        handles=handles,
        fontsize=7,
        ncol=len(handles),
        loc="upper center",
        bbox_to_anchor=(0.5, -0.22),
        frameon=False,
    )
