"""Closed tracks and track files: periodic splines, laps, widths as the lane, bad files."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pathbench as pb
from pathbench.core.errors import ConfigError
from pathbench.model.courses import build_course, course_spec, load_course, read_track_csv
from pathbench.model.path import Path, WaypointError, wrap_angle
from pathbench.sim.loop import simulate
from pathbench.sim.metrics import METRICS, MetricContext
from pathbench.sim.runspec import RunSpec
from pathbench.sim.trace import END_OF_COURSE, Trace


def _track_points(n: int = 72, spacing_glitch: bool = False) -> np.ndarray:
    """A non-convex closed track (a peanut, curvature of both signs, ~300 m), sampled
    ~4 m apart, first point not repeated — as published track files are."""
    th = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    r = 50.0 * (1.0 + 0.3 * np.cos(2 * th))
    return np.column_stack([r * np.cos(th), r * np.sin(th)])


def _write_track(tmp_path, pts: np.ndarray, widths: bool = True, name: str = "t.csv"):
    f = tmp_path / name
    rows = "".join(
        f"{x:.4f},{y:.4f},{4.0 + 0.5 * math.sin(i / 5):.3f},{3.5:.3f}\n" if widths
        else f"{x:.4f},{y:.4f}\n" for i, (x, y) in enumerate(pts)
    )  # fmt: skip
    head = "# x_m,y_m,w_tr_right_m,w_tr_left_m\n" if widths else "# x_m,y_m\n"
    f.write_text(head + rows)
    return f


def test_a_closed_track_is_periodic_with_continuous_heading_and_curvature_at_the_seam():
    pts = _track_points()
    p = Path.from_waypoints(pts[:, 0], pts[:, 1], closed=True)
    assert p.closed
    k = p.sample(0.5)["curvature"]
    assert k.min() < -0.005 < 0.005 < k.max()  # both signs
    eps = 1e-7
    before, after = p.evaluate(p.length - eps), p.evaluate(eps)
    assert math.hypot(before[0] - after[0], before[1] - after[1]) < 1e-6
    assert abs(wrap_angle(before[2] - after[2])) < 1e-6
    assert abs(before[3] - after[3]) < 1e-6
    # beyond the end a closed path goes on round, not straight along its tangent
    assert p.evaluate(p.length + 10.0) == pytest.approx(p.evaluate(10.0), abs=1e-9)
    three = p.repeat(3)
    assert three.laps == 3 and three.lap_length == pytest.approx(p.length)
    assert three.length == pytest.approx(3 * p.length)
    for seam in (p.length, 2 * p.length):
        a, b = three.evaluate(seam - eps), three.evaluate(seam + eps)
        assert abs(wrap_angle(a[2] - b[2])) < 1e-6 and abs(a[3] - b[3]) < 1e-6


def test_projection_walks_across_the_seam_and_the_global_search_keeps_the_lap():
    pts = _track_points()
    p = Path.from_waypoints(pts[:, 0], pts[:, 1], closed=True).repeat(3)
    lap = p.lap_length
    x, y = p.position(lap + 0.7, 0.3)  # just past the first seam, 0.3 m to the left
    walked = p.project(x, y, lap - 2.0)
    assert walked.s == pytest.approx(lap + 0.7, abs=1e-6)
    assert walked.cte == pytest.approx(0.3, abs=1e-6)
    # far from the hint (beyond the window): the global search, in the hint's lap
    x, y = p.position(2 * lap + 100.0, -0.2)
    far = p.project(x, y, 2 * lap + 40.0)
    assert far.s == pytest.approx(2 * lap + 100.0, abs=1e-6)
    assert p.project(x, y, None).s == pytest.approx(100.0, abs=1e-6)  # no hint: lap one
    # behind the start line: the end of the last lap, as a negative s (not the far end)
    x, y = p.position(-1.5)
    assert p.project(x, y, 0.0).s == pytest.approx(-1.5, abs=1e-6)


def test_a_run_of_three_laps_completes_with_no_jump_at_the_seams():
    pts = _track_points()
    course = build_course("waypoints", {"points": pts.tolist(), "closed": True, "laps": 3})
    res = simulate(RunSpec.create(course=course, speed_kmh=20, tracker="stanley",
                                  vehicle=pb.load_vehicle("e2o")))  # fmt: skip
    tr, m = res.trace, res.metrics
    assert res.status == "ok" and res.trace.meta["reason"] == END_OF_COURSE
    assert m["completion"] == 1.0
    s, cte, dist = np.asarray(tr["s"]), np.asarray(tr["cte"]), np.asarray(tr["dist"])
    ds = np.diff(s)
    assert np.all(ds > 0) and ds.max() < 1.5 * np.median(ds)  # s runs on through both seams
    assert dist[-1] == pytest.approx(course.length, rel=0.01)
    lap = course.path.lap_length
    step = np.max(np.abs(np.diff(cte)))
    for seam in (lap, 2 * lap):
        j = int(np.searchsorted(s, seam))
        assert abs(cte[j] - cte[j - 1]) <= step  # nothing special happens at the seam
    # laps two and three are the same periodic motion: cte against s modulo the lap agree
    grid = np.linspace(20.0, lap - 20.0, 200)
    lap2 = np.interp(grid + lap, s, cte)
    lap3 = np.interp(grid + 2 * lap, s, cte)
    assert np.max(np.abs(lap3 - lap2)) < 1e-3


def test_a_track_file_with_a_comment_header_and_widths_loads_and_its_widths_reach_the_metrics(
    tmp_path,
):
    f = _write_track(tmp_path, _track_points())
    tr = read_track_csv(f)
    assert tr.left is not None and tr.right is not None
    assert tr.left[0] == 3.5 and tr.right[0] == 4.0
    c = build_course("waypoints", {"file": str(f), "closed": True})
    p = c.path
    assert p.has_widths and p.closed
    left, right = p.widths(np.array([0.0, p.length + 0.0]))
    assert left == pytest.approx([3.5, 3.5]) and right == pytest.approx([4.0, 4.0])
    # the job spec carries the widths: a worker rebuilds the same lane without the file
    spec = course_spec(c)
    assert len(spec["params"]["points"][0]) == 4
    again = build_course(spec["kind"], spec["params"]).path
    assert again.widths(17.0) == pytest.approx(p.widths(17.0))
    # a synthetic trace 3.7 m left of the centre for 2 s: beyond the 3.5 m left edge,
    # inside the 4 m right one were it on the right
    t = np.arange(0.0, 10.0, 0.1)
    cte = np.where((t >= 4.0) & (t < 6.0), 3.7, 0.0)
    trace = Trace({"t": t, "s": 5.0 * t, "cte": cte}, meta={})

    def compute(tr: Trace, path: Path) -> dict[str, float]:
        names = ("time_beyond_lane", "min_margin_to_edge")
        return {n: METRICS.get(n).fn(tr, MetricContext(path)) for n in names}

    m = compute(trace, p)
    assert m["time_beyond_lane"] == pytest.approx(2.0, abs=1e-9)
    assert m["min_margin_to_edge"] == pytest.approx(3.5 - 3.7, abs=1e-9)
    m_right = compute(Trace({"t": t, "s": 5.0 * t, "cte": -cte}, meta={}), p)
    assert m_right["time_beyond_lane"] == 0.0  # 3.7 m right is inside the 4 m right edge
    inside = cte > 0
    right_there = p.widths(5.0 * t[inside])[1]
    assert right_there.min() > 4.0  # the right width varies along the track (4 ± 0.5 m)
    assert m_right["min_margin_to_edge"] == pytest.approx(right_there.min() - 3.7, abs=1e-9)
    # without widths the fixed 0.5 m band
    plain = Path.from_waypoints(_track_points()[:, 0], _track_points()[:, 1], closed=True)
    m_band = compute(trace, plain)
    assert m_band["time_beyond_lane"] == pytest.approx(2.0, abs=1e-9)
    assert m_band["min_margin_to_edge"] == pytest.approx(0.5 - 3.7, abs=1e-9)


def test_laps_of_a_track_file_from_a_course_file(tmp_path):
    _write_track(tmp_path, _track_points(), name="peanut.csv")
    (tmp_path / "peanut.yaml").write_text(
        "kind: waypoints\nfile: peanut.csv\nclosed: true\nlaps: 2\ndescription: two laps\n"
    )
    c = load_course(tmp_path / "peanut.yaml")
    assert c.path.laps == 2 and c.length == pytest.approx(2 * c.path.lap_length)


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("0,0\n5,0\nnan,1\n10,2\n", r"bad\.csv:4: row 4: NaN"),
        ("0,0\n", r"need at least 3 waypoint rows, got 1"),
        ("0,0\n5,0\n10,0\n7,0.1\n15,0\n", r"bad\.csv:4: row 4: the path turns back on itself"),
        ("0,0\n5,0\n5.01,0.5\n10,0.6\n15,0.6\n", r"bad\.csv:\d: row \d: curvature .* beyond"),
    ],
)
def test_bad_track_files_name_the_row(tmp_path, body, match):
    f = tmp_path / "bad.csv"
    f.write_text("# x_m,y_m\n" + body)
    with pytest.raises(ConfigError, match=match):
        load_course(str(f))


def test_bad_width_columns_and_laps_are_refused(tmp_path):
    f = tmp_path / "w.csv"
    f.write_text("x_m,y_m,w_tr_right_m\n0,0,1\n5,0,1\n10,1,1\n")
    with pytest.raises(ConfigError, match=r"right track width column .* but no left one"):
        load_course(str(f))
    f.write_text("x_m,y_m,w_tr_right_m,w_tr_left_m\n0,0,1,1\n5,0,-1,1\n10,1,1,1\n")
    with pytest.raises(ConfigError, match=r"w\.csv:3: row 3: a negative track width"):
        load_course(str(f))
    f.write_text("x,y\n0,0\n50,0\n100,10\n")
    with pytest.raises(ConfigError, match="laps: only a closed track has laps"):
        build_course("waypoints", {"file": str(f), "laps": 2})
    with pytest.raises(ConfigError, match="laps: must be > 0"):
        build_course("waypoints", {"file": str(f), "laps": 0})
    with pytest.raises(WaypointError, match="waypoint 2: the same point"):
        Path.from_waypoints([0, 5, 5, 10], [0, 0, 0, 1])
    with pytest.raises(ValueError, match="only a closed path"):
        Path.from_segments([("line", 10.0)]).repeat(2)


def test_the_long_drive_figures_show_the_worst_places_apart_and_distance_in_km(tmp_path):
    """On a long closed track of three laps with widths: the overview, cte against km, and
    three zooms at the three worst places, each at least 40 m from the others, the worst
    first; the edges are drawn; a short course keeps the plain two-panel figure."""
    from pathbench.plots import runs as plots
    from pathbench.plots import track as plots_track

    pts = _track_points(n=400) * 4.0  # ~1.2 km a lap
    f = _write_track(tmp_path, pts)
    course = build_course("waypoints", {"file": str(f), "closed": True, "laps": 3})
    res = simulate(RunSpec.create(course=course, speed_kmh=50, tracker="pure_pursuit",
                                  vehicle=pb.load_vehicle("e2o"),
                                  profile=("curvature", {})))  # fmt: skip
    assert res.status == "ok"
    spots = plots_track.worst_spots({"pp": res.trace}, 3)
    assert len(spots) == 3
    assert spots[0]["abs"] == pytest.approx(float(np.max(np.abs(res.trace["cte"]))))
    assert spots[0]["abs"] >= spots[1]["abs"] >= spots[2]["abs"]
    for i in range(3):
        for j in range(i):
            a, b = spots[i], spots[j]
            assert math.hypot(a["x"] - b["x"], a["y"] - b["y"]) >= 40.0
    fig = plots.job_figure(res.trace, course.path, "pp on the track")
    axes = fig.axes
    assert len(axes) == 2 + 3 + 1  # overview, cte, three zooms, the steering twin axis
    assert axes[1].get_xlabel().startswith("distance travelled [km]")
    assert np.max(axes[1].get_lines()[0].get_xdata()) == pytest.approx(
        course.length / 1000.0, rel=0.02
    )
    assert "lap" in axes[2].get_title() and "cm" in axes[2].get_title()
    labels = [ln.get_label() for ln in axes[0].get_lines()]
    assert "track edges" in labels
    plots.save(fig, tmp_path / "long.png")
    assert (tmp_path / "long.png").stat().st_size > 20_000
    short = build_course("u_turn")
    res2 = simulate(RunSpec.create(course=short, speed_kmh=20, tracker="stanley",
                                   vehicle=pb.load_vehicle("e2o")))  # fmt: skip
    assert len(plots.job_figure(res2.trace, short.path).axes) == 3


def test_a_campaign_naming_a_bad_track_file_is_one_line_exit_2(tmp_path):
    """Through the command line: the campaign's course is a track file with a point out of
    order, or laps on an open track: one line naming the file, row or key; exit 2."""
    import subprocess
    import sys

    (tmp_path / "glitch.csv").write_text("# x_m,y_m\n0,0\n5,0\n10,0\n7,0.1\n15,0\n")
    (tmp_path / "open.csv").write_text("x,y\n0,0\n50,0\n100,10\n")
    (tmp_path / "open.yaml").write_text("kind: waypoints\nfile: open.csv\nlaps: 2\n")
    cases = {
        "glitch.csv": "glitch.csv:4: row 4: the path turns back on itself",
        "open.yaml": "open.yaml:3: laps: only a closed track has laps",
    }
    for course, needle in cases.items():
        camp = tmp_path / f"c_{course}.yaml"
        camp.write_text(f"name: c\ncourses: [{course}]\nspeeds_kmh: [10]\n"
                        "trackers: {stanley: {}}\n")  # fmt: skip
        proc = subprocess.run([sys.executable, "-m", "pathbench", "validate", str(camp)],
                              capture_output=True, text=True, timeout=60)  # fmt: skip
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
        assert needle in lines[0], lines[0]
