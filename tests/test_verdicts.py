"""The tie rule and the claims grammar, on tables whose verdicts are known by construction."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pathbench.core.errors import ConfigError
from pathbench.studies.claims import HOLDS, NOT, PARTLY, UNTESTABLE, evaluate, load_claims
from pathbench.studies.verdicts import judge, judge_cells, median_interval, tally


def cell(values: dict[str, float], variants: dict[str, dict[str, float]] | None = None):
    rows = [{"tracker": t, "status": "ok", "m": v, "variant": "nominal"} for t, v in values.items()]
    for name, vals in (variants or {}).items():
        rows += [{"tracker": t, "status": "ok", "m": v, "variant": name} for t, v in vals.items()]
    return pd.DataFrame(rows)


def test_a_margin_below_the_threshold_is_a_tie():
    v = judge(cell({"a": 1.00, "b": 1.03, "c": 2.0}), "m")
    assert v.winner is None and v.tied == ["a", "b"] and v.label == "tie: a ≈ b"
    assert v.margin == pytest.approx(0.03)
    v = judge(cell({"a": 1.00, "b": 1.10}), "m")
    assert v.winner == "a" and v.basis == "margin"


def test_a_variant_that_reorders_the_two_makes_a_tie():
    # a leads by 10 % nominally, but b is ahead on the softer plant
    v = judge(cell({"a": 1.0, "b": 1.1}, {"soft": {"a": 1.3, "b": 1.2}}), "m")
    assert v.winner is None and v.tied == ["a", "b"] and v.basis == "variants (1)"
    v = judge(cell({"a": 1.0, "b": 1.1}, {"soft": {"a": 1.1, "b": 1.2}}), "m")
    assert v.winner == "a"
    # a tracker whose rows carry no variant (a scored drive) is judged on its nominal value
    df = cell({"a": 1.0, "b": 1.2, "c": 1.1}, {"soft": {"a": 1.1, "b": 1.3}})
    df.loc[df["tracker"] == "c", "variant"] = None
    v = judge(df, "m")
    assert v.winner == "a" and v.values["c"] == 1.1 and "c nominal only" in v.basis


def test_missing_variant_rows_are_flagged_never_judged():
    """Issue 29: deleting one tracker's variant rows turned a tie into a win, the basis
    still saying 'variants (3)'. Now the cell is incomplete and names the rows."""
    full = cell({"lqr": 1.0, "mpc": 1.2}, {"soft": {"lqr": 1.3, "mpc": 1.2},
                                          "heavy": {"lqr": 1.0, "mpc": 1.2}})  # fmt: skip
    assert judge(full, "m").label == "tie: lqr ≈ mpc"
    cut = full[~((full["tracker"] == "mpc") & (full["variant"] != "nominal"))]
    v = judge(cut, "m")
    assert v.winner is None and v.tied == [] and v.missing == ("mpc/soft", "mpc/heavy")
    assert v.label == "incomplete: no mpc/soft, mpc/heavy" and v.basis == "incomplete"
    # a missing seed too
    rows = [{"tracker": t, "status": "ok", "m": 1.0 + (t == "b"), "seed": s}
            for t in "ab" for s in range(3) if (t, s) != ("b", 2)]  # fmt: skip
    assert judge(pd.DataFrame(rows), "m").missing == ("b/seed 2",)
    tl = tally({("c",): v})
    assert tl.loc["mpc", "wins"] == 0 and tl.loc["mpc", "ties"] == 0


def test_a_difference_below_the_metrics_resolution_is_a_tie():
    """Issue 29: 'lane_change_80m 291 %' was 0.24 mm against 0.94 mm, below the objective's
    1 mm floor; a best value of exactly 0 against 1e-15 gave a winner with margin ∞."""
    sub_mm = pd.DataFrame({"tracker": ["mpc", "lqr"], "status": "ok",
                           "rms_cte": [0.00024, 0.00094]})  # fmt: skip
    v = judge(sub_mm, "rms_cte")
    assert v.winner is None and v.label == "tie: mpc ≈ lqr" and v.tolerance == 1e-3
    assert judge(sub_mm, "rms_cte", tolerance=0.0).winner == "mpc"  # the ratio alone
    zero = pd.DataFrame({"tracker": ["a", "b"], "status": "ok", "rms_cte": [0.0, 1e-15]})
    assert judge(zero, "rms_cte").winner is None
    assert judge(zero, "rms_cte", tolerance=0.0).winner == "a"  # what it used to say
    # above the resolution, the relative margin still decides
    mm = pd.DataFrame({"tracker": ["a", "b"], "status": "ok", "rms_cte": [0.010, 0.0104]})
    assert judge(mm, "rms_cte").winner is None  # 0.4 mm, 4 %
    mm.loc[1, "rms_cte"] = 0.0125
    assert judge(mm, "rms_cte").winner == "a"  # 2.5 mm, 25 %
    from pathbench.sim.metrics import METRICS

    assert METRICS.get("rms_cte").resolution == 1e-3
    assert METRICS.get("recovery_distance").resolution == pytest.approx(0.3)


def test_a_lead_below_the_margin_in_a_variant_is_no_lead():
    """Issue 29: a lead of 1e-9 in a variant counted as the order holding."""
    df = cell({"a": 1.0, "b": 1.2}, {"soft": {"a": 1.2, "b": 1.2 + 1e-9}})
    assert judge(df, "m").label == "tie: a ≈ b"
    df = cell({"a": 1.0, "b": 1.2}, {"soft": {"a": 1.1, "b": 1.2}})  # 9 % in the variant
    assert judge(df, "m").winner == "a"


def test_seeds_give_bootstrap_intervals_of_the_median():
    rng = np.random.default_rng(1)
    rows = []
    for t, mu in {"a": 1.0, "b": 1.5, "c": 1.02}.items():
        rows += [{"tracker": t, "status": "ok", "m": x, "seed": i}
                 for i, x in enumerate(mu + 0.05 * rng.standard_normal(20))]  # fmt: skip
    v = judge(pd.DataFrame(rows), "m")
    assert v.basis == "seeds (20)" and v.winner is None and set(v.tied) == {"a", "c"}
    v = judge(pd.DataFrame([r for r in rows if r["tracker"] != "c"]), "m")
    assert v.winner == "a"
    lo, hi = median_interval(np.arange(11.0))
    assert lo < 5.0 < hi and median_interval(np.arange(11.0)) == (lo, hi)  # seeded


def test_a_run_that_did_not_finish_ranks_last_and_none_finished_is_said():
    df = cell({"a": 1.0, "b": 0.5})
    df.loc[df["tracker"] == "b", "status"] = "diverged"
    v = judge(df, "m")
    assert v.winner == "a" and v.values["b"] == math.inf and v.margin == math.inf
    df["status"] = "diverged"
    assert judge(df, "m").label == "none finished"


def test_tally_counts_wins_and_ties():
    df = pd.concat([cell({"a": 1, "b": 2}).assign(c=1), cell({"a": 1, "b": 1.01}).assign(c=2)])
    t = tally(judge_cells(df, "m", ["c"]))
    assert t.loc["a"].to_dict() == {"wins": 1, "ties": 1, "cells": 2}
    assert t.loc["b"].to_dict() == {"wins": 0, "ties": 1, "cells": 2}


def grid() -> pd.DataFrame:
    """Three trackers on two courses at 10/20/30 km/h: p = 0.05 v (one gain), q = k (k = 1,
    2, 4), r = 2 k (k = 1, 1.5; diverges at 30 km/h)."""
    rows = []
    i = 0
    for course in ("s", "c"):
        for v in (10.0, 20.0, 30.0):
            for trk, gains, val in [("p", [1.0], 0.05 * v), ("q", [1.0, 2.0, 4.0], 1.0),
                                    ("r", [1.0, 1.5], 2.0)]:  # fmt: skip
                for g in gains:
                    i += 1
                    rows.append({"id": str(i), "course": course, "speed_kmh": v, "tracker": trk,
                                 "tracker.k": g, "scenario": "tracking",
                                 "status": "diverged" if (trk == "r" and v == 30.0) else "ok",
                                 "x": val * g, "settle_distance": 1.0})  # fmt: skip
    return pd.DataFrame(rows)


CLAIMS = """
claims:
  - id: p_best_slow
    quote: p is best at 10 km/h
    where: {speed_kmh: 10}
    best_in: {tracker: p, metric: rms_cte, per: [course]}
  - id: q_best_everywhere
    quote: q is best everywhere
    best_in: {tracker: q, metric: rms_cte, per: [course, speed_kmh]}
  - id: p_grows
    quote: p's error grows with speed
    where: {tracker: p}
    monotonic_in: {metric: rms_cte, along: speed_kmh, direction: increasing, per: [course]}
  - id: q_sensitive
    quote: q is the most sensitive to its gains
    more_sensitive_than: {tracker: q, than: [p, r], metric: rms_cte, per: [course, speed_kmh]}
  - id: q_in_range
    quote: q stays below 3
    where: {tracker: q}
    within_range: {metric: rms_cte, range: [0, 3]}
  - id: r_fails_fast
    quote: r diverges at 30 km/h
    where: {tracker: r, speed_kmh: 30}
    fails_in: {condition: diverged}
  - id: r_similar
    quote: q's error is similar for all k
    where: {tracker: q}
    similar_across: {metric: rms_cte, along: tracker.k, factor: 2}
  - id: nothing_here
    quote: about a course not run
    where: {course: figure_eight}
    within_range: {metric: rms_cte, range: [0, 1]}
"""


def test_each_grammar_word_on_a_known_table(tmp_path: Path):
    f = tmp_path / "c.yaml"
    f.write_text(CLAIMS)
    df = grid().rename(columns={"x": "rms_cte"})
    got = {v.claim.id: (v.verdict, v.numbers) for v in evaluate(load_claims(f), df)}
    assert got["p_best_slow"][0] == HOLDS  # 0.5 against q's best 1.0
    # q: beaten at 10, tied with p at 20 (1.0 each), wins at 30 (p 1.5, r diverged)
    assert got["q_best_everywhere"][0] == PARTLY
    assert got["q_best_everywhere"][1].startswith("q best in 2 of 6 cells, tied in 2")
    assert got["p_grows"][0] == HOLDS
    assert got["q_sensitive"][0] == HOLDS and "q 4×, r 1.5×" in got["q_sensitive"][1]
    assert got["q_in_range"][0] == PARTLY  # k = 4 gives 4
    assert got["r_fails_fast"] == (HOLDS, "4 of 4 runs")
    assert got["r_similar"][0] == NOT  # 4x across k
    assert got["nothing_here"][0] == UNTESTABLE


@pytest.mark.parametrize(
    ("text", "message", "line"),
    [
        ("claims:\n  - id: a\n    quote: x\n    best_on: {tracker: p, metric: rms_cte}\n",
         "claims[0].best_on: unknown grammar word (did you mean 'best_in'?)", 4),
        ("claims:\n  - id: a\n    quote: x\n    best_in: {tracker: p, metric: rms_ct}\n",
         "claims[0].best_in.metric: unknown metric 'rms_ct'", 4),
        ("claims:\n  - id: a\n    quote: x\n    best_in: {tracker: p, metric: rms_cte, pr: [c]}\n",
         "claims[0].best_in.pr: unknown key", 4),
        ("claims:\n  - id: a\n    quote: x\n    best_in: {metric: rms_cte}\n",
         "missing required key 'tracker'", 4),
    ],
)  # fmt: skip
def test_a_bad_claims_file_is_refused_with_file_line_key(tmp_path, text, message, line):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_claims(f)
    assert message in str(exc.value) and exc.value.line == line and exc.value.file == str(f)


def test_report_refuses_a_bad_claims_file_with_exit_2(tmp_path):
    import subprocess
    import sys

    grid().rename(columns={"x": "rms_cte"}).to_parquet(tmp_path / "metrics.parquet")
    f = tmp_path / "bad.yaml"
    f.write_text("claims:\n  - id: a\n    quote: x\n    best_on: {}\n")
    res = subprocess.run([sys.executable, "-m", "pathbench", "report", str(tmp_path), "--claims",
                          str(f)], capture_output=True, text=True)  # fmt: skip
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert f"{f}:4: claims[0].best_on: unknown grammar word" in res.stderr
    assert not (tmp_path / "report").exists() or not any((tmp_path / "report").iterdir())


def test_less_change_than_calls_a_change_within_the_margin_a_tie(tmp_path: Path):
    """less_change_than compares the changes (max/min − 1): 0.16 against 0.20 is smaller by
    20 % (holds); 0.196 against 0.20 by 2 %, inside the 5 % margin (a tie: does not hold)."""
    rows = []
    for trk, lo, hi in (("a", 1.0, 1.16), ("b", 1.0, 1.20), ("c", 1.0, 1.196)):
        for m, val in ((0, lo), (180, hi)):
            row = {"id": f"{trk}{m}", "course": "s", "speed_kmh": 20.0, "tracker": trk}
            row.update({"plant.mass_delta_kg": m, "status": "ok", "settling_time": val})
            rows.append(row)
    f = tmp_path / "c.yaml"
    f.write_text("""
claims:
  - id: a_less
    quote: a changes less than b
    less_change_than: {tracker: a, than: [b], metric: settling_time, across: [plant.mass_delta_kg]}
  - id: c_less
    quote: c changes less than b
    less_change_than: {tracker: c, than: [b], metric: settling_time, across: [plant.mass_delta_kg]}
""")
    got = {v.claim.id: v.verdict for v in evaluate(load_claims(f), pd.DataFrame(rows))}
    assert got == {"a_less": HOLDS, "c_less": NOT}
    # a cell b did not finish is an unbounded change, not a cell left out (PID, which lost 5
    # of 10 cells, showed the smallest change, 1.76×, when they were dropped)
    rows[3]["status"] = "diverged"  # b at +180 kg
    got = {v.claim.id: (v.verdict, v.numbers) for v in evaluate(load_claims(f), pd.DataFrame(rows))}
    assert got["c_less"][0] == HOLDS and "b did not finish a cell" in got["c_less"][1]


def test_better_than_is_the_tie_rule_on_the_pair_over_held_out_cells(tmp_path: Path):
    """Issue 29: better_than took the min over seeds and skipped the variants, and the
    claims counted training cells. Now each comparison is judge() on the two trackers'
    rows (medians over seeds, every variant), on the held-out (split: test) cells only."""
    rows = []
    for split, course in (("train", "s"), ("test", "c"), ("test", "u")):
        for variant in ("nominal", "soft"):
            for seed in range(3):
                a = 0.010 if seed else 0.001  # a's best seed is far better than its median
                b = 0.009
                if course == "u" and variant == "soft":
                    a, b = 0.020, 0.009  # b leads on the soft plant: no win for a
                if split == "train":
                    a, b = 0.001, 0.050  # a wins clearly, but only where it was tuned
                rows += [{"split": split, "course": course, "speed_kmh": 20.0, "tracker": t,
                          "variant": variant, "seed": seed, "status": "ok", "rms_cte": x,
                          "scenario": "tracking"} for t, x in (("a", a), ("b", b))]  # fmt: skip
    df = pd.DataFrame(rows)
    f = tmp_path / "c.yaml"
    f.write_text(
        "claims:\n  - id: a_better\n    quote: a beats b\n"
        "    better_than: {tracker: a, than: [b], metric: rms_cte, per: [course]}\n"
        "  - id: a_better_train\n    quote: a beats b where tuned\n    where: {split: train}\n"
        "    better_than: {tracker: a, than: [b], metric: rms_cte, per: [course]}\n"
    )
    got = {v.claim.id: (v.verdict, v.numbers) for v in evaluate(load_claims(f), df)}
    # held out: c — a's median 10 mm vs b's 9 mm, a tie (1 mm resolution, 11 %: no win);
    # u — b leads on the soft plant: not better either; the min over seeds would say 'a'
    assert got["a_better"][0] == NOT and got["a_better"][1].startswith("better in 0 of 2")
    assert got["a_better_train"] == (HOLDS, "better in 1 of 1 comparisons")


def test_a_tracker_that_lost_seeds_does_not_win_on_its_finished_ones():
    """Issue 29's review: with failed seeds the interval used to collapse to the median,
    which could call a win for a tracker that diverged in 2 of 5 seeds."""
    import numpy as np

    from pathbench.studies.verdicts import judge

    a = [0.10, 0.11, 0.12, np.inf, np.inf]  # median 0.12, two seeds lost
    b = [0.30, 0.31, 0.32, 0.33, 0.34]
    cell = pd.DataFrame({"tracker": ["a"] * 5 + ["b"] * 5, "seed": list(range(5)) * 2,
                         "status": ["ok"] * 3 + ["diverged"] * 2 + ["ok"] * 5,
                         "rms_cte": [*a[:3], 1.0, 1.0, *b]})  # fmt: skip
    v = judge(cell, "rms_cte")
    assert v.basis == "seeds (5)" and v.intervals["a"][1] == float("inf")
    assert v.label == "tie: a ≈ b"
    sure = cell.assign(status="ok", rms_cte=[0.1, 0.11, 0.12, 0.13, 0.14, *b])
    assert judge(sure, "rms_cte").label == "a"
