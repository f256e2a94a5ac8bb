"""The README stays true: every example in it runs as it says.

* ``text`` blocks of ``$ pathbench …`` lines are examples: each runs (in a scratch folder
  that sees the checkout's campaigns, courses and test files), exits 0 — or 2 where the
  README prints the error, whose first line must then be the README's line, to the letter;
* ``text`` blocks of ``pathbench …`` lines are synopses: each command exists and every
  option they name is an option of that command (its ``--help``);
* ``yaml`` blocks are a campaign (must ``validate``) or a vehicle file (must load);
* ``python`` blocks run, each in a fresh interpreter;
* ``bash`` blocks hold ``make`` targets: each is listed below with the reason this test
  does not run it (CI runs them), so a new one cannot be added without a decision.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")
BLOCKS = re.findall(r"^```(\w*)\n(.*?)^```", README, re.S | re.M)

#: commands in the README that this test does not run, and why
NOT_RUN = {
    "make run": "the main job (the paper campaigns and the compare study, ~5 min): run by "
    "hand; its parts are tested",
    "make test": "this test suite itself",
    "make lint": "run by CI (.ci/run)",
    "make smoke": "run by CI (.ci/run); `pathbench run campaigns/smoke.yaml` is an example here",
    "make bench": "a benchmark, not a test (minutes, machine-dependent figures)",
    "make demo": "`pathbench demo` with all courses (~45 s); the demo example here is shorter",
}

#: files the README's campaign example names, written for its validation
CAMPAIGN_FIXTURES = {
    "my_track.csv": "x,y\n" + "".join(f"{i * 5.0},{(i * 0.4) ** 2 / 10:.3f}\n" for i in range(25)),
    "base.yaml": "sim: {dt: 0.01}\njob_timeout_s: 60\n",
    "my_trackers.py": (
        "from pathbench.trackers.base import TRACKERS\n"
        "from pathbench.trackers.stanley import Stanley\n\n"
        "@TRACKERS.register('my_stanley')\n"
        "class MyStanley(Stanley):\n"
        '    """Stanley under another name (a plugin)."""\n'
    ),
}

#: a drive in the wrong frame: 909.8 m beside the straight (the scoring example's file)
FAR_CSV = "t,x,y,yaw\n" + "".join(f"{i * 0.1:.1f},{i},909.8,0\n" for i in range(100))


def _logical_lines(body: str) -> list[str]:
    """Lines with ``\\`` continuations and indented continuation lines joined."""
    out: list[str] = []
    cont = False
    for raw in body.splitlines():
        line = raw.rstrip()
        if not line:
            cont = False
            continue
        if out and (cont or (raw[:1].isspace() and not out[-1].startswith("$"))):
            out[-1] += " " + line.strip()
        else:
            out.append(line)
        cont = out[-1].endswith("\\")
        if cont:
            out[-1] = out[-1][:-1].rstrip()
    return out


def examples() -> list[tuple[str, list[str]]]:
    """(command, expected output lines) for every ``$ pathbench`` line, in README order."""
    out = []
    for lang, body in BLOCKS:
        lines = _logical_lines(body)
        if lang != "text" or not lines or not lines[0].startswith("$ pathbench"):
            continue
        for line in lines:
            if line.startswith("$ "):
                out.append((line[2:], []))
            else:
                out[-1][1].append(line)
    return out


def synopses() -> list[str]:
    out = []
    for lang, body in BLOCKS:
        lines = _logical_lines(body)
        if lang == "text" and lines and lines[0].startswith("pathbench "):
            out += [ln for ln in lines if ln.startswith("pathbench ")]
    return out


def _pb(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "pathbench", *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd, env=env)  # fmt: skip


def test_the_readme_has_examples_of_every_command():
    ran = {shlex.split(cmd)[1] for cmd, _ in examples()}
    assert {"list", "vehicle", "simulate", "validate", "run", "report", "score", "tune",
            "identify", "match", "analyze", "demo"} <= ran  # fmt: skip
    assert len(synopses()) >= 12


@pytest.mark.slow
def test_readme_examples_run_as_written(tmp_path):
    """In README order (later examples use what earlier ones wrote), in a scratch folder
    that sees the checkout's campaigns, courses and tests."""
    for name in ("campaigns", "courses", "tests"):
        (tmp_path / name).symlink_to(ROOT / name)
    (tmp_path / "far.csv").write_text(FAR_CSV)
    problems = []
    for command, expected in examples():
        args = shlex.split(command)
        assert args[0] == "pathbench"
        proc = _pb(args[1:], tmp_path)
        errors = [e for e in expected if e.startswith("pathbench: error:")]
        if errors:
            first = (proc.stderr.splitlines() or [""])[0]
            if proc.returncode != 2 or first != errors[0]:
                problems.append(f"$ {command}\n  exit {proc.returncode}, printed {first!r}")
        elif proc.returncode != 0 or "Traceback" in proc.stderr:
            problems.append(f"$ {command}\n  exit {proc.returncode}: {proc.stderr[-500:]}")
        elif args[1] == "simulate" and ": ok — " not in proc.stdout:
            # the README says its simulate examples finish their course
            problems.append(f"$ {command}\n  did not finish: {proc.stdout[:300]}")
    assert not problems, "\n".join(problems)


def _help(sub: list[str], cache: dict = {}) -> str:  # noqa: B006 (a cache on purpose)
    key = tuple(sub)
    if key not in cache:
        proc = _pb([*sub, "--help"], ROOT)
        assert proc.returncode == 0, f"pathbench {' '.join(sub)}: {proc.stderr}"
        cache[key] = proc.stdout
    return cache[key]


@pytest.mark.parametrize("line", synopses(), ids=lambda v: v[:50])
def test_readme_synopsis_names_real_options(line):
    line = line.split(" #")[0].split("(see ")[0]  # drop comments and cross-references
    words = line.split()
    sub = words[1:3] if words[1] == "vehicle" else words[1:2]
    text = _help(sub)
    flags = re.findall(r"(?<![\w-])(--?[a-z][\w-]*)", line)
    for flag in flags:
        assert re.search(rf"(?<![\w-]){re.escape(flag)}(?![\w-])", text), (
            f"pathbench {' '.join(sub)} has no option {flag}"
        )


def test_readme_yaml_examples_are_valid(tmp_path):
    from pathbench.claims import load_claims
    from pathbench.study import load_study
    from pathbench.vehicle_files import load_vehicle

    yamls = [body for lang, body in BLOCKS if lang == "yaml"]
    assert len(yamls) >= 4
    for name, text in CAMPAIGN_FIXTURES.items():
        (tmp_path / name).write_text(text)
    for i, body in enumerate(yamls):
        f = tmp_path / f"example_{i}.yaml"
        f.write_text(body)
        if "\nstudy:" in body:
            assert load_study(f).trackers
        elif body.startswith("claims:"):
            assert load_claims(f)
        elif "\nkind:" in body or body.startswith("kind:"):  # a course file
            from pathbench.courses import load_course

            (tmp_path / "circuit.csv").write_text((ROOT / "courses/circuit.csv").read_text())
            course = load_course(f)
            assert course.path.closed and course.path.has_widths, body
        elif "courses:" in body:
            proc = _pb(["validate", str(f)], tmp_path)
            assert proc.returncode == 0, proc.stdout + proc.stderr
            assert "jobs" in proc.stdout
        else:
            load_vehicle(str(f))


def test_readme_python_examples_run(tmp_path):
    blocks = [body for lang, body in BLOCKS if lang == "python"]
    assert blocks
    for body in blocks:
        proc = subprocess.run([sys.executable, "-c", body], capture_output=True, text=True,
                              timeout=120, cwd=tmp_path)  # fmt: skip
        assert proc.returncode == 0, body + proc.stderr


def test_commands_not_run_are_listed_with_a_reason():
    shell = []
    for lang, body in BLOCKS:
        if lang in ("bash", "sh", "shell"):
            shell += [ln.split("#")[0].strip() for ln in body.splitlines() if ln.strip()]
    assert shell, "the README's set-up commands are in a bash block"
    for cmd in shell:
        assert cmd in NOT_RUN, f"README command {cmd!r}: run it in this test or list it in NOT_RUN"
    assert "make run" in shell and "make test" in shell


def test_the_findings_block_is_cut_from_make_runs_reports():
    """The README's "What the benchmark finds" is generated (``make readme``): where make run
    has produced the reports (not in CI's fresh clone, which does not run the 5-minute main
    job), the block must equal what they give; the cutting itself is tested on a small study
    in tests/test_study.py."""
    from pathbench.report.readme import END, START, findings_block

    assert README.count(START) == 1 and README.count(END) == 1
    block = README[README.index(START) : README.index(END) + len(END)]
    compare, paper = ROOT / "results/compare/report", ROOT / "results/paper/report"
    if not (compare / "report.md").is_file() or not (paper / "report.md").is_file():
        pytest.skip("no make run reports in this checkout: run make run, then make readme")
    longitudinal = ROOT / "results/longitudinal/report"
    identify = ROOT / "results/identify/report"
    robustness = ROOT / "results/robustness/report"
    long_drive = ROOT / "results/long_drive/report"
    assert block == findings_block(
        compare, paper, longitudinal, identify, robustness, long_drive
    ), "run make readme after make run"


def test_the_make_run_time_is_generated():
    """The README's duration of make run is what make run recorded (results/run.json)."""
    import json

    from pathbench.report.readme import RUN_END, RUN_START, run_time_text

    assert README.count(RUN_START) == 1 and README.count(RUN_END) == 1
    run = ROOT / "results/run.json"
    if not run.is_file():
        pytest.skip("no results/run.json in this checkout: run make run, then make readme")
    shown = README[README.index(RUN_START) + len(RUN_START) : README.index(RUN_END)]
    assert shown == run_time_text(json.loads(run.read_text())), "run make readme after make run"


def _speed_table():
    import sys

    sys.path.insert(0, str(ROOT / "benchmarks"))
    import speed_table

    return speed_table


def test_the_speed_table_is_generated_from_make_bench():
    """The README's speed table is ``make bench``'s figures (``make readme``): where the
    benchmark has run (results/bench.json; not in CI), the table must equal what they give."""
    st = _speed_table()
    assert README.count(st.START) == 1 and README.count(st.END) == 1
    block = README[README.index(st.START) : README.index(st.END) + len(st.END)]
    want = st.block_from(ROOT)
    if want is None:
        pytest.skip("no results/bench.json in this checkout: run make bench, then make readme")
    assert block == want, "run make readme after make bench"


def test_speed_table_rows_carry_the_measured_figures():
    """The generator on made-up figures: every figure lands in its row, formatted."""
    st = _speed_table()
    bench = {"rk4_step_us": 5.0, "closed_loop_steps_per_s.stanley": 61234.0,
             "closed_loop_steps_per_s.mpc": 16000.0, "ekf_step_us.fused": 2.5,
             "ekf_step_us.numpy": 16.0, "score_samples_per_s": 80000.0,
             "mpc.kinematic.compiled.median_ms": 0.0876, "mpc.kinematic.compiled.p99_ms": 0.2,
             "mpc.dynamic.compiled.median_ms": float("nan"), "peak_rss_mb": 300.0}  # fmt: skip
    base = {"measured": "2026-01-01", "figures": {"closed_loop_steps_per_s.stanley": 50000.0}}
    block = st.speed_block(bench, {"100": 126.0, "2000": 158.0}, base)
    assert block.startswith(st.START) and block.endswith(st.END)
    assert "| 61,234 steps/s | 50,000 steps/s |" in block
    assert "median 0.088 ms, p99 0.200 ms" in block
    assert "not compiled (no C compiler)" in block
    assert "2.50 µs / 16.00 µs" in block and "126 MB / 158 MB" in block
    assert "before (2026-01-01)" in block
