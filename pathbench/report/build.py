"""Assemble a report (report.md with PNGs beside it, and a self-contained report.html)
from a results folder: the paper's figures and tables, and findings computed from the
numbers. Works on partial folders and says what is missing."""

from __future__ import annotations

import base64
import html
import math
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from pathbench.errors import ConfigError
from pathbench.report import plots
from pathbench.store import ResultsDir, write_text
from pathbench.trace import Trace

FORMATS = ("html", "md", "both")


@dataclass
class Report:
    """What :func:`build_report` wrote."""

    out: FsPath
    figures: list[FsPath] = field(default_factory=list)
    files: list[FsPath] = field(default_factory=list)
    missing: int = 0
    failed: int = 0


def _load_trace(res: ResultsDir, job_id: str) -> Trace | None:
    p = res.trace_path(job_id)
    if not p.is_file():
        return None
    tbl = pq.read_table(p)
    return Trace({c: tbl.column(c).to_numpy().astype(float) for c in tbl.column_names})


def swept_gains(df: pd.DataFrame) -> list[str]:
    """Tracker parameters that take more than one value among ``df``'s rows."""
    out = []
    for col in df.columns:
        if col.startswith("tracker.") and df[col].dropna().nunique() > 1:
            out.append(col.removeprefix("tracker."))
    return out


def _md_table(df: pd.DataFrame, fmt: str = "{:.3f}") -> str:
    """A markdown table; floats with ``fmt``, integers and text as they are."""
    cols = [str(c) for c in df.columns]
    lines = ["| " + " | ".join([df.index.name or "", *cols]) + " |", "|" + "---|" * (len(cols) + 1)]
    for idx in df.index:
        cells = []
        for c in df.columns:
            v = df.at[idx, c]
            if isinstance(v, float | np.floating):
                cells.append("–" if math.isnan(v) else fmt.format(v))
            else:
                cells.append(str(v).replace("|", "/"))
        lines.append("| " + " | ".join([str(idx), *cells]) + " |")
    return "\n".join(lines)


def build_report(
    results: str | FsPath, out: str | FsPath | None = None, fmt: str = "both"
) -> Report:
    """Build the report of a results folder.

    Parameters
    ----------
    results
        A results folder (with ``metrics.parquet``).
    out
        Output folder (default ``<results>/report``).
    fmt
        ``html``, ``md`` or ``both``.
    """
    if fmt not in FORMATS:
        from pathbench.registry import suggest

        raise ConfigError(
            f"unknown format '{fmt}'", key="--format", hint=suggest(fmt, list(FORMATS))
        )
    res = ResultsDir(results)
    if not res.metrics_path.is_file():
        raise ConfigError(
            "no metrics.parquet: not a results folder (run a campaign first)", file=str(results)
        )
    dest = FsPath(out) if out else res.root / "report"
    dest.mkdir(parents=True, exist_ok=True)
    df = pd.read_parquet(res.metrics_path)
    man = res.manifest() or {}
    rep = Report(dest)
    external = int((df["source"] == "external").sum()) if "source" in df else 0
    rep.missing = int(man.get("jobs", len(df) - external) - (len(df) - external))
    rep.failed = int((df["status"] == "failed").sum()) + int(
        ((df["status"] == "timeout") & df["error"].notna()).sum()
    )
    sections: list[tuple[str, str]] = []  # (markdown, html) chunks
    figures: list[tuple[str, FsPath]] = []

    def fig(name: str, figure: Any, caption: str) -> None:
        path = dest / f"{name}.png"
        plots.save(figure, path)
        figures.append((caption, path))
        rep.figures.append(path)
        sections.append(("fig", f"{caption}|{path.name}"))

    def text(md: str) -> None:
        sections.append(("md", md))

    title = man.get("campaign", res.root.name)
    text(f"# pathbench report: {title}\n")
    counts = df["status"].value_counts().to_dict()
    text(
        f"{len(df)} jobs with results ({', '.join(f'{v} {k}' for k, v in counts.items())})"
        + (
            f"; **{rep.missing} jobs missing** (campaign unfinished or interrupted)"
            if rep.missing > 0
            else ""
        )
        + (f"; **{rep.failed} failed** (see the table at the end)" if rep.failed else "")
        + ".\n"
    )

    # the sections on gains and trackers compare runs in the nominal world only
    from pathbench.report import robustness

    nominal = df[robustness.nominal_mask(df)]
    perturbed = robustness.perturbation_axes(df)
    if perturbed:
        text(
            "Perturbation axes: "
            + ", ".join(f"`{a}` (nominal {robustness.nominal_value(df, a)})" for a in perturbed)
            + ". The tracker and gain sections below compare nominal runs only.\n"
        )
    lateral = nominal[nominal["course"].notna()] if "course" in nominal else df.iloc[0:0]
    courses = list(dict.fromkeys(lateral["course"])) if len(lateral) else []
    speeds = sorted(lateral["speed_kmh"].dropna().unique()) if len(lateral) else []
    trackers = list(dict.fromkeys(lateral["tracker"])) if len(lateral) else []

    # ---- the paper's figure, per tracker
    for trk in trackers:
        sub = lateral[lateral["tracker"] == trk]
        gains = swept_gains(sub)
        runs: dict = {}
        for _, row in sub.iterrows():
            tr = _load_trace(res, row["id"])
            if tr is None:
                continue
            tr.meta["status"] = row["status"]
            runs.setdefault((row["course"], row["speed_kmh"]), {})[plots.gain_label(row, gains)] = (
                tr
            )
        if runs:
            fig(
                f"cte_{trk}",
                plots.cte_grid(
                    runs,
                    courses,
                    speeds,
                    title=f"{trk}: cross-track "
                    f"error vs distance, one line per gain (dotted: did not finish)",
                ),
                f"{trk}: cross-track error against distance travelled",
            )

    # ---- best gain per tracker, summary, ranking
    ok = lateral[lateral["status"] == "ok"]
    best = pd.DataFrame()
    if len(ok):
        best = ok.loc[ok.groupby(["tracker", "course", "speed_kmh"])["rms_cte"].idxmin()]
        heat = best.pivot_table(index="tracker", columns=["course", "speed_kmh"], values="rms_cte")
        heat = heat.reindex(
            index=[t for t in trackers if t in heat.index],
            columns=[(c, s) for c in courses for s in speeds if (c, s) in heat],
        )
        fig(
            "summary_heatmap",
            plots.summary_heatmap(
                heat, title="RMS cross-track error, each tracker at its best gain"
            ),
            "RMS cross-track error per tracker, course and speed (best gain of each)",
        )
        if len(trackers) > 1:
            text(_ranking_section(best))
        comfort_cols = {
            "max_abs_cte": "max abs cte [m]",
            "time_beyond_lane": "time beyond 0.5 m [s]",
            "rms_steer_rate": "RMS steer rate [rad/s]",
            "steer_reversal_rate": "steering reversals [1/min]",
            "lat_accel_p95": "p95 lateral accel [m/s²]",
            "lat_jerk_p95": "p95 lateral jerk [m/s³]",
            "iso_wd_lat_accel": "ISO 2631 Wd lateral [m/s²]",
        }
        comfort_cols = {k: v for k, v in comfort_cols.items() if k in best}
        comfort = best.groupby("tracker")[list(comfort_cols)].mean()
        comfort.columns = list(comfort_cols.values())
        comfort.index.name = "tracker"
        text(
            "## Accuracy and comfort (means over courses and speeds, best gains)\n\n"
            + _md_table(comfort)
            + "\n"
        )
        # ---- driven paths at the fastest speed, best gains
        vmax = max(speeds)
        for course in courses:
            sel = best[(best["course"] == course) & (best["speed_kmh"] == vmax)]
            traces = {}
            for _, row in sel.iterrows():
                tr = _load_trace(res, row["id"])
                if tr is not None:
                    traces[row["tracker"]] = tr
            if traces:
                from pathbench.courses import build_course

                spec = (res.record(sel.iloc[0]["id"]) or {}).get("spec", {}).get("course")
                if spec:
                    path = build_course(spec["kind"], spec["params"]).path
                    fig(
                        f"path_{course}",
                        plots.driven_paths(
                            path, traces, title=f"{course} at {vmax:g} km/h, best gains"
                        ),
                        f"driven path on {course} at {vmax:g} km/h",
                    )

    # ---- compute time
    if len(ok) and "ctrl_ms_mean" in ok:
        ct = ok.groupby("tracker").agg(
            mean=("ctrl_ms_mean", "median"), p99=("ctrl_ms_p99", "median")
        )
        ct.index.name = "tracker"
        fig(
            "compute_time",
            plots.compute_time(ct, title="controller compute time per step"),
            "controller compute time per step",
        )
        text(
            "## Compute time per control step [ms] (each job's mean and p99, median over jobs)\n\n"
            + _md_table(ct)
            + "\n"
        )

    # ---- robustness: degradation against each perturbation axis
    findings = []
    if perturbed and "course" in df and df["course"].notna().any():
        findings += _robustness(df[df["course"].notna()], res, fig, text)

    # ---- longitudinal: speed responses, step metrics, before/after the mass change
    if "rise_time" in df and df["rise_time"].notna().any():
        findings += _longitudinal(df, res, fig, text)

    # ---- findings, from the numbers
    if len(best) and len(trackers) > 1:
        for course in courses:
            for lo, hi, band in (
                (0, 15, "low speed (≤ 15 km/h)"),
                (15, 25, "mid speed (15–25 km/h)"),
                (25, 1e9, "high speed (> 25 km/h)"),
            ):
                sel = best[
                    (best["course"] == course)
                    & (best["speed_kmh"] > lo)
                    & (best["speed_kmh"] <= hi)
                ]
                if len(sel):
                    m = sel.groupby("tracker")["rms_cte"].mean().sort_values()
                    kmh = ", ".join(f"{v:g}" for v in sorted(sel["speed_kmh"].unique()))
                    findings.append(
                        f"- {course}, {band} at {kmh} km/h: best **{m.index[0]}** "
                        f"(RMS cte {m.iloc[0] * 100:.1f} cm)"
                        + (f", then {m.index[1]} ({m.iloc[1] * 100:.1f} cm)" if len(m) > 1 else "")
                    )
        spread = []
        for trk in trackers:
            sub = lateral[lateral["tracker"] == trk]
            if swept_gains(sub):
                g = sub.groupby(["course", "speed_kmh"])
                ratio = (g["rms_cte"].max() / g["rms_cte"].min()).replace([np.inf], np.nan)
                div = int((sub["status"] == "diverged").sum())
                spread.append((trk, float(np.nanmedian(ratio)), div, len(sub)))
        for trk, r, div, n in sorted(spread, key=lambda x: x[1]):
            findings.append(
                f"- gain sensitivity of **{trk}**: worst/best RMS cte over its gain sweep "
                f"is ×{r:.1f} (median over courses and speeds); {div} of {n} runs "
                f"diverged"
            )
    if findings:
        text("## Findings (computed from the numbers)\n\n" + "\n".join(findings) + "\n")

    bad = df[df["status"].isin(["failed", "timeout", "diverged"])]
    if len(bad):
        text(f"## Runs that did not finish ({len(bad)})\n\n" + _md_table(_failures(df, bad)) + "\n")
    if rep.missing > 0:
        text(
            f"*{rep.missing} of {man.get('jobs')} jobs have no results yet: rerun "
            f"`pathbench run` to complete the folder.*\n"
        )

    if fmt in ("md", "both"):
        md = []
        for kind, body in sections:
            if kind == "fig":
                cap, name = body.split("|", 1)
                md.append(f"![{cap}]({name})\n\n*{cap}*\n")
            else:
                md.append(body)
        write_text(dest / "report.md", "\n".join(md))
        rep.files.append(dest / "report.md")
    if fmt in ("html", "both"):
        write_text(dest / "report.html", _html(sections, dest, title))
        rep.files.append(dest / "report.html")
    return rep


def _failures(df: pd.DataFrame, bad: pd.DataFrame) -> pd.DataFrame:
    """The runs that did not finish, with the gains each tracker was swept over."""
    cols = [c for c in ("course", "speed_kmh", "tracker") if c in bad]
    tbl = bad.set_index("id")[cols].copy()
    if "speed_kmh" in tbl:
        tbl["speed_kmh"] = [f"{v:g}" for v in tbl["speed_kmh"]]
    if "tracker" in df:
        swept = {t: swept_gains(df[df["tracker"] == t]) for t in bad["tracker"].dropna().unique()}
        tbl["gains"] = [
            plots.gain_label(row, swept.get(row["tracker"], [])) if row["tracker"] in swept else ""
            for _, row in bad.iterrows()
        ]
    from pathbench.report import robustness

    others = [c for c in robustness.perturbation_axes(df) if c in bad]
    for c in others:
        tbl[c] = bad[c].to_numpy()
    tbl["status"] = bad["status"].to_numpy()
    tbl["reason"] = bad["reason"].to_numpy()
    return tbl


def _ranking_section(best: pd.DataFrame) -> str:
    """The ranking of trackers (each at its best gain per course and speed), computed only
    over the course/speed cells the ranked trackers share.

    A tracker (or a scored external drive) that has results on fewer cells than the others
    is not averaged against them over different cells: the full ranking covers the
    trackers that have every cell, and each partial one is ranked with the others on
    the cells it has.
    """
    cover = {
        t: frozenset(zip(g["course"], g["speed_kmh"], strict=True))
        for t, g in best.groupby("tracker")
    }
    full = frozenset().union(*cover.values())
    complete = [t for t, c in cover.items() if c == full]
    partial = [t for t, c in cover.items() if c != full]

    def table(trackers: list[str], cells: frozenset) -> str:
        sub = best[best["tracker"].isin(trackers)]
        sub = sub[[cell in cells for cell in zip(sub["course"], sub["speed_kmh"], strict=True)]]
        rank = sub.groupby("tracker")["rms_cte"].mean().sort_values().to_frame("mean RMS cte [m]")
        rank["wins"] = (
            sub.loc[sub.groupby(["course", "speed_kmh"])["rms_cte"].idxmin(), "tracker"]
            .value_counts()
            .reindex(rank.index)
            .fillna(0)
            .astype(int)
        )
        rank.index.name = "tracker"
        return _md_table(rank)

    def cells_text(cells: frozenset) -> str:
        return ", ".join(f"{c} {v:g} km/h" for c, v in sorted(cells))

    out = ["## Ranking (each tracker at its best gain per course and speed)\n"]
    if not partial:
        out.append(table(complete, full))
        return "\n".join(out) + "\n"
    if len(complete) > 1:
        out.append(
            f"Over the {len(full)} course/speed cells that {', '.join(complete)} all "
            f"finished:\n\n{table(complete, full)}"
        )
    for t in partial:
        others = [o for o in cover if o != t and cover[t] <= cover[o]]
        if others:
            out.append(
                f"**{t}** has results on {len(cover[t])} of the {len(full)} cells only "
                f"({cells_text(cover[t])}); it is ranked on those cells alone:\n\n"
                + table([t, *others], cover[t])
            )
        else:
            out.append(
                f"**{t}** has results on {len(cover[t])} cells ({cells_text(cover[t])}) "
                f"that no other tracker covers entirely: not ranked."
            )
    return "\n\n".join(out) + "\n"


def _robustness(df: pd.DataFrame, res: ResultsDir, fig: Any, text: Any) -> list[str]:
    """Degradation figure and tables, and which tracker degrades least."""
    from pathbench.report import robustness
    from pathbench.store import field_units

    deg = robustness.degradation(df)
    summ = robustness.summary(df, deg=deg)
    if not len(summ) or not summ["perturbed runs"].any():
        return []  # no perturbed run has a nominal twin with an error to compare with
    axes = robustness.perturbation_axes(df)
    curves = {a: robustness.one_axis_curves(df, a, deg=deg) for a in axes}
    curves = {a: t for a, t in curves.items() if len(t)}
    if curves:
        fig(
            "robustness",
            plots.degradation(curves, units=field_units(res.metrics_path)),
            "RMS cte relative to the nominal twin run against each perturbation (the other "
            "perturbations at nominal; median over courses and speeds; × = median run lost)",
        )
    text(
        "## Robustness\n\nEach perturbed run against its nominal twin (same tracker, gains, "
        "course, speed and seed; every perturbation at nominal). *lost*: the run did not "
        "finish although its twin did; *median ×*: median of RMS cte / twin's RMS cte "
        "(lost runs count as infinitely degraded); medians of RMS cte [m] at nominal and over "
        "the finished perturbed runs.\n\n" + _md_table(summ) + "\n"
    )
    for a, t in curves.items():
        text(f"### Median RMS cte / nominal against `{a}`\n\n" + _md_table(t) + "\n")
    nom = df[robustness.nominal_mask(df)]
    pert = df[~robustness.nominal_mask(df) & (df["status"] == "ok")]
    cols = [c for c in ("iso_wd_lat_accel", "steer_reversal_rate", "lat_jerk_p95") if c in df]
    if cols and len(pert):
        rows = {}
        for trk in summ.index:
            a = nom[(nom["tracker"] == trk) & (nom["status"] == "ok")][cols].median()
            b = pert[pert["tracker"] == trk][cols].median()
            rows[trk] = {f"{c} nominal": a[c] for c in cols} | {
                f"{c} perturbed": b[c] for c in cols
            }
        ct = pd.DataFrame(rows).T[[f"{c} {w}" for c in cols for w in ("nominal", "perturbed")]]
        ct.index.name = "tracker"
        text(
            "### Comfort under the perturbations (medians over finished runs; ISO 2631 Wd "
            "lateral [m/s²], steering reversals [1/min], p95 lateral jerk [m/s³])\n\n"
            + _md_table(ct)
            + "\n"
        )
    if "estimator" in df and (df["estimator"] == "ekf").any() and "rms_loc_error" in df:
        ekf = df[(df["estimator"] == "ekf") & (df["status"] == "ok")]
        loc = ekf.groupby("tracker")[["rms_loc_error", "final_loc_error"]].median()
        loc.columns = ["RMS localisation error [m]", "final localisation error [m]"]
        loc.index.name = "tracker"
        text(
            "### Localisation error of the EKF runs (medians over finished runs)\n\n"
            + _md_table(loc)
            + "\n"
        )
    best = summ.index[0]
    row = summ.iloc[0]
    notes = []
    if len(summ) > 1:
        notes.append(
            f"- degrades least under the perturbations: **{best}** (lost {int(row['lost'])} of "
            f"{int(row['perturbed runs'])} perturbed runs, median ×{row['median ×']:.2f}); then "
            + ", ".join(
                f"{t} (lost {int(r['lost'])}, ×{r['median ×']:.2f})"
                for t, r in summ.iloc[1:].iterrows()
            )
        )
        acc = summ["perturbed rms_cte"].idxmin()
        if acc != best:
            notes.append(
                f"- but the smallest median RMS cte over the perturbed runs that finished is "
                f"**{acc}**'s ({summ.loc[acc, 'perturbed rms_cte'] * 100:.1f} cm, "
                f"{int(summ.loc[acc, 'lost'])} lost, against "
                f"{row['perturbed rms_cte'] * 100:.1f} cm for {best}): relative robustness "
                f"and absolute accuracy rank differently"
            )
    for a, t in curves.items():
        worst_val = t.index[-1]
        lost = [c for c in t.columns if np.isinf(t.loc[worst_val, c])]
        if lost:
            notes.append(f"- at `{a}` = {worst_val}: the median run is lost for {', '.join(lost)}")
    return notes


STEP_COLS = [
    "rise_time",
    "overshoot",
    "settling_time",
    "ss_speed_error",
    "rms_speed_error",
    "throttle_activity",
]


def _longitudinal(df: pd.DataFrame, res: ResultsDir, fig: Any, text: Any) -> list[str]:
    """Speed vs time per speed controller and plant variant, step metrics, mass change."""
    steps = df[df["rise_time"].notna()].copy()
    mass = "plant.mass_delta_kg" if "plant.mass_delta_kg" in steps else None
    steps["variant"] = steps["speed_controller"].astype(str)
    if mass:
        steps["variant"] += steps[mass].map(lambda m: f", +{m:g} kg")
    traces = {}
    for _, row in steps.iterrows():
        tr = _load_trace(res, row["id"])
        if tr is not None:
            traces[row["variant"]] = tr
    if traces:
        fig(
            "speed_response",
            plots.speed_response(traces, title="speed step response"),
            "speed against time with the reference, per speed controller and plant",
        )
    tbl = steps.groupby("variant")[STEP_COLS].mean()
    tbl.columns = [
        "rise time [s]",
        "overshoot [%]",
        "settling time [s]",
        "steady-state error [m/s]",
        "RMS speed error [m/s]",
        "throttle activity [-]",
    ]
    tbl.index.name = "speed controller"
    text("## Speed control: step response\n\n" + _md_table(tbl) + "\n")
    notes = []
    if mass and steps[mass].nunique() > 1:
        lo, hi = steps[mass].min(), steps[mass].max()
        rows = []
        for ctl, part in steps.groupby("speed_controller"):
            a = part[part[mass] == lo][["rise_time", "settling_time"]].mean()
            b = part[part[mass] == hi][["rise_time", "settling_time"]].mean()
            rows.append(
                {
                    "speed controller": ctl,
                    "rise time change [s]": b["rise_time"] - a["rise_time"],
                    "settling time change [s]": b["settling_time"] - a["settling_time"],
                }
            )
        ch = pd.DataFrame(rows).set_index("speed controller")
        text(f"## Speed control: effect of +{hi - lo:g} kg\n\n" + _md_table(ch) + "\n")
        best = ch["settling time change [s]"].abs().idxmin()
        notes.append(
            f"- adding {hi - lo:g} kg changes the settling time least with **{best}** ("
            + ", ".join(f"{c}: {v:+.2f} s" for c, v in ch["settling time change [s]"].items())
            + ")"
        )
    return notes


def _md_to_html(md: str) -> str:
    out = []
    rows: list[str] = []

    def flush() -> None:
        if rows:
            cells = [r.strip("|").split("|") for r in rows if not r.startswith("|---")]
            head, *body = cells
            out.append(
                "<table><tr>"
                + "".join(f"<th>{html.escape(c.strip())}</th>" for c in head)
                + "</tr>"
                + "".join(
                    "<tr>" + "".join(f"<td>{html.escape(c.strip())}</td>" for c in r) + "</tr>"
                    for r in body
                )
                + "</table>"
            )
            rows.clear()

    for line in md.splitlines():
        if line.startswith("|"):
            rows.append(line)
            continue
        flush()
        esc = html.escape(line).replace("**", "")
        if line.startswith("# "):
            out.append(f"<h1>{esc[2:]}</h1>")
        elif line.startswith("## "):
            out.append(f"<h2>{esc[3:]}</h2>")
        elif line.startswith("- "):
            out.append(f"<li>{esc[2:]}</li>")
        elif line.strip():
            out.append(f"<p>{esc.strip('*')}</p>")
    flush()
    return "\n".join(out)


def _html(sections: list[tuple[str, str]], dest: FsPath, title: str) -> str:
    body = []
    for kind, content in sections:
        if kind == "fig":
            cap, name = content.split("|", 1)
            data = base64.b64encode((dest / name).read_bytes()).decode()
            body.append(
                f'<figure><img alt="{html.escape(cap)}" src="data:image/png;base64,{data}">'
                f"<figcaption>{html.escape(cap)}</figcaption></figure>"
            )
        else:
            body.append(_md_to_html(content))
    css = (
        "body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
        "img{max-width:100%}table{border-collapse:collapse;margin:1em 0}"
        "td,th{border:1px solid #ccc;padding:3px 8px;font-size:90%}th{background:#eee}"
        "figcaption{font-style:italic;color:#555}"
    )
    return (
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>pathbench: "
        f"{html.escape(title)}</title><style>{css}</style></head><body>\n"
        + "\n".join(body)
        + "\n</body></html>\n"
    )
