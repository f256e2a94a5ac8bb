"""The robustness of a verdict along each axis, on constructed tables (issue 29, items 1, 4,
5 and 7): a winner must win along every axis; replicates that disagree make a cell
optimiser-dependent, a plant model that disagrees plant-dependent; a missing replicate row
is refused; the transfer table's τ and winners."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from pathbench.studies.robust import (
    Axis,
    Verdict,
    axis_tally,
    combine,
    kendall_tau,
    replicate_rows,
    robustness_table,
    transfer_table,
)

CELL = {"course": "c", "speed_kmh": 30.0}


def rows(values: dict[str, float], **cols) -> pd.DataFrame:
    """One row per tracker in the cell ``CELL``, with ``rms_cte`` = its value."""
    return pd.DataFrame(
        {"tracker": list(values), "status": "ok", "rms_cte": list(values.values()),
         "course": "c", "speed_kmh": 30.0, **cols}
    )  # fmt: skip


def test_a_winner_must_win_along_every_axis():
    nominal = rows({"lqr": 0.010, "mpc": 0.020})
    ekf = pd.concat([rows({"lqr": 0.10 + 0.01 * s, "mpc": 0.30 + 0.01 * s}, seed=s)
                     for s in range(5)])  # fmt: skip
    mb = rows({"lqr": 0.030, "mpc": 0.012})
    axes = [Axis("nominal", "nominal", [nominal]), Axis("EKF", "localisation", [ekf])]
    tbl, v = robustness_table(axes, [CELL], "rms_cte", 0.05)
    assert tbl.loc["c 30", "overall"] == "lqr"
    assert v["c 30"]["EKF"].label == "lqr"  # separated seed intervals
    tbl, v = robustness_table([*axes, Axis("MB", "plant model", [mb])], [CELL], "rms_cte", 0.05)
    assert tbl.loc["c 30", "MB"] == "mpc"
    assert tbl.loc["c 30", "overall"] == "plant-dependent"
    tally = axis_tally(v)
    assert tally.loc["lqr", "nominal"] == "1 / 0" and tally.loc["lqr", "overall"] == "0 / 0"


def test_overlapping_seed_intervals_make_a_tie_and_a_tie_survives_as_a_tie():
    nominal = rows({"lqr": 0.010, "mpc": 0.020})
    ekf = pd.concat([rows({"lqr": 0.10 + 0.05 * s, "mpc": 0.12 + 0.05 * s}, seed=s)
                     for s in range(5)])  # fmt: skip
    axes = [Axis("nominal", "nominal", [nominal]), Axis("EKF", "localisation", [ekf])]
    tbl, _ = robustness_table(axes, [CELL], "rms_cte", 0.05)
    assert tbl.loc["c 30", "EKF"] == "tie: lqr ≈ mpc"
    assert tbl.loc["c 30", "overall"] == "tie: lqr ≈ mpc"  # lqr is best along both


def test_replicates_that_name_different_winners_are_optimiser_dependent():
    r1 = rows({"lqr": 0.010, "mpc": 0.020})
    r2 = rows({"lqr": 0.030, "mpc": 0.020})
    axes = [Axis("nominal", "nominal", [r1]), Axis("replicates (2)", "replicates", [r1, r2])]
    tbl, _ = robustness_table(axes, [CELL], "rms_cte", 0.05)
    assert tbl.loc["c 30", "replicates (2)"] == "optimiser-dependent"
    assert tbl.loc["c 30", "overall"] == "optimiser-dependent"
    # one replicate a tie, the other a win: a tie, not a win
    r3 = rows({"lqr": 0.0100, "mpc": 0.0102})
    tbl, _ = robustness_table([Axis("replicates (2)", "replicates", [r1, r3])], [CELL],
                              "rms_cte", 0.05)  # fmt: skip
    assert tbl.loc["c 30", "overall"] == "tie: lqr ≈ mpc"


def test_a_replicate_without_a_trackers_rows_is_refused():
    r1 = rows({"lqr": 0.010, "mpc": 0.020})
    r2 = rows({"lqr": 0.011})
    tbl, v = robustness_table([Axis("nominal", "nominal", [r1]),
                               Axis("replicates (2)", "replicates", [r1, r2])],
                              [CELL], "rms_cte", 0.05)  # fmt: skip
    assert tbl.loc["c 30", "replicates (2)"] == "incomplete: no mpc"
    assert tbl.loc["c 30", "overall"].startswith("incomplete")
    assert v["c 30"]["overall"].winner is None and not v["c 30"]["overall"].complete


def test_replicate_rows_select_each_replicates_gains():
    df = pd.DataFrame({"tracker": ["lqr"] * 3 + ["mpc"] * 2,
                       "tracker.q1": [1.0, 2.0, 3.0, math.nan, math.nan],
                       "tracker.w": [math.nan] * 3 + [5.0, 6.0]})  # fmt: skip
    reps = replicate_rows(df, {"lqr": [{"q1": 2.0}, {"q1": 3.0}], "mpc": [{"w": 6.0}, {"w": 6.0}]})
    assert [list(r.index) for r in reps] == [[1, 4], [2, 4]]  # equal gains share a run


def test_combine_names_the_axes_that_disagree():
    a, b, c = (Verdict(t, t, (t,)) for t in ("lqr", "mpc", "pp"))
    kinds = {"nominal": "nominal", "EKF": "localisation", "MB": "plant model"}
    assert combine({"nominal": a, "EKF": b, "MB": c}, kinds).label == "depends on: EKF; MB"
    assert combine({"nominal": a, "EKF": b}, kinds).label == "localisation-dependent"


def test_kendall_tau_and_the_transfer_table():
    assert kendall_tau({"a": 1, "b": 2, "c": 3}, {"a": 3, "b": 2, "c": 1}) == pytest.approx(-1)
    assert kendall_tau({"a": 1, "b": 2, "c": math.inf}, {"a": 1, "b": 2, "c": 5}) == 1.0
    ours = rows({"lqr": 0.010, "mpc": 0.020, "pp": 0.040})
    theirs = rows({"lqr": 0.030, "mpc": 0.020, "pp": 0.050})
    t = transfer_table(ours, theirs, [CELL], "rms_cte", 0.05)
    row = t.loc["c 30"]
    assert row["order on bicycle"] == "lqr < mpc < pp" and row["order on MB"] == "mpc < lqr < pp"
    assert row["Kendall τ (both finished)"] == f"{1 / 3:.2f} (3)"
    assert row["same winner"] == "no: plant-dependent"
    t = transfer_table(ours, ours, [CELL], "rms_cte", 0.05)
    assert t.loc["c 30", "same winner"] == "yes"
    assert t.loc["c 30", "Kendall τ (both finished)"] == "1.00 (3)"
    # a winner on one plant that shares the best place on the other is no contradiction
    tie = rows({"lqr": 0.0200, "mpc": 0.0201, "pp": 0.040})
    t = transfer_table(ours, tie, [CELL], "rms_cte", 0.05)
    assert t.loc["c 30", "same winner"] == "a tie on MB, not a contradiction"


def test_the_true_state_verdict_comes_apart_from_the_estimators_and_a_blind_axis_is_said():
    nominal = rows({"lqr": 0.010, "mpc": 0.020})
    soft = pd.concat([nominal.assign(variant="nominal"),
                      rows({"lqr": 0.011, "mpc": 0.025}, variant="soft")])  # fmt: skip
    lost = pd.concat([rows({"lqr": 1.0, "mpc": 1.0}, seed=s).assign(status="diverged")
                      for s in range(5)])  # fmt: skip
    axes = [Axis("EKF", "localisation", [lost]), Axis("nominal", "nominal", [nominal]),
            Axis("perturbed cars", "perturbed cars", [soft])]  # fmt: skip
    tbl, _ = robustness_table(axes, [CELL], "rms_cte", 0.05)
    assert list(tbl.columns) == ["nominal", "perturbed cars", "true state: all axes", "EKF",
                                 "overall"]  # fmt: skip
    row = tbl.loc["c 30"]
    assert row["true state: all axes"] == "lqr" and row["EKF"] == "none finished"
    assert row["overall"] == "lqr (none finished: EKF)"


def test_lost_runs_and_the_order_name_what_did_not_finish():
    from pathbench.studies.robust import lost_runs

    ours = rows({"lqr": 0.010, "mpc": 0.020, "pp": 0.040})
    theirs = rows({"lqr": 0.030, "mpc": 0.020, "pp": 0.050}).assign(status=["diverged", "ok", "ok"])
    t = transfer_table(ours, theirs, [CELL], "rms_cte", 0.05)
    assert t.loc["c 30", "order on MB"] == "mpc < pp; not finished: lqr"
    assert t.loc["c 30", "Kendall τ (both finished)"] == "1.00 (2)"
    lost = lost_runs([Axis("nominal", "nominal", [ours]), Axis("MB", "plant model", [theirs])],
                     [CELL], "rms_cte")  # fmt: skip
    assert lost.loc["lqr", "MB"] == "1 / 1" and lost.loc["lqr", "nominal"] == "0 / 1"
