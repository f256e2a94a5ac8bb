"""pathbench evaluate: a plugin file to a score card, end to end on the starter's tiny suite;
the built-ins cached and reused; the card's verdicts equal a study of every tracker at once;
plugins the protocol cannot tune refused with a located line."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest

from pathbench.core.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
STARTER = ROOT / "examples" / "starter"
PLUGIN = STARTER / "pure_pursuit_ff.py"
TINY = STARTER / "tiny_suite.yaml"
SUMMARY = re.compile(
    r"^pure_pursuit_ff: \d+ wins?, \d+ ties?, \d+ loss(es)?.* of 2 held-out tracking cells .*; "
    r"\d+ wins?, .* of 2 held-out recovery cells .*; (tied )?\d(st|nd|rd) of 3 by the tuning "
    r"objective$",
    re.M,
)


def cli(*args: str | Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pathbench", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "COLUMNS": "200"},
    )


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Two calls of the same command: the first computes the built-ins, the second reuses
    them (and the plugin's own folder)."""
    base = tmp_path_factory.mktemp("evaluate")
    out, cache = base / "card", base / "cache"
    args = ["evaluate", PLUGIN, "--suite", TINY, "--out", out, "--cache", cache, "-j", "2"]
    first = cli(*args)
    assert first.returncode == 0, first.stdout + first.stderr
    parts = sorted(p.name for p in cache.rglob("records/part-*.parquet"))
    second = cli(*args)
    assert second.returncode == 0, second.stdout + second.stderr
    return {"out": out, "cache": cache, "first": first, "second": second, "parts": parts}


def test_one_command_gives_a_card_and_one_summary_line(evaluated: dict) -> None:
    out, first = evaluated["out"], evaluated["first"]
    for f in ("scorecard.md", "scorecard.html", "scorecard.json", "scorecard.png"):
        assert (out / f).stat().st_size > 500, f
    assert "Traceback" not in first.stderr
    last = first.stdout.strip().splitlines()[-1]
    assert SUMMARY.match(last), last
    card = json.loads((out / "scorecard.json").read_text())
    assert card["summary"] == last
    html = (out / "scorecard.html").read_text()
    assert "data:image/png;base64" in html and last in html


def test_the_card_names_what_makes_it_comparable(evaluated: dict) -> None:
    import hashlib

    from pathbench import __version__
    from pathbench.results.store import code_digest
    from pathbench.studies.suites import load_suite

    card = json.loads((evaluated["out"] / "scorecard.json").read_text())
    ident, suite = card["identity"], load_suite(TINY)
    assert ident["suite"] == suite.version and ident["suite_digest"] == suite.digest
    assert ident["pathbench"] == __version__ and ident["code"] == code_digest()
    assert ident["plugin_digest"] == hashlib.sha256(PLUGIN.read_bytes()).hexdigest()[:16]
    assert card["suite"]["trackers"] == ["stanley", "pure_pursuit"]
    assert card["suite"]["budget"] == 10 and card["suite"]["replicates"] == 2


def test_the_card_holds_gains_convergence_ranks_and_cost(evaluated: dict) -> None:
    card = json.loads((evaluated["out"] / "scorecard.json").read_text())
    tun = card["tuning"]
    assert set(tun["gains"]) == {"k", "d", "k_ff"}
    assert [r["seed"] for r in tun["replicates"]] == [0, 1]
    assert tun["objective"] == min(r["objective"] for r in tun["replicates"])
    assert all(r["evaluations"] == 10 for r in tun["replicates"])
    ranking = [r["tracker"] for r in card["objective_ranking"]]
    assert sorted(ranking) == ["pure_pursuit", "pure_pursuit_ff", "stanley"]
    js = [r["objective"] for r in card["objective_ranking"]]
    assert js == sorted(js)
    cells = card["cells"]
    assert [(c["scenario"], c["cell"]) for c in cells] == [
        ("tracking", "arc_18m 15"),
        ("tracking", "arc_18m 30"),
        ("recovery", "arc_18m 15"),
        ("recovery", "arc_18m 30"),
    ]
    axes = [
        "nominal",
        "perturbed cars",
        "replicates (2)",
        "true state: all axes",
        "EKF, no GNSS",
        "overall",
    ]
    assert card["axes"] == {"tracking": axes, "recovery": axes}  # the order of the columns
    assert all(set(c["verdicts"]) == set(axes) for c in cells)
    assert all(c["of"] == 3 and 0 <= c["place"] <= 3 for c in cells)  # 0: nobody ranked
    assert sum(card["tally"]["tracking"].values()) == 2
    cost = {r["tracker"]: r for r in card["compute"]}
    assert cost["pure_pursuit_ff"]["loop"] == "Python" and cost["stanley"]["loop"] == "compiled"
    assert all(r["mean [µs]"] > 0 and r["runs"] == 4 for r in card["compute"])


def test_the_second_call_reuses_the_builtins_and_runs_nothing(evaluated: dict) -> None:
    first, second = evaluated["first"].stdout, evaluated["second"].stdout
    assert "not in the cache yet" in first and "taken from the cache" not in first
    assert "taken from the cache" in second and "not in the cache yet" not in second
    assert "starting" not in second  # no pool: no job ran
    parts = sorted(p.name for p in evaluated["cache"].rglob("records/part-*.parquet"))
    assert parts == evaluated["parts"]
    a = json.loads((evaluated["out"] / "scorecard.json").read_text())
    assert a["identity"]["builtins_reused"] is True


def test_the_card_judges_as_one_study_of_every_tracker_would(evaluated: dict, tmp_path) -> None:
    """The built-ins' and the plugin's folders, judged together, give every verdict a study
    of the three trackers at once gives (the same jobs: each tracker is tuned alone)."""
    from pathbench.campaign.files import load_with_includes, located
    from pathbench.results.store import ResultsDir
    from pathbench.studies.robust import held_out_axes, robustness_table
    from pathbench.studies.study import study_from
    from pathbench.studies.study_run import run_study
    from pathbench.studies.summary import read_summary

    raw = load_with_includes(TINY)
    trackers = located(raw["trackers"], {**raw["trackers"], "pure_pursuit_ff": {}})
    study = study_from(located(raw, {**raw, "trackers": trackers, "plugins": [str(PLUGIN)]}), TINY)
    # the two folders' records are copied in first (by job id): a job the one study makes
    # that they lack runs, and any difference in protocol would show as other verdicts
    cache = next(p.parent for p in evaluated["cache"].rglob("suite.json"))
    for src in (cache, evaluated["out"]):
        for sub in ("", "replicates", "conditions/ekf-no-gnss", *[
            str(p.relative_to(src)) for p in (src / "tune").glob("*")
        ]):  # fmt: skip
            if (src / sub).is_dir():
                dest = ResultsDir(tmp_path / sub)
                dest.adopt(ResultsDir(src / sub), list(ResultsDir(src / sub).states()))
    run_study(study, tmp_path, executor="serial")
    df = pd.read_parquet(tmp_path / "metrics.parquet")
    reps = pd.read_parquet(tmp_path / "replicates" / "metrics.parquet")
    cond = pd.read_parquet(tmp_path / "conditions" / "ekf-no-gnss" / "metrics.parquet")
    st = read_summary(tmp_path)
    gains = {t: [r["gains"] for r in v] for t, v in st["replicates"].items()}
    card = json.loads((evaluated["out"] / "scorecard.json").read_text())
    for scen, metric in (("tracking", "rms_cte"), ("recovery", "recovery_distance")):
        axes, cells = held_out_axes(df, reps, [("EKF, no GNSS", "localisation", cond)], gains, scen)
        _, verdicts = robustness_table(axes, cells, metric, 0.05)
        mine = {c["cell"]: c["verdicts"] for c in card["cells"] if c["scenario"] == scen}
        assert mine == {k: {a: v.label for a, v in per.items()} for k, per in verdicts.items()}


def test_an_edited_plugin_is_tuned_again(evaluated: dict, tmp_path) -> None:
    """The plugin's records carry its digest: an edit reruns every job of its study (in this
    process, serially; the registry put back between the two versions), the built-ins come
    from the cache, and the card names the new digest."""
    from pathbench.control.trackers import TRACKERS
    from pathbench.results.store import ResultsDir
    from pathbench.studies.evaluate import evaluate, plugin_tracker
    from pathbench.studies.suites import load_suite

    suite, plugin, out = load_suite(TINY), tmp_path / "pp_ff.py", tmp_path / "card"
    src = PLUGIN.read_text().replace('"pure_pursuit_ff"', '"pp_ff"')
    codes, digests = [], []
    for version in (src, src.replace("default=2.0,", "default=2.5,")):  # d's start point
        snap = TRACKERS.snapshot()
        plugin.write_text(version)
        plug = plugin_tracker(plugin, None, suite)
        ev = evaluate(plug, suite, out, cache=evaluated["cache"], executor="serial")
        states = ResultsDir(out).states()
        codes.append({st["code"] for st in states.values()})
        digests.append(ev.plugin.digest)
        TRACKERS.restore(snap)
    first, second = codes
    assert len(first) == len(second) == 1 and first != second  # every record made again
    assert ev.reused and digests[0] != digests[1]


BAD_PLUGINS = {
    "no_bounds": (
        """
        from dataclasses import dataclass
        from pathbench.control.trackers.base import TRACKERS, Tracker

        @TRACKERS.register("untunable")
        class Untunable(Tracker):
            @dataclass(frozen=True)
            class Params:
                k: float = 1.0

            def steer(self, obs, path):
                return -self.params.k * self.project(obs.x, obs.y, path).cte
        """,
        r"untunable_\w+\.py:7: untunable\.Params: tracker 'untunable' declares no search range "
        r"for its gains \(k\): .* \(add metadata=\{\"tune\": \(low, high\)\}",
    ),
    "no_params": (
        """
        from pathbench.control.trackers.base import TRACKERS, Tracker

        @TRACKERS.register("paramless")
        class Paramless(Tracker):
            def steer(self, obs, path):
                return 0.0
        """,
        r"paramless_\w+\.py:4: paramless\.Params: tracker 'paramless' has no Params dataclass",
    ),
    "no_tracker": ("x = 1\n", r"\.py:1: registers no tracker \(decorate a Tracker subclass"),
    "syntax": ("def (:\n", r"\.py:1: plugin failed to load: SyntaxError: invalid syntax$"),
}


def in_process(capsys: pytest.CaptureFixture, *args: str | Path) -> tuple[int, str]:
    """``pathbench ARGS`` in this process (the same app and error handling, no start-up):
    the exit code and stderr."""
    from pathbench.cli.app import app

    with pytest.raises(SystemExit) as exc:
        app(args=[str(a) for a in args], prog_name="pathbench")
    return exc.value.code, capsys.readouterr().err


@pytest.mark.parametrize("case", list(BAD_PLUGINS))
def test_a_plugin_the_protocol_cannot_tune_is_refused_in_one_located_line(case, tmp_path, capsys):
    source, expect = BAD_PLUGINS[case]
    name = {"no_bounds": "untunable", "no_params": "paramless"}.get(case, case)
    f = tmp_path / f"{name}_{case}.py"
    f.write_text(textwrap.dedent(source).lstrip("\n"))
    code, err = in_process(
        capsys, "evaluate", f, "--suite", TINY, "--out", tmp_path / "o", "--cache", tmp_path / "c"
    )
    assert code == 2, err
    assert "Traceback" not in err
    line = err.strip()
    assert "\n" not in line
    assert re.search(expect, line), line
    assert not (tmp_path / "c").exists()  # refused before anything ran


def test_bad_options_are_refused_in_one_line(tmp_path, capsys) -> None:
    code, err = in_process(capsys, "evaluate", PLUGIN, "--suite", "standrad")
    assert code == 2 and "unknown suite 'standrad' (did you mean" in err
    code, err = in_process(capsys, "evaluate", PLUGIN, "--suite", TINY, "--budget", "7")
    assert code == 2 and "--budget: must be a whole number of generations" in err
    code, err = in_process(capsys, "evaluate", PLUGIN, "--suite", TINY, "--tracker", "pp_f")
    assert code == 2 and "no tracker 'pp_f' in this file" in err
    code, err = in_process(capsys, "evaluate", tmp_path / "missing.py", "--suite", TINY)
    assert code == 2 and "plugin file not found" in err


def test_a_plugin_named_like_a_suite_label_is_refused() -> None:
    from pathbench.studies.evaluate import plugin_tracker
    from pathbench.studies.suites import load_suite

    suite = load_suite("quick")
    src = PLUGIN.read_text().replace('"pure_pursuit_ff"', '"mpc_dynamic"')
    f = Path(os.environ.get("TMPDIR", "/tmp")) / f"label_clash_{os.getpid()}.py"
    f.write_text(src)
    try:
        with pytest.raises(ConfigError, match="has the name of a built-in of suite quick-v1"):
            plugin_tracker(f, None, suite)
    finally:
        f.unlink()


def test_the_tutorials_refusal_is_the_programs(tmp_path) -> None:
    """docs/tutorial.md prints the refusal of a tracker without search ranges: it is the
    line the program prints for such a file (its Params class on line 7)."""
    doc = (ROOT / "docs" / "tutorial.md").read_text(encoding="utf-8")
    shown = re.search(r"^pathbench: error: my_law\.py:7: .*$", doc, re.M).group(0)
    src = textwrap.dedent(BAD_PLUGINS["no_bounds"][0]).lstrip("\n")
    (tmp_path / "my_law.py").write_text(src.replace("untunable", "my_law"))
    out = subprocess.run(
        [sys.executable, "-m", "pathbench", "evaluate", "my_law.py", "--suite", str(TINY)],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 2
    assert out.stderr.strip() == shown


def test_failed_builtins_are_said_at_every_reuse(evaluated: dict, tmp_path) -> None:
    """A cache made with failed jobs is reused with a one-line warning naming
    --rerun-failed; given it, the built-ins' study runs again instead of being taken."""
    import shutil

    from pathbench.core.errors import PathbenchWarning
    from pathbench.studies.evaluate import builtins_results
    from pathbench.studies.suites import cache_folder, load_suite

    suite = load_suite(TINY)
    src = cache_folder(suite, evaluated["cache"])
    dest = cache_folder(suite, tmp_path)
    shutil.copytree(src, dest)
    info = json.loads((dest / "suite.json").read_text())
    (dest / "suite.json").write_text(json.dumps({**info, "exit_code": 3}))
    with pytest.warns(PathbenchWarning, match=r"failed when it was computed.*--rerun-failed"):
        folder, reused, _ = builtins_results(suite, {}, cache=tmp_path)
    assert reused and folder == dest
    folder, reused, info = builtins_results(
        suite, {"executor": "serial", "rerun_failed": True}, cache=tmp_path
    )
    assert not reused and info["exit_code"] == 0


def test_out_must_be_the_evaluations_own_folder(evaluated: dict, tmp_path) -> None:
    """--out refuses a folder of other results and the cache (unless --force); the
    evaluation's own folder is taken again."""
    from pathbench.studies.evaluate import claim_out, plugin_tracker
    from pathbench.studies.suites import load_suite

    suite = load_suite(TINY)
    plug = plugin_tracker(PLUGIN, None, suite)
    claim_out(evaluated["out"], plug, suite)  # its own: a rerun
    other = tmp_path / "campaign"
    other.mkdir()
    (other / "metrics.parquet").write_text("x")
    with pytest.raises(ConfigError, match=r"holds other results.*give --force"):
        claim_out(other, plug, suite)
    claim_out(other, plug, suite, force=True)
    with pytest.raises(ConfigError, match="inside the built-ins' cache"):
        claim_out(evaluated["cache"] / "x", plug, suite, cache=evaluated["cache"])
