"""Tuning: sweep syntax, best and robust selection, the all-diverged case, end to end."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from pathbench.campaign.schema import loads_campaign
from pathbench.core.errors import ConfigError
from pathbench.execution.runner import run_campaign
from pathbench.studies.grid import parse_sweep, select, tune

ROOT = Path(__file__).parent.parent


def test_sweep_syntax():
    assert parse_sweep("k=0.5:2:4") == ("k", [0.5, 1.0, 1.5, 2.0])
    assert parse_sweep("k=0.1,1,5") == ("k", [0.1, 1.0, 5.0])
    assert parse_sweep("k=0.1:10:3:log") == ("k", [0.1, 1.0, 10.0])
    for bad in ("k", "k=", "k=1:2", "k=a,b", "k=0:1:3:log", "=1,2"):
        with pytest.raises(ConfigError, match="--sweep"):
            parse_sweep(bad)


def synthetic(status=lambda k, g: "ok"):
    """Objective (k − k*)² + c per group: known optima 2.0 and 3.0."""
    rows = []
    for g, (kstar, c) in {"A": (2.0, 1.0), "B": (3.0, 2.0)}.items():
        for k, soft in itertools.product([1.0, 1.5, 2.0, 2.5, 3.0, 4.0], [0.5, 1.0]):
            rows.append(
                {
                    "course": g,
                    "speed_kmh": 20.0,
                    "tracker.k": k,
                    "tracker.k_soft": soft,
                    "status": status(k, g),
                    "rms_cte": (k - kstar) ** 2 + c + 0.1 * soft,
                }
            )
    return pd.DataFrame(rows)


def test_best_per_group_and_robust_minimax():
    df = synthetic()
    sel = select(df, ["k", "k_soft"], "rms_cte", ["course", "speed_kmh"])
    best = sel.best.set_index("course")
    assert best.loc["A", "tracker.k"] == 2.0 and best.loc["B", "tracker.k"] == 3.0
    assert (best["tracker.k_soft"] == 0.5).all()
    # independent brute force of min over points of max over groups of J / J_best
    jbest = df.groupby("course")["rms_cte"].min()
    worst = {key: max(part.set_index("course")["rms_cte"] / jbest)
             for key, part in df.groupby(["tracker.k", "tracker.k_soft"])}  # fmt: skip
    want = min(worst, key=worst.get)
    assert (sel.robust["k"], sel.robust["k_soft"]) == want == (2.5, 0.5)
    assert sel.robust_worst == pytest.approx(worst[want])
    assert "k: 2.5, k_soft: 0.5" in sel.snippet("stanley")


def test_diverged_points_are_infinitely_bad_but_kept():
    df = synthetic(lambda k, g: "diverged" if (k == 2.5 and g == "B") else "ok")
    sel = select(df, ["k", "k_soft"], "rms_cte", ["course", "speed_kmh"])
    assert len(sel.table) == len(df)
    assert np.isinf(sel.table.loc[sel.table["status"] == "diverged", "objective"]).all()
    assert sel.robust["k"] != 2.5


def test_all_diverged_says_so():
    df = synthetic(lambda k, g: "diverged")
    sel = select(df, ["k", "k_soft"], "rms_cte", ["course", "speed_kmh"])
    assert sel.robust is None and len(sel.best) == 0
    assert "every run diverged" in sel.message
    assert sel.snippet("stanley").startswith("# no robust choice")
    # a gain that never works everywhere: no robust choice either
    df = synthetic(lambda k, g: "ok" if g == "A" else "diverged")
    sel = select(df, ["k", "k_soft"], "rms_cte", ["course", "speed_kmh"])
    assert sel.robust is None and "no gain works everywhere" in sel.message


def test_tune_end_to_end_reuses_jobs(tmp_path):
    base = loads_campaign(
        """
name: t
courses: [lane_change, {kind: circle, name: arc, radius: 20, laps: 0.3}]
speeds_kmh: [25]
trackers: {stanley: {k: [1.0, 2.0], k_soft: 1.0}}
""",
        file=str(tmp_path / "t.yaml"),
    )
    out = tmp_path / "tune"
    # the campaign itself ran into the same folder first: its two k values are reused
    from pathbench.studies.grid import tune_campaign

    grid = tune_campaign(base, "stanley", {"k": [1.0, 2.0, 3.0]})
    assert {j.job_id for j in base.jobs} <= {j.job_id for j in grid.jobs}
    run_campaign(base, tmp_path / "base", workers=1)
    sel, dest = tune(base, "stanley", {"k": [1.0, 2.0, 3.0]}, out=out, workers=2,
                     reuse_from=tmp_path / "base")  # fmt: skip
    assert dest == out
    reused = {j.job_id for j in base.jobs}
    from pathbench.results.store import ResultsDir

    for jid in reused:  # copied, not re-run: the record is the base run's own
        mine, theirs = ResultsDir(out).record(jid), ResultsDir(tmp_path / "base").record(jid)
        assert json.dumps(mine.to_dict(), sort_keys=True) == json.dumps(
            theirs.to_dict(), sort_keys=True
        )
    tbl = pq.read_table(out / "tune.parquet")
    assert tbl.num_rows == 6 and tbl.schema.field("rms_cte").metadata[b"unit"] == b"m"
    t = tbl.to_pandas()
    worst = t.groupby("tracker.k")["normalised"].max()
    assert sel.robust["k"] == worst.idxmin()
    assert (out / "sensitivity.png").read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(ConfigError, match="has no gain 'kk'"):
        tune(base, "stanley", {"kk": [1.0]}, out=out)
    with pytest.raises(ConfigError, match="unknown objective"):
        tune(base, "stanley", {"k": [1.0]}, objective="rms", out=out)
