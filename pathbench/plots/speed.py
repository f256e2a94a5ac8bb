"""Figures of speed control: an identification fit, step responses, adaptive gains."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from pathbench.plots.runs import STYLE, new_figure, one_axes
from pathbench.sim.trace import Trace


def identification_fit(
    t: np.ndarray, u: np.ndarray, v: np.ndarray, fits: Mapping[str, np.ndarray]
) -> Figure:
    """Measured speed vs identified models (top) and the throttle input (bottom)."""
    with plt.rc_context(STYLE):
        fig = Figure(figsize=(8.0, 4.6), layout="constrained")
        ax, ax_u = fig.subplots(2, 1, sharex=True, height_ratios=(2.2, 1))
        ax.plot(t, v * 3.6, color="0.2", lw=2.2, alpha=0.5, label="measured")
        for n, (label, vh) in enumerate(fits.items()):
            ax.plot(t, vh * 3.6, color=f"C{n}", lw=1.0, ls="--" if n else "-", label=label)
        ax.set_ylabel("speed [km/h]")
        ax.legend()
        ax_u.plot(t, u, color="C2", lw=1.0)
        ax_u.set_ylabel("throttle [-]")
        ax_u.set_xlabel("time [s]")
    return fig


def speed_response(
    traces: Mapping[str, Trace],
    *,
    title: str = "",
    ax: Any = None,
    style: Mapping[str, tuple[int, str]] | None = None,
    t_max: float | None = None,
) -> Figure:
    """Speed against time with the reference, one line per label; ``style`` gives a label
    its colour index and line style (e.g. one colour per controller, dashed for a changed
    plant); ``t_max`` [s] ends the time axis."""
    fig, ax = one_axes(ax, (7.0, 3.4))
    first = True
    for n, (label, tr) in enumerate(traces.items()):
        if first:
            ax.plot(tr["t"], tr["v_ref"] * 3.6, color="0.3", lw=1.0, ls=":", label="reference")
            first = False
        c, ls = (style or {}).get(label, (n, "-"))
        ax.plot(tr["t"], tr["v"] * 3.6, color=f"C{c % 10}", ls=ls, lw=1.2, label=label)
    if t_max is not None:
        ax.set_xlim(0.0, t_max)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("speed [km/h]")
    ax.legend(fontsize=7, ncol=2 if len(traces) > 6 else 1)
    if title:
        ax.set_title(title)
    return fig


def gain_trajectories(
    traces: Mapping[str, Trace],
    bounds: Mapping[str, tuple[float, float] | None],
    *,
    title: str = "",
    axes: Any = None,
) -> Figure:
    """An adaptive speed controller's Kp and Ki against time, one line per label, with its
    upper bounds (``bounds[label]``: (Kp bound, Ki bound), None when unbounded) dashed; the
    gains on a log scale (an unbounded rule winds up by orders of magnitude)."""
    fig, grid = new_figure(1, 2, size=(9.0, 3.4), axes=axes)
    for j, (col, name) in enumerate((("speed_kp", "Kp [1/(m/s)]"), ("speed_ki", "Ki [1/m]"))):
        ax = grid[0][j]
        for n, (label, tr) in enumerate(traces.items()):
            if col not in tr.columns:
                continue
            c = f"C{n % 10}"
            ax.plot(tr["t"], tr[col], color=c, label=label)
            b = bounds.get(label)
            if b is not None:
                ax.axhline(b[j], color=c, lw=0.8, ls="--")
        ax.set_yscale("log")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(name)
    grid[0][0].legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return fig
