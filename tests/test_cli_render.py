"""What the command line prints: progress lines, their pace and ETA, tuning lines, and
tables whose headers keep their units (a fake clock, the real console settings)."""

from __future__ import annotations

import io
from collections import Counter

import pandas as pd
import pytest

from pathbench.cli import render as cli_render
from pathbench.cli.render import Pace, RichProgress, TuningLines, show


@pytest.fixture
def out(monkeypatch):
    """What the commands print, through a console made as the real one is (no terminal)."""
    buf = io.StringIO()
    monkeypatch.setattr(cli_render, "console", cli_render.make_console(buf))
    return buf


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _run(progress: RichProgress, clock: Clock, finish_times: list[float]) -> None:
    counts: Counter[str] = Counter()
    for t in finish_times:
        clock.now = t
        counts["ok"] += 1
        progress.update({"status": "ok"}, counts)


def test_no_eta_until_the_pace_means_something_then_the_pace_past_start_up(out):
    """101 jobs on 2 workers: the first finishes 7 s after the start (the pool's start-up
    and a long first job), then one every 0.5 s. No rate or ETA until 4 jobs (2 × workers)
    have finished after the first one, over at least 2 s; then 2.0 jobs/s, the pace since
    the first job (the all-in rate, 5 jobs in 9 s, would give 0.56 jobs/s and 173 s)."""
    clock = Clock()
    progress = RichProgress(False, clock=clock)
    progress.EVERY_S = 0.0  # a line at every job
    progress.start(101, 0, 2, "process")
    _run(progress, clock, [7.0 + 0.5 * i for i in range(6)])
    lines = out.getvalue().splitlines()
    assert lines[0] == "starting 2 workers for 101 jobs"  # said at once, before any job
    jobs = lines[1:]
    assert len(jobs) == 6
    for ln in jobs[:4]:
        assert "eta" not in ln and "jobs/s" not in ln, ln
    assert jobs[0] == ("running: 1/101 jobs (1 %) · ok 1 · diverged 0 · timeout 0 · failed 0 · "
                       "7.0 s elapsed")  # fmt: skip
    assert jobs[4].endswith("9.0 s elapsed · 2.0 jobs/s · eta 48 s")  # 96 left at 2.0/s
    assert jobs[5].endswith("9.5 s elapsed · 2.0 jobs/s · eta 48 s")  # 95 left at 5 / 2.5 s


def test_the_last_line_says_done_and_long_etas_read_in_minutes(out):
    clock = Clock()
    progress = RichProgress(False, clock=clock)
    progress.EVERY_S = 0.0
    progress.start(3, 0, 1, "serial")
    _run(progress, clock, [1.0, 2.0, 3.0])
    lines = out.getvalue().splitlines()
    assert lines[0] == "running 3 jobs in this process"
    assert lines[-1].startswith("running: 3/3 jobs (100 %) · ok 3")
    assert lines[-1].endswith("3.0 s elapsed · done")
    assert [cli_render.duration(s) for s in (4.24, 42.4, 424.0, 4240.0, 42400.0)] == [
        "4.2 s", "42 s", "7 min", "71 min", "11.8 h"]  # fmt: skip


def test_pace_waits_for_every_worker():
    """With 4 workers their first jobs end together: quick finishes say nothing about the
    pace; it takes 8 jobs after the first (2 × workers) and 2 s."""
    pace = Pace(workers=4)
    for i, t in enumerate([5.0, 5.01, 5.02, 5.03, 5.5, 6.0, 6.2, 6.4, 6.6]):
        pace.tick(t)
        assert pace.rate is None, i  # the last: 8 jobs after the first, but in 1.6 s
    assert pace.eta(10) is None
    pace.tick(7.2)
    assert pace.since_first == 9
    assert pace.rate == pytest.approx(9 / 2.2)
    assert pace.eta(90) == pytest.approx(22.0)


@pytest.mark.parametrize(
    ("skipped", "reused", "said"),
    [
        (105, (105, "this study's tuning"), "105 jobs reused from this study's tuning"),
        (120, (105, "this study's tuning"),
         "105 jobs reused from this study's tuning; 15 more of 952 jobs already done: resuming"),
        (120, None, "120 of 952 jobs already done: resuming"),
        (952, None, "all 952 jobs already done: nothing to run"),
        (0, None, ""),
    ],
)  # fmt: skip
def test_what_a_run_says_of_the_jobs_it_does_not_run(out, skipped, reused, said):
    progress = RichProgress(True)  # quiet: no progress, but this is still said
    if reused:
        progress.reused(*reused)
    progress.start(952, skipped, 2, "process")
    assert out.getvalue().splitlines()[:1] == ([said] if said else [])


def test_tuning_lines_give_evaluations_best_elapsed_and_an_eta_past_the_first_generation():
    from pathbench.studies.optimiser import Generation

    lines: list[str] = []
    show_line = TuningLines(lines.append)
    # the first generation holds the start-up (10 s), the next take 4 s each
    for i, (t, best) in enumerate([(10.0, -3.1), (14.0, -3.4), (18.0, -3.4), (26.0, -3.5)]):
        show_line(Generation("stanley", i, 3, 8 * (i + 1), 32, t, best))
    assert lines == [
        "  stanley: 8/32 evaluations (generation 1 of 4) · best J -3.100 · 10 s elapsed",
        "  stanley: 16/32 evaluations (generation 2 of 4) · best J -3.400 · 14 s elapsed · "
        "eta 8.0 s",
        "  stanley: 24/32 evaluations (generation 3 of 4) · best J -3.400 · 18 s elapsed · "
        "eta 4.0 s",
        "  stanley: 32/32 evaluations (generation 4 of 4) · best J -3.500 · 26 s elapsed · done",
    ]  # fmt: skip


def test_tables_keep_units_in_brackets_and_are_never_wrapped(out):
    """rich markup took ``[km/h]`` for a style and dropped it; a log wrapped at 80 columns."""
    tbl = cli_render.new_table("t", "speed [km/h]", "delay margin [s]", "K_us [rad/(m/s^2)]",
                               "description")  # fmt: skip
    tbl.add_row("20", "0.11", "0.0028", "a long description " * 8)
    show(tbl)
    lines = out.getvalue().splitlines()
    assert "┃ speed [km/h] ┃ delay margin [s] ┃ K_us [rad/(m/s^2)] ┃" in lines[2]
    rows = [ln for ln in lines if ln.startswith("│")]
    assert len(rows) == 1 and len(rows[0]) > 160


def _analysis(sweep: str | None) -> object:
    from pathbench.analysis.stability import Analysis
    from pathbench.model.vehicle.params import VEHICLES

    values = [1.0, 3.0] if sweep else [None]
    rows = [{"speed_kmh": v, "stable": True, "rho": 0.97, "zeta": 0.5,
             "phase_margin_deg": 30.0, "delay_margin": 0.1, **({sweep: g} if sweep else {})}
            for v in (10.0, 20.0) for g in values]  # fmt: skip
    return Analysis("stanley", {}, VEHICLES.get("e2o"), sweep, 0.0, "dynamic", 0.02,
                    pd.DataFrame(rows))  # fmt: skip


@pytest.mark.parametrize(
    ("sweep", "header"),
    [
        (None, "┃ speed [km/h] ┃ stable ┃ rho [-] ┃ ζ [-] ┃ phase margin [deg] ┃ "
               "delay margin [s] ┃"),
        ("k", "┃ speed [km/h] ┃ stable from [1/s] ┃ stable to [1/s] ┃"),  # Stanley's k unit
        ("extra_steer_delay", "┃ speed [km/h] ┃ stable from [s] ┃ stable to [s] ┃"),
    ],
)  # fmt: skip
def test_analyze_table_headers_carry_units(out, sweep, header):
    from pathbench.cli.analyze import stability_table

    show(stability_table(_analysis(sweep)))
    lines = out.getvalue().splitlines()
    assert " ".join(lines[2].split()) == header
    assert len([ln for ln in lines if ln.startswith("│")]) == 2  # one row per speed


def test_match_table_headers_carry_units(out):
    from pathbench.cli.speed import match_table
    from pathbench.longitudinal.matched import Match

    ref = {"settling_time": 3.24, "rise_time": 2.42, "overshoot": 1.42}
    m = Match("adaptive_pid", "pid", ref, {"kp": 1.9}, {**ref, "settling_time": 3.2}, 0.0176,
              20, 0)  # fmt: skip
    show(match_table(m, "pid_matched"))
    lines = out.getvalue().splitlines()
    assert lines[0] == ("pid matched to adaptive_pid on the nominal car (20 evaluations, "
                        "J = 0.0176; settling time -1.2%)")  # fmt: skip
    assert " ".join(lines[2].split()) == (
        "┃ speed controller ┃ settling_time [s] ┃ rise_time [s] ┃ overshoot [%] ┃"
    )
    assert " ".join(lines[4].split()) == "│ adaptive_pid │ 3.24 │ 2.42 │ 1.42 │"
    assert " ".join(lines[5].split()) == "│ pid_matched │ 3.2 │ 2.42 │ 1.42 │"
