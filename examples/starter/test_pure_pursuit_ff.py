"""The plugin's test: run campaign.yaml as a user would (``pathbench run``) and check its
numbers against what the law says they must be (pure_pursuit_ff.py's docstring).

Run it with ``pytest`` in this folder; it takes a few seconds.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

import pathbench as pb

HERE = Path(__file__).resolve().parent
CAMPAIGN = yaml.safe_load((HERE / "campaign.yaml").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> pd.DataFrame:
    """metrics.parquet of the campaign, run in a fresh process (the plugin loads there)."""
    out = tmp_path_factory.mktemp("starter") / "results"
    cmd = [sys.executable, "-m", "pathbench", "run", str(HERE / "campaign.yaml"),
           "--out", str(out), "--quiet"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return pd.read_parquet(out / "metrics.parquet")


def _runs(df: pd.DataFrame, tracker: str, k_ff: float | None = None) -> pd.DataFrame:
    rows = df[df["tracker"] == tracker]
    if k_ff is not None:
        rows = rows[rows["tracker.k_ff"] == k_ff]
    return rows.set_index("speed_kmh").sort_index()


def test_every_run_finishes(results: pd.DataFrame) -> None:
    speeds = CAMPAIGN["speeds_kmh"]
    assert len(results) == len(speeds) * 4  # pure pursuit, the plugin at two k_ff, Stanley
    assert (results["status"] == "ok").all(), results[["tracker", "speed_kmh", "reason"]]
    assert (results["completion"] == 1.0).all()


def test_without_feed_forward_it_is_pure_pursuit(results: pd.DataFrame) -> None:
    """k_ff = 0 leaves pure pursuit's law: the same runs, to the last bit."""
    pp, ff0 = _runs(results, "pure_pursuit"), _runs(results, "pure_pursuit_ff", 0.0)
    for metric in ("ss_cte", "rms_cte", "max_abs_cte", "rms_steer_rate"):
        assert ff0[metric].tolist() == pp[metric].tolist(), metric


def test_feed_forward_moves_the_steady_state_in_by_k_us_v2_kappa_ld2_over_2l(
    results: pd.DataFrame,
) -> None:
    """On the circle pure pursuit settles outside the path (ss_cte < 0: right of a left
    turn); the feed-forward brings it in by Δe = K_us v² κ L_d² / (2 L), within 5 % at each
    speed (10, 20, 30 km/h: 2.2, 15 and 51 mm on the e2o) — whatever the rest of the offset."""
    car = pb.load_vehicle(CAMPAIGN["vehicle"])
    kappa = pb.load_course(CAMPAIGN["courses"][0]).path.curvature(10.0)  # the 20 m circle
    gains = CAMPAIGN["trackers"]["pure_pursuit_ff"]
    pp, ff = _runs(results, "pure_pursuit"), _runs(results, "pure_pursuit_ff", 1.0)
    assert (pp["ss_cte"] < 0).all()
    for kmh in CAMPAIGN["speeds_kmh"]:
        v = kmh / 3.6
        ld = gains["k"] * v + gains["d"]
        predicted = car.understeer_gradient * v * v * kappa * ld**2 / (2 * car.wheelbase)
        shift = ff.loc[kmh, "ss_cte"] - pp.loc[kmh, "ss_cte"]
        assert shift == pytest.approx(predicted, rel=0.05), kmh
        assert abs(ff.loc[kmh, "ss_cte"]) < abs(pp.loc[kmh, "ss_cte"])
