"""The README and the docs stay true: every example in them runs as it says.

The pages are README.md and every page of docs/ (the generated references aside: their
own test is tests/test_docs.py); below, "the README" is all of them, in that order.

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

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
#: the README and the docs pages (the generated references aside), in this order
PAGES = [
    ROOT / "README.md",
    *sorted(p for p in (ROOT / "docs").rglob("*.md") if "reference" not in p.parts),
]
README = "\n".join(p.read_text(encoding="utf-8") for p in PAGES)
BLOCKS = re.findall(r"^```(\w*)\n(.*?)^```", README, re.S | re.M)

#: commands in the README that this test does not run, and why
NOT_RUN = {
    "make run": "the main job (the paper campaigns and the comparison study in brief, ~6 min): "
    "run by hand; its parts are tested",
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
        "from pathbench.control.trackers.base import TRACKERS\n"
        "from pathbench.control.trackers.stanley import Stanley\n\n"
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
    from pathbench.model.vehicle_files import load_vehicle
    from pathbench.studies.claims import load_claims
    from pathbench.studies.study import load_study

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
            from pathbench.model.courses import load_course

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


def _speed_table():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import speed_table

    return speed_table


def _pages_into(root: Path) -> None:
    """A copy of the README and the docs pages under *root*."""
    for p in PAGES:
        dest = root / p.relative_to(ROOT)
        dest.parent.mkdir(parents=True, exist_ok=True)
        dest.write_text(p.read_text(encoding="utf-8"), encoding="utf-8")


def _pages_of(root: Path) -> str:
    return "\n".join((root / p.relative_to(ROOT)).read_text(encoding="utf-8") for p in PAGES)


def _update_readme(root: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "tools/update_readme.py"),
                           "--root", str(root), *args],
                          capture_output=True, text=True, timeout=120)  # fmt: skip


def test_the_generated_blocks_have_their_markers_once():
    """make readme finds each generated block of the README between its two markers."""
    from pathbench.report import readme as rd

    st = _speed_table()
    for a, b in ((rd.START, rd.END), (rd.HEAD_START, rd.HEAD_END), (rd.RUN_START, rd.RUN_END),
                 (rd.TEST_START, rd.TEST_END), (rd.STUDY_START, rd.STUDY_END),
                 (st.START, st.END)):  # fmt: skip
        assert README.count(a) == 1 and README.count(b) == 1
        assert README.index(a) < README.index(b)
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert rd.HEAD_START in readme and len(readme.splitlines()) <= 150  # the README is short


def test_the_suite_does_not_compare_the_readme_with_this_machines_results():
    """Regression (issue 27): after a user's own make run, make test stayed red because tests
    compared the committed README with the user's results/ (another machine's timings).
    Those checks are ``make readme-check``'s; no test reads the checkout's results/."""
    here = Path(__file__).parent
    reads = re.compile(r"ROOT\s*/\s*[\"']results")
    offending = [p.name for p in here.glob("test_*.py") if reads.search(p.read_text("utf-8"))]
    assert offending == []
    make = (ROOT / "Makefile").read_text(encoding="utf-8")
    assert re.search(r"^readme-check:.*\n\t.*tools/update_readme.py --check", make, re.M)


def test_readme_check_fails_on_another_run_time_and_passes_after_make_readme(tmp_path):
    """make readme-check on a checkout whose results/run.json is not the README's: exit 1
    naming the block; make readme splices it; the check then passes."""
    (tmp_path / "results").mkdir()
    (tmp_path / "campaigns").symlink_to(ROOT / "campaigns")  # the job counts' campaigns
    _pages_into(tmp_path)
    run = {"wall_s": 1304.0, "study_s": 628.0, "date": "2026-12-18"}
    (tmp_path / "results/run.json").write_text(json.dumps(run), encoding="utf-8")
    from pathbench.report.readme import run_time_text

    if run_time_text(run) in README:  # pragma: no cover - the README would need these figures
        pytest.skip("the README happens to show this run time")
    bad = _update_readme(tmp_path, "--check")
    assert bad.returncode == 1, bad.stdout + bad.stderr
    assert "make run time (results/run.json)" in bad.stdout and "make readme" in bad.stdout
    assert _pages_of(tmp_path) == README  # nothing written
    done = _update_readme(tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    assert run_time_text(run) in _pages_of(tmp_path)
    assert _update_readme(tmp_path, "--check").returncode == 0


def test_readme_check_without_results_says_what_to_run(tmp_path):
    (tmp_path / "campaigns").symlink_to(ROOT / "campaigns")
    _pages_into(tmp_path)
    out = _update_readme(tmp_path, "--check")
    assert out.returncode == 1 and "run make run" in out.stdout


def test_speed_table_rows_carry_the_measured_figures():
    """The generator on made-up figures: every figure lands in its row, formatted."""
    st = _speed_table()
    bench = {"rk4_step_us": 5.0, "closed_loop_steps_per_s.stanley": 61234.0,
             "closed_loop_steps_per_s.mpc": 16000.0, "ekf_step_us.fused": 2.5,
             "ekf_step_us.numpy": 16.0, "score_samples_per_s": 80000.0,
             "mpc.kinematic.sqp.median_ms": 0.0276, "mpc.kinematic.sqp.p99_ms": 0.06,
             "mpc.kinematic.sqp.vs_qrqp": 0.23, "mpc.kinematic.qrqp.median_ms": 0.12,
             "mpc.kinematic.qrqp.p99_ms": 0.2, "mpc.dynamic.qrqp.median_ms": float("nan"),
             "loop_pairs.stanley.compiled": 500000.0, "loop_pairs.stanley.python": 62500.0,
             "loop_pairs.stanley.ratio": 8.0, "peak_rss_mb": 300.0}  # fmt: skip
    base = {"measured": "2026-01-01", "figures": {"closed_loop_steps_per_s.stanley": 50000.0,
                                                  "study.total": 200.0}}  # fmt: skip
    block = st.speed_block(bench, {"100": 126.0, "2000": 158.0}, base,
                           {"studies": {"compare": 240.0}})  # fmt: skip
    assert "| 240.0 s: 1.20× the study before issue 29 on the code before | 200.0 s |" in block
    assert block.startswith(st.START) and block.endswith(st.END)
    assert "| 61,234 steps/s | 50,000 steps/s |" in block
    assert "median 0.028 ms, p99 0.060 ms; 0.23× qrqp's median" in block
    assert "median 0.120 ms, p99 0.200 ms" in block
    assert "not compiled (no C compiler)" in block
    assert "500,000 steps/s / 62,500 steps/s: 8.0×" in block
    assert "2.50 µs / 16.00 µs" in block and "126 MB / 158 MB" in block
    assert "before (2026-01-01)" in block


def test_the_declared_license_is_shipped():
    """Regression (issue 27): pyproject declared MIT but the checkout had no LICENSE file."""
    import tomllib

    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert meta["license"] == "MIT" and text.startswith("MIT License")
    assert "Permission is hereby granted, free of charge" in text
    assert meta["license-files"] == ["LICENSE"]  # so the wheel and sdist carry it


def test_job_counts_in_the_readme_are_the_campaigns():
    """Regression (issue 27): the README said the smoke campaign has 28 jobs when it had 36.
    Every job count the README gives is a marker that make readme fills from the campaign
    file; here each must equal the campaign as it loads now."""
    from pathbench.report.readme import JOBS, job_count_text

    marks = list(JOBS.finditer(README))
    assert {m["path"] for m in marks} >= {"campaigns/smoke.yaml", "campaigns/robustness.yaml"}
    for m in marks:
        assert m["n"] == job_count_text(ROOT / m["path"]), f"run make readme ({m['path']})"


#: figures of a measurement, which go stale when typed: a README line outside the generated
#: blocks and the code blocks must not carry one (they belong in a generated block)
TYPED = (r"\d[\d,.]* s at `?-j", r"\d[\d,.]* (steps|jobs)/s", r"\(measured",
         r"\b\d+ of the \d+ (runs|jobs)\b", r"\b\d+(\.\d+)? s per (loop|job|run)\b")  # fmt: skip


def _prose(text: str) -> str:
    from pathbench.report.readme import (
        END,
        HEAD_END,
        HEAD_START,
        RUN_END,
        RUN_START,
        START,
        TEST_END,
        TEST_START,
    )  # fmt: skip

    st = _speed_table()
    text = re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)
    for a, b in ((START, END), (RUN_START, RUN_END), (TEST_START, TEST_END), (st.START, st.END),
                 (HEAD_START, HEAD_END)):  # fmt: skip
        text = re.sub(re.escape(a) + ".*?" + re.escape(b), "", text, flags=re.S)
    return text


def test_the_readme_types_no_measured_figures():
    """Regression (issue 27): typed figures disagreed with the program (the robustness
    campaign "60 s at -j 2" beside its own speed table's 29.9 s). A campaign's job count
    outside a marker, or a timing outside the generated blocks, fails here."""
    prose = _prose(README)
    hits = [ln for ln in prose.splitlines() if any(re.search(p, ln) for p in TYPED)]
    assert hits == []
    # a job count in a paragraph that names a campaign file is that campaign's marker
    for para in re.split(r"\n\s*\n", re.sub(r"<!-- jobs:\S+ -->[^<]*<!-- /jobs -->", "", prose)):
        if re.search(r"campaigns/\w+\.yaml", para):
            assert not re.search(r"\b\d[\d,]* jobs\b", para), para
    assert _prose("ran 60 s at `-j 2`, 3,700 steps/s") and [
        p for p in TYPED if re.search(p, "ran 60 s at `-j 2`, 3,700 steps/s")
    ]
