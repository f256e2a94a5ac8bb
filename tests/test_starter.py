"""Starting without the checkout: the built-in campaigns by name (``pathbench run smoke``,
``pathbench list campaigns``) and ``pathbench init DIR`` (a campaign, a plugin tracker and
its test, written into a folder of one's own). The installed wheel: tests/test_packaging.py."""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from pathbench.campaign.files import PACKAGE_CAMPAIGNS, builtin_campaigns, campaign_file
from pathbench.campaign.starter import PACKAGE_STARTER, starter_files
from pathbench.core.errors import ConfigError

ROOT = Path(__file__).parent.parent

TINY = """\
name: tiny
courses: [{kind: straight, name: short, length: 30}]
speeds_kmh: [20]
trackers:
  stanley: {k: [1.0, 2.0]}
"""


def pb(*args: str, cwd: Path, check: int | None = 0) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-m", "pathbench", *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd, env=env)  # fmt: skip
    if check is not None:
        assert proc.returncode == check, proc.stdout + proc.stderr
    return proc


def one_line_error(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    return lines[0]


# ------------------------------------------------------------------ built-in campaigns
def test_the_builtin_campaigns_are_the_campaigns_folder():
    names = [n for n, _, _ in builtin_campaigns()]
    assert names == sorted(p.stem for p in (ROOT / "campaigns").glob("*.yaml"))
    assert {"smoke", "paper", "longitudinal", "robustness", "long_drive"} <= set(names)
    studies = {n for n, study, _ in builtin_campaigns() if study}
    assert studies == {"compare", "compare_bmw320i", "compare_quick", "compare_smoke"}
    assert all(desc and "\n" not in desc for _, _, desc in builtin_campaigns())


def test_a_path_wins_over_a_builtin_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert campaign_file("smoke") == PACKAGE_CAMPAIGNS / "smoke.yaml"
    (tmp_path / "smoke").write_text(TINY)
    assert campaign_file("smoke") == Path("smoke")
    with pytest.raises(ConfigError, match=r"^no campaign file or built-in campaign named 'smok' "
                                          r"\(did you mean 'smoke'\?\)$"):  # fmt: skip
        campaign_file("smok")


def test_list_campaigns_names_each_with_the_command_that_runs_it(tmp_path):
    out = pb("list", "campaigns", cwd=tmp_path).stdout
    for name, study, _ in builtin_campaigns():
        assert f"pathbench {'study' if study else 'run'} {name}" in out
    assert "pathbench study compare_smoke" in out and "pathbench run smoke" in out


def test_validate_and_run_take_a_builtin_name_outside_the_checkout(tmp_path):
    """No campaigns/ here: the name is the built-in campaign; a file of that name wins."""
    assert "36 jobs" in pb("validate", "smoke", cwd=tmp_path).stdout
    assert "then 32 evaluation runs" in pb("validate", "compare_smoke", cwd=tmp_path).stdout
    run = pb("run", "smoke", "--out", "out", "--only", "tracker=stanley",
             "--only", "course=lane_change", "--only", "estimator=truth", cwd=tmp_path)  # fmt: skip
    assert "campaign smoke: 36 jobs" in run.stdout
    df = pd.read_parquet(tmp_path / "out" / "metrics.parquet")
    assert len(df) == 2 and (df["status"] == "ok").all() and set(df["tracker"]) == {"stanley"}
    (tmp_path / "smoke").write_text(TINY)
    assert "2 jobs" in pb("validate", "smoke", cwd=tmp_path).stdout


def test_an_unknown_name_or_a_missing_file_is_one_line_exit_2(tmp_path):
    err = one_line_error(pb("run", "smok", cwd=tmp_path, check=None))
    assert err == "pathbench: error: no campaign file or built-in campaign named 'smok' " \
                  "(did you mean 'smoke'?)"  # fmt: skip
    err = one_line_error(pb("validate", "campaigns/smoke.yaml", cwd=tmp_path, check=None))
    assert err == "pathbench: error: campaigns/smoke.yaml: file not found " \
                  "(did you mean the built-in campaign 'smoke'?)"  # fmt: skip
    err = one_line_error(pb("run", "compare_smoke", cwd=tmp_path, check=None))
    assert "this is a study file" in err and "pathbench study" in err


def test_every_builtin_campaign_is_self_contained(tmp_path, monkeypatch):
    """Copied alone (as the wheel ships it, with no courses/ beside it) and loaded from a
    folder without courses/, every built-in campaign and study loads, and the claims files
    they name are in the copy: a course is named, not reached by ../courses/."""
    from pathbench.campaign.schema import load_campaign
    from pathbench.core.yamlio import load
    from pathbench.studies.claims import load_claims
    from pathbench.studies.study import load_study

    copy = tmp_path / "pkg" / "campaign_data"
    shutil.copytree(PACKAGE_CAMPAIGNS, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.chdir(tmp_path)
    for name, study, _ in builtin_campaigns():
        f = copy / f"{name}.yaml"
        n = len(load_study(f).trackers) if study else len(load_campaign(f))
        assert n > 0, name
        claims = load(f).get("claims")
        if claims:
            assert load_claims(copy / claims), name


# ------------------------------------------------------------------ pathbench init
def test_init_writes_the_starter_files_and_says_what_to_run_next(tmp_path):
    out = pb("init", "my_bench", cwd=tmp_path).stdout.splitlines()
    names = [f.name for f in starter_files()]
    assert names == ["campaign.yaml", "pure_pursuit_ff.py", "test_pure_pursuit_ff.py",
                     "tiny_suite.yaml"]  # fmt: skip
    assert out == [f"wrote my_bench/{n}" for n in names] + [
        "next: pathbench run my_bench/campaign.yaml --out my_bench/results",
        "then score the plugin against the built-ins: pathbench evaluate "
        "my_bench/pure_pursuit_ff.py --suite my_bench/tiny_suite.yaml --out "
        "my_bench/results/card",
    ]
    for n in names:
        assert (tmp_path / "my_bench" / n).read_bytes() == (PACKAGE_STARTER / n).read_bytes()
    assert not (tmp_path / "my_bench" / "__init__.py").exists()


def test_init_refuses_to_overwrite_without_force(tmp_path):
    bench = tmp_path / "my_bench"
    bench.mkdir()
    (bench / "campaign.yaml").write_text("mine\n")
    err = one_line_error(pb("init", "my_bench", cwd=tmp_path, check=None))
    assert err == "pathbench: error: my_bench: would overwrite campaign.yaml (give --force to " \
                  "replace it)"  # fmt: skip
    assert (bench / "campaign.yaml").read_text() == "mine\n"
    assert not (bench / "pure_pursuit_ff.py").exists()  # nothing written
    pb("init", "my_bench", "--force", cwd=tmp_path)
    starter = (PACKAGE_STARTER / "campaign.yaml").read_bytes()
    assert (bench / "campaign.yaml").read_bytes() == starter
    err = one_line_error(pb("init", "my_bench", cwd=tmp_path, check=None))
    assert err.endswith("would overwrite campaign.yaml, pure_pursuit_ff.py, "
                        "test_pure_pursuit_ff.py, tiny_suite.yaml (give --force to replace "
                        "them)")  # fmt: skip
    (tmp_path / "a_file").write_text("")
    assert one_line_error(pb("init", "a_file", cwd=tmp_path, check=None)).endswith(
        "a_file: not a folder"
    )


@pytest.mark.slow
def test_the_written_folder_validates_runs_reports_and_tests_outside_the_checkout(tmp_path):
    """From the folder init wrote (cwd there), the campaign validates; the command init
    printed runs it (cwd its parent), with the plugin tracker; the report draws it; and
    ``pytest my_bench`` passes the plugin's own test there."""
    printed = pb("init", "my_bench", cwd=tmp_path).stdout.splitlines()[-2]
    bench = tmp_path / "my_bench"
    assert "12 jobs" in pb("validate", "campaign.yaml", cwd=bench).stdout
    command = shlex.split(printed.removeprefix("next: "))
    assert command[:2] == ["pathbench", "run"]
    pb(*command[1:], cwd=tmp_path)
    df = pd.read_parquet(bench / "results" / "metrics.parquet")
    assert len(df) == 12 and (df["status"] == "ok").all()
    assert set(df["tracker"]) == {"pure_pursuit", "pure_pursuit_ff", "stanley"}
    pb("report", "my_bench/results", cwd=tmp_path)
    md = (bench / "results" / "report" / "report.md").read_text()
    assert "pure_pursuit_ff" in md and "cte_pure_pursuit_ff.png" in md
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "my_bench"], capture_output=True, text=True, timeout=300,
                          cwd=tmp_path, env=env)  # fmt: skip
    assert proc.returncode == 0 and "3 passed" in proc.stdout, proc.stdout + proc.stderr
