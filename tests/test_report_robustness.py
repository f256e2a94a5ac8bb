"""Robustness analysis: nominal twins, degradation ratios, the ranking and its report."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from pathbench.campaign.schema import loads_campaign
from pathbench.execution.runner import run_campaign
from pathbench.report import robustness as rb
from pathbench.report.build import build_report


def _table() -> pd.DataFrame:
    rows = []
    # tracker a: loses nothing, doubles its error under soft tyres; b: loses the ekf run
    data = {
        ("a", 1.0, "truth"): ("ok", 0.1),
        ("a", 0.7, "truth"): ("ok", 0.2),
        ("a", 1.0, "ekf"): ("ok", 0.15),
        ("a", 0.7, "ekf"): ("ok", 0.3),
        ("b", 1.0, "truth"): ("ok", 0.05),
        ("b", 0.7, "truth"): ("ok", 0.06),
        ("b", 1.0, "ekf"): ("diverged", 5.0),
        ("b", 0.7, "ekf"): ("ok", 0.07),
    }
    for i, ((trk, k, est), (status, rms)) in enumerate(data.items()):
        rows.append({"id": f"j{i}", "course": "c", "speed_kmh": 20.0, "tracker": trk,
                     "tracker.k": 1.0, "plant.cornering_stiffness_scale": k, "estimator": est,
                     "seed": 0, "status": status, "rms_cte": rms})  # fmt: skip
    return pd.DataFrame(rows)


def test_nominal_and_twins() -> None:
    df = _table()
    assert rb.perturbation_axes(df) == ["plant.cornering_stiffness_scale", "estimator"]
    assert rb.nominal_value(df, "estimator") == "truth"
    assert rb.nominal_value(df, "plant.cornering_stiffness_scale") == 1.0
    assert list(df.loc[rb.nominal_mask(df), "id"]) == ["j0", "j4"]
    deg = rb.degradation(df).set_index("id")
    assert deg.loc["j1", "ratio"] == pytest.approx(2.0)
    assert deg.loc["j3", "ratio"] == pytest.approx(3.0)
    assert math.isinf(deg.loc["j6", "ratio"])
    assert deg.loc["j7", "ratio"] == pytest.approx(1.4)


def test_summary_ranks_lost_runs_first() -> None:
    s = rb.summary(_table())
    assert list(s.index) == ["a", "b"]
    assert list(s["lost"]) == [0, 1]
    assert s.loc["a", "median ×"] == pytest.approx(2.0)  # of 2, 1.5, 3
    assert s.loc["b", "worst finished ×"] == pytest.approx(1.4)


def test_one_axis_curves_hold_the_other_axes_at_nominal() -> None:
    t = rb.one_axis_curves(_table(), "estimator")
    assert list(t.index) == ["truth", "ekf"]
    assert t.loc["ekf", "a"] == pytest.approx(1.5)
    assert math.isinf(t.loc["ekf", "b"])
    t2 = rb.one_axis_curves(_table(), "plant.cornering_stiffness_scale")
    assert t2.loc[0.7, "b"] == pytest.approx(1.2)


def test_robustness_report_from_a_real_campaign(tmp_path) -> None:
    text = """
name: rob
courses: [lane_change]
speeds_kmh: [35]
sim: {initial_offset: 0.5}
trackers: {stanley: {}, pid: {}}
plant: {extra_steer_delay: [0.0, 0.1]}
"""
    camp = loads_campaign(text)
    out = tmp_path / "res"
    run_campaign(camp, out, workers=1)
    rep = build_report(out)
    md = (out / "report" / "report.md").read_text()
    assert "## Robustness" in md and "robustness.png" in md
    df = pd.read_parquet(out / "metrics.parquet")
    summ = rb.summary(df)
    best = summ.index[0]
    assert f"degrades least under the perturbations: **{best}**" in md
    # the ranking the report states is the one the numbers give
    ratios = rb.degradation(df).groupby("tracker")["ratio"].median()
    lost = rb.degradation(df).groupby("tracker")["ratio"].apply(lambda r: int(np.isinf(r).sum()))
    order = sorted(ratios.index, key=lambda t: (lost[t], ratios[t]))
    assert list(summ.index) == order
    assert any(p.name == "robustness.png" for p in rep.figures)
    comfort = md.split("### Comfort and effort under the perturbations")[1].split("###")[0]
    from pathbench.sim.metrics import names_in

    for name in names_in("comfort") + names_in("effort"):  # chosen by group, not by name
        assert f": {name} [" in comfort
    # every markdown table row has as many cells as its header
    lines = md.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("|---"):
            n = lines[i - 1].count("|")
            j = i + 1
            while j < len(lines) and lines[j].startswith("|"):
                assert lines[j].count("|") == n, (lines[i - 1], lines[j])
                j += 1


def test_no_robustness_section_without_an_error_to_compare(tmp_path) -> None:
    """On a straight without an initial offset every RMS cte is 0: there is no
    degradation to speak of, and the report says nothing about it."""
    camp = loads_campaign(
        "name: flat\ncourses: [straight]\nspeeds_kmh: [20]\ntrackers: {stanley: {}}\n"
        "plant: {mass_delta_kg: [0, 180]}\n"
    )
    out = tmp_path / "res"
    run_campaign(camp, out, workers=1)
    build_report(out)
    md = (out / "report" / "report.md").read_text()
    assert "Perturbation axes: `plant.mass_delta_kg`" in md
    assert "## Robustness" not in md and "degrades least" not in md


def test_deterministic_twin_serves_every_seed() -> None:
    rows = [{"id": "n", "course": "c", "speed_kmh": 20.0, "tracker": "a", "estimator": "truth",
             "seed": 0, "status": "ok", "rms_cte": 0.1}]  # fmt: skip
    for seed in range(3):
        rows.append({"id": f"e{seed}", "course": "c", "speed_kmh": 20.0, "tracker": "a",
                     "estimator": "ekf", "seed": seed, "status": "ok",
                     "rms_cte": 0.2 + 0.1 * seed})  # fmt: skip
    deg = rb.degradation(pd.DataFrame(rows)).set_index("id")
    assert list(deg["ratio"].round(9)) == [2.0, 3.0, 4.0]
