"""Figures of the linear analysis: the stability map and the loop's frequency response."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from matplotlib import patheffects
from matplotlib.figure import Figure

from pathbench.plots.runs import BETTER, STYLE, one_axes, plt, score_cmap


def stability_map(
    df: pd.DataFrame,
    sweep: str | None,
    *,
    color: str = "rho",
    title: str = "",
    ax: Any = None,
    legend: bool = True,
) -> Figure:
    """Speed (x) × swept parameter (y), coloured by ``color`` (spectral radius by default,
    1 = the stability boundary, drawn as a line); simulated outcomes, where checked, as
    markers (white rings: converged, crosses: not)."""
    with plt.rc_context(STYLE):
        fig, ax = one_axes(ax, (7.0, 4.2))
        speeds = np.sort(df["speed_kmh"].unique())
        if sweep is None:
            ax.plot(df["speed_kmh"], df[color], marker="o")
            ax.axhline(1.0, color="0.3", ls="--", lw=1)
            ax.set_xlabel("speed [km/h]")
            ax.set_ylabel(color)
        else:
            vals = np.sort(df[sweep].unique())
            grid = df.pivot_table(index=sweep, columns="speed_kmh", values=color).reindex(
                index=vals, columns=speeds
            )
            z = grid.to_numpy()
            if color == "rho":
                z = np.clip(z, 0.95, 1.05)
            # rho: lower is more stable; zeta, delay_margin: higher is better
            mesh = ax.pcolormesh(
                speeds,
                vals,
                z,
                shading="nearest",
                cmap=score_cmap(lower_is_better=color == "rho"),
                vmin=0.95 if color == "rho" else None,
                vmax=1.05 if color == "rho" else None,
            )
            clip = " (clipped to 0.95–1.05)" if color == "rho" else ""
            fig.colorbar(mesh, ax=ax, label=f"{color}{clip}\n({BETTER})")
            rho = (
                df.pivot_table(index=sweep, columns="speed_kmh", values="rho")
                .reindex(index=vals, columns=speeds)
                .to_numpy()
            )
            if len(speeds) > 1 and len(vals) > 1 and np.nanmin(rho) < 1 < np.nanmax(rho):
                ax.contour(speeds, vals, rho, levels=[1.0], colors="k", linewidths=1.5)
            if "sim_converged" in df:
                done = df[df["sim_converged"].notna()]
                ok = done[done["sim_converged"] > 0.5]
                bad = done[done["sim_converged"] <= 0.5]
                # white-filled rings and white-edged crosses: seen on the dark and the light end
                ax.scatter(
                    ok["speed_kmh"],
                    ok[sweep],
                    s=16,
                    facecolors="w",
                    edgecolors="k",
                    linewidths=0.8,
                    label="simulated: converged",
                )
                halo = [patheffects.withStroke(linewidth=2.4, foreground="w")]
                ax.scatter(
                    bad["speed_kmh"],
                    bad[sweep],
                    s=22,
                    marker="x",
                    color="k",
                    linewidths=1.2,
                    label="simulated: not converged",
                    path_effects=halo,
                )
                if legend:
                    ax.legend(fontsize=7, loc="upper right")
            ax.set_xlabel("speed [km/h]")
            ax.set_ylabel(sweep + (" [s]" if sweep == "extra_steer_delay" else ""))
        if title:
            ax.set_title(title + " — stable where rho < 1 (black line: rho = 1)")
    return fig


def loop_response(w: np.ndarray, h: np.ndarray, *, title: str = "") -> Figure:
    """Bode plot of the loop broken at the steering command: magnitude and phase."""
    with plt.rc_context(STYLE):
        fig = Figure(figsize=(7.0, 4.6), layout="constrained")
        a1, a2 = fig.subplots(2, 1, sharex=True)
        a1.semilogx(w, 20 * np.log10(np.abs(h)))
        a1.axhline(0.0, color="0.3", ls="--", lw=1)
        a1.set_ylabel("|L| [dB]")
        ph = np.degrees(np.unwrap(np.angle(h)))
        cross = np.nonzero(np.diff(np.sign(np.abs(h) - 1.0)))[0]
        if len(cross):  # the branch on which the phase at the gain crossover is in (−360, 0]
            ph -= 360.0 * np.ceil(ph[cross[0]] / 360.0)
        a2.semilogx(w, ph)
        a2.axhline(-180.0, color="0.3", ls="--", lw=1)
        a2.set_ylabel("phase [deg]")
        a2.set_xlabel("frequency [rad/s]")
        if title:
            a1.set_title(title)
    return fig


def delay_maps(tables: dict[str, pd.DataFrame]) -> Figure:
    """One speed × extra-steering-delay map per tracker (spectral radius, the predicted
    boundary, the simulator's verdicts where checked), side by side."""
    n = len(tables)
    cols = min(n, 3)
    rows = (n + cols - 1) // cols
    with plt.rc_context(STYLE):
        fig = Figure(figsize=(4.2 * cols, 3.4 * rows), layout="constrained")
        axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
        for ax, (name, df) in zip(axes, tables.items(), strict=False):
            stability_map(df, "extra_steer_delay", ax=ax, legend=False)
            ax.set_title(name)
        for ax in axes[n:]:
            ax.set_visible(False)
        fig.suptitle(
            "stable where the spectral radius < 1 (black line: = 1); markers: the "
            "simulator (o converged, x not)"
        )
    return fig
