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
    """One horizontal bar pair per cell: ``tracker``'s nominal value (coloured by its
    outcome with the true state, ``true_state``) above the best built-in's (grey, named at
    its end); a run that did not finish is drawn as a hatched bar to the panel's edge and
    says so; each cell's label gives both outcomes (true state / every condition).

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
    metric = cells[0]["metric"]
    finite = [v for c in cells for v in (c["value"], c["best_value"]) if math.isfinite(v)]
    edge = 1.15 * max(finite) if finite else 1.0
    y = np.arange(len(cells))[::-1] * 1.0
    for yi, c in zip(y, cells, strict=True):
        for dy, value, colour, label in (
            (0.18, c["value"], COLOURS.get(c.get("true_state") or c["outcome"], "#999"), tracker),
            (-0.18, c["best_value"], BUILTIN, c["best_builtin"]),
        ):
            lost = not math.isfinite(value)
            ax.barh(
                yi + dy,
                edge if lost else value,
                height=0.34,
                color=colour,
                hatch="//" if lost else None,
                edgecolor="white" if not lost else "black",
            )
            text = (
                f"{label}: lost (did not finish or never reached it)"
                if lost
                else (f"{label} {value:.3g}")
            )
            ax.text(
                min(value, edge) if not lost else edge, yi + dy, f" {text}", va="center", fontsize=7
            )
    labels = [
        f"{c['cell']} ({c.get('true_state') or c['outcome']} / {c['outcome']})" for c in cells
    ]
    ax.set_yticks(y, labels, fontsize=8)
    ax.set_xlim(0, edge * 1.45)
    ax.set_xlabel(f"{metric} [{units.get(metric, '-')}] (lower is better)")
    ax.set_title(
        f"{scen}: {tracker}'s bar coloured by its outcome with the true state "
        "(label: true state / every condition)",
        fontsize=9,
    )
    ax.grid(axis="x", alpha=0.3)
