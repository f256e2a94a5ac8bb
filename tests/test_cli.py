"""The command line: real processes, real exit codes, one-line errors."""

from __future__ import annotations

import inspect
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from pathbench.model.vehicle.params import VEHICLES

ROOT = Path(__file__).parent.parent


def pb(*args, check=None):
    proc = subprocess.run(
        [sys.executable, "-m", "pathbench", *args], capture_output=True, text=True, timeout=120
    )
    if check is not None:
        assert proc.returncode == check, proc.stdout + proc.stderr
    return proc


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (
            ["simulate", "-c", "circle", "-v", "20", "-t", "stanly"],
            "unknown tracker 'stanly' (did you mean 'stanley'?)",
        ),
        (
            ["simulate", "-c", "circel", "-v", "20", "-t", "stanley"],
            "unknown course 'circel' (did you mean 'circle'?)",
        ),
        (
            ["simulate", "-c", "circle", "-v", "20", "-t", "stanley", "--set", "kk=2"],
            "trackers.stanley.kk: unknown parameter (did you mean 'k'?)",
        ),
        (
            ["simulate", "-c", "circle", "-v", "20", "-t", "stanley", "--vset", "mas=900"],
            "--vset.mas: unknown parameter (did you mean 'mass'?)",
        ),
        (
            ["simulate", "-c", "circle", "-v", "20", "-t", "stanley", "--vehicle", "e20"],
            "unknown vehicle 'e20' (did you mean 'e2o'?)",
        ),
        (
            ["simulate", "-c", "circle", "-v", "20", "-t", "stanley", "--set", "k=fast"],
            "trackers.stanley.k: expected a number, got 'fast'",
        ),
        (
            ["simulate", "-c", "circle", "-v", "20", "-t", "stanley", "--sim", "control_hz=33"],
            "--sim.control_hz: the period 1/33 s must be a whole multiple of dt",
        ),
        (["vehicle", "show", "bmw"], "unknown vehicle 'bmw'"),
        (["list", "trackerz"], "cannot list 'trackerz' (did you mean 'trackers'?)"),
    ],
)
def test_bad_input_is_one_line_exit_2(args, needle):
    proc = pb(*args, check=2)
    err = proc.stderr.strip()
    assert "Traceback" not in proc.stderr
    assert len(err.splitlines()) == 1, err
    assert needle in err


def test_bad_vehicle_file_names_file_and_line(tmp_path):
    f = tmp_path / "car.yaml"
    f.write_text("base: e2o\nmass: 950\ncornering: 3\n")
    proc = pb("vehicle", "show", str(f), check=2)
    assert f"{f}:3: cornering: unknown parameter" in proc.stderr


def test_debug_shows_traceback():
    proc = pb("--debug", "list", "trackerz", check=2)
    assert "Traceback" in proc.stderr


def test_simulate_writes_trace_and_plot(tmp_path):
    out, png = tmp_path / "t.parquet", tmp_path / "t.png"
    proc = pb(
        "simulate",
        "-c",
        "lane_change",
        "-v",
        "35",
        "-t",
        "pure_pursuit",
        "--set",
        "k=0.5",
        "--out",
        str(out),
        "--plot",
        str(png),
        check=0,
    )
    assert "rms_cte" in proc.stdout and "ok" in proc.stdout
    tbl = pq.read_table(out)
    assert tbl.num_rows > 100
    # no steps/s: one short run's rate holds its warm-up; the steps and simulated time
    assert "steps/s" not in proc.stdout
    line = next(ln for ln in proc.stdout.splitlines() if "job id" in ln)
    m = re.fullmatch(r"([\d,]+) steps of 0\.01 s \(([\d.]+) s simulated\); job id [0-9a-f]{12} "
                     r"\(the same run in a campaign has this id\)", line)  # fmt: skip
    assert m, line
    steps, t_last = int(m[1].replace(",", "")), tbl.column("t").to_pylist()[-1]
    assert float(m[2]) == pytest.approx(steps * 0.01)
    assert t_last <= steps * 0.01 <= t_last + 0.02 + 1e-9  # the last sample's control period
    assert tbl.schema.field("cte").metadata[b"unit"] == b"m"
    assert tbl.schema.field("steer").metadata[b"unit"] == b"rad"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_step_steer_cli_matches_textbook_gain(tmp_path):
    out = tmp_path / "ss.parquet"
    pb(
        "vehicle",
        "step-steer",
        "e2o",
        "--speed-kmh",
        "50",
        "--steer-deg",
        "1",
        "--duration",
        "10",
        "--tire",
        "linear",
        "--ideal-steer",
        "--out",
        str(out),
        check=0,
    )
    tbl = pq.read_table(out)
    assert set(tbl.column_names) >= {
        "t",
        "x",
        "y",
        "yaw",
        "vx",
        "vy",
        "yaw_rate",
        "steer",
        "lat_accel",
    }
    assert tbl.schema.field("yaw_rate").metadata[b"unit"] == b"rad/s"
    r = tbl.column("yaw_rate").to_pylist()[-1]
    veh = VEHICLES.get("e2o")
    v = 50 / 3.6
    theory = v / (veh.wheelbase + veh.understeer_gradient * v * v)
    assert r / math.radians(1) == pytest.approx(theory, rel=5e-3)


def test_listings_and_show():
    assert "pure_pursuit" in pb("list", "trackers", check=0).stdout
    assert "sinusoid" in pb("list", "courses", check=0).stdout
    assert "rms_cte" in pb("list", "metrics", check=0).stdout
    vehicles = pb("list", "vehicles", check=0).stdout
    assert "bmw320i" in vehicles
    assert "┃ mass [kg] ┃ wheelbase [m] ┃ K_us [rad/(m/s^2)] ┃" in vehicles  # units kept
    show = pb("vehicle", "show", "e2o", check=0).stdout
    assert "understeer_gradient" in show and "characteristic_speed" in show
    from pathbench import __version__

    assert f"pathbench {__version__}" in pb("--version", check=0).stdout


def test_tables_in_a_log_are_never_wrapped():
    """Without a terminal a table is printed at full width: one line per row (rich wrapped
    it at 80 columns, each tracker over 2-5 lines)."""
    from pathbench.control.trackers import TRACKERS

    text = pb("list", "trackers", check=0).stdout
    rows = [ln for ln in text.splitlines() if ln.startswith("│")]
    assert [r.split("│")[1].strip() for r in rows] == sorted(TRACKERS.names())
    assert max(len(r) for r in rows) > 100  # wider than 80 columns, so it could wrap
    assert "max_iter=100 │" in next(r for r in rows if r.startswith("│ mpc "))


def test_shell_completion_prints_a_script_that_completes():
    # typer detects the shell from the process tree (shellingham): run it under bash (a
    # second command, so that bash does not exec it), so that the test does not depend on
    # what started pytest (a detached job has no shell among its parents)
    cmd = f"'{sys.executable}' -m pathbench --show-completion; exit $?"
    proc = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=120)
    script = proc.stdout
    assert "complete -o default -F _pathbench_completion pathbench" in script
    env = {**os.environ, "_PATHBENCH_COMPLETE": "complete_bash"}
    for words, cword, want in (("pathbench si", "1", ["simulate"]),
                               ("pathbench simulate --tr", "2", ["--tracker"]),
                               ("pathbench vehicle s", "2", ["show", "step-steer"])):  # fmt: skip
        proc = subprocess.run([sys.executable, "-m", "pathbench"], capture_output=True,
                              text=True, timeout=60,
                              env={**env, "COMP_WORDS": words, "COMP_CWORD": cword})  # fmt: skip
        assert proc.stdout.split() == want, (words, proc.stdout, proc.stderr)


def _commands():
    """(path, click command) of the app, its groups and every command."""
    import click
    import typer.main

    from pathbench.cli.app import app

    out = []

    def walk(path, cmd):
        out.append((path, cmd))
        if isinstance(cmd, click.Group):
            for name, sub in cmd.commands.items():
                walk((*path, name), sub)

    walk((), typer.main.get_command(app))
    return out


def test_help_is_whole_names_its_values_and_ends_with_examples_that_work():
    """Every ``--help`` (80 columns): no description cut ("..." or "…"), no ``<list[str]>``
    metavar, each command's first docstring line a whole sentence shown whole in its group's
    list, and examples whose options are the command's own and whose campaign files exist."""
    from typer.testing import CliRunner

    from pathbench.cli.app import app

    runner = CliRunner()
    problems = []
    for path, cmd in _commands():
        name = " ".join(("pathbench", *path))
        res = runner.invoke(app, [*path, "--help"], env={"COLUMNS": "80"}, prog_name="pathbench")
        text = res.output
        assert res.exit_code == 0, (name, text)
        described = [ln for ln in text.splitlines() if not ln.startswith("Usage:")]
        if "<list[" in text or "…" in text or any(ln.rstrip().endswith("...") for ln in described):
            problems.append(f"{name}: a cut or a list metavar:\n{text}")
        doc = inspect.cleandoc(cmd.help or "").splitlines()
        if not doc or not doc[0].endswith(".") or (len(doc) > 1 and doc[1].strip()):
            problems.append(f"{name}: first line not a sentence of its own: {doc[:2]}")
        if hasattr(cmd, "commands"):  # a group lists each command's first line, whole
            listed = " ".join(text.split("Commands:")[1].split())
            for sub in cmd.commands.values():
                first = inspect.cleandoc(sub.help or "").splitlines()[0]
                if first not in listed:
                    problems.append(f"{name}: lists {sub.name} without {first!r}")
        ex = [ln.strip() for ln in text.split("Examples:")[-1].splitlines() if ln.strip()]
        if "Examples:" not in text or not ex:
            problems.append(f"{name}: no examples")
        opts = {o for p in cmd.params for o in (*p.opts, *p.secondary_opts)}
        for line in ex:
            words = line.split()
            if words[: len(path) + 1] != ["pathbench", *path]:
                problems.append(f"{name}: example of another command: {line}")
            if hasattr(cmd, "commands"):
                if words[len(path) + 1] not in {*cmd.commands, "COMMAND"}:
                    problems.append(f"{name}: example of no subcommand: {line}")
                continue
            for flag in re.findall(r"(?<![\w-])(--?[a-z][\w-]*)", line):
                if flag not in opts:
                    problems.append(f"{name}: example uses {flag}, not an option: {line}")
            for w in words:
                if w.startswith("campaigns/") and not (ROOT / w).is_file():
                    problems.append(f"{name}: example names a missing file {w}")
    assert not problems, "\n".join(problems)
