"""Courses: shipped files, builders, CSV waypoints and clear errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pathbench.core.errors import ConfigError
from pathbench.model.courses import (
    COURSES,
    PACKAGE_COURSES,
    build_course,
    course_names,
    load_course,
)

PAPER = ["straight", "lane_change", "circle", "sinusoid"]


def test_shipped_course_files_exist_and_match_builder_defaults():
    for name in [*PAPER, "figure_eight", "u_turn"]:
        f = PACKAGE_COURSES / f"{name}.yaml"
        assert f.is_file(), f
        from_file = load_course(str(f))
        default = build_course(name)
        assert from_file.params == default.params, name
        assert from_file.length == pytest.approx(default.length, rel=1e-12)
        assert from_file.description


def test_course_names_lists_all():
    names = course_names()
    for n in [*PAPER, "figure_eight", "u_turn"]:
        assert n in names
    assert "waypoints" not in names


def test_paper_course_geometry():
    circle = load_course("circle")
    assert circle.path.curvature(10.0) == pytest.approx(1 / 20.0, rel=1e-12)
    assert circle.length == pytest.approx(2 * 2 * math.pi * 20.0)
    lc = load_course("lane_change")
    assert lc.path.position(lc.length)[1] == pytest.approx(3.5, abs=1e-6)
    kappa = lc.path.sample(0.1)["curvature"]
    assert np.max(np.abs(np.diff(kappa))) < 1e-3  # curvature-continuous
    # peak curvature of the cycloid shift ≈ 2π A / D²
    assert np.max(np.abs(kappa)) == pytest.approx(2 * math.pi * 3.5 / 40**2, rel=0.05)
    sine = load_course("sinusoid")
    k = sine.path.sample(0.1)["curvature"]
    assert k.max() == pytest.approx(2.5 * (2 * math.pi / 50) ** 2, rel=0.02)
    assert k.min() == pytest.approx(-k.max(), rel=0.02)


def test_parametric_yaml_and_csv(tmp_path):
    f = tmp_path / "tight.yaml"
    f.write_text("kind: circle\nradius: 8\nlaps: 0.5\ndirection: right\n")
    c = load_course(str(f))
    assert c.name == "tight" and c.path.curvature(1.0) == pytest.approx(-1 / 8)
    csv = tmp_path / "loop.csv"
    th = np.linspace(0, 2 * math.pi, 80)
    csv.write_text("x,y\n" + "".join(f"{10 * math.sin(a)},{10 - 10 * math.cos(a)}\n" for a in th))
    c = load_course(str(csv))
    assert c.kind == "waypoints" and c.path.closed
    assert c.length == pytest.approx(2 * math.pi * 10, rel=1e-4)
    ref = tmp_path / "ref.yaml"
    ref.write_text("kind: waypoints\nfile: loop.csv\n")  # relative to the YAML file
    assert load_course(str(ref)).length == pytest.approx(c.length)


def test_named_lookup_in_course_dir(tmp_path, monkeypatch):
    (tmp_path / "oval.yaml").write_text("kind: u_turn\nradius: 20\n")
    monkeypatch.setenv("PATHBENCH_COURSES", str(tmp_path))
    assert load_course("oval").params.radius == 20.0
    assert "oval" in course_names()


@pytest.mark.parametrize(
    ("name", "text", "needle"),
    [
        ("a.yaml", "kind: circel\n", ":1: kind: unknown course kind 'circel' (did you mean"),
        ("b.yaml", "kind: circle\nradius: 20\nradios: 3\n", ":3: radios: unknown parameter"),
        ("c.yaml", "kind: circle\nradius: big\n", ":2: radius: expected a number, got 'big'"),
        ("d.yaml", "kind: circle\nradius: -4\n", ":2: radius: must be > 0"),
        ("e.yaml", "radius: 4\n", "missing 'kind'"),
        ("f.csv", "x,z\n1,2\n", ":1: missing column 'y'"),
        ("g.csv", "x,y\n0,0\n1,nan\n2,0\n", ":3: row 3: NaN or infinite value"),
        ("h.csv", "x,y\n0,0\n1,abc\n", ":3: row 3: expected numbers"),
        ("i.csv", "x,y\n0,0\n1,1\n", "need at least 3 waypoint rows"),
        ("j.yaml", "kind: circle\n  radius: 3\n", "invalid YAML"),
    ],
)
def test_bad_course_files(tmp_path, name, text, needle):
    f = tmp_path / name
    f.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_course(str(f))
    assert str(exc.value).startswith(str(f))
    assert needle in str(exc.value)


def test_unknown_course_name():
    with pytest.raises(ConfigError, match="did you mean 'sinusoid'"):
        load_course("sinusiod")


def test_every_kind_builds():
    for name in COURSES.names():
        if name == "waypoints":
            continue
        c = build_course(name)
        assert c.length > 10
        s = np.linspace(0.0, c.length, 200)
        xy = np.array([c.path.position(si) for si in s])
        # arc length is arc length: the chord sum over a fine sampling matches the length
        chords = np.hypot(*np.diff(xy, axis=0).T).sum()
        assert chords == pytest.approx(c.length, rel=2e-3), name
        assert np.all(np.isfinite([c.path.curvature(si) for si in s]))


def test_published_track_files_are_read_as_they_are(tmp_path):
    """A race-track centre line as published: the header is a comment line, the columns
    carry the unit suffix ``_m``, track widths ride along. A duplicate consecutive point
    is refused naming its row, a column in another unit is not taken for metres."""
    from pathbench.model.track_files import read_waypoints_csv

    rows = "".join(f"{5.0 * i},{0.02 * i * i:.3f},5.0,4.5\n" for i in range(20))
    track = tmp_path / "track.csv"
    track.write_text("# x_m,y_m,w_tr_right_m,w_tr_left_m\n" + rows)
    x, y = read_waypoints_csv(track)
    assert len(x) == 20 and x[3] == 15.0 and y[3] == pytest.approx(0.18)
    assert load_course(str(track)).length == pytest.approx(95.0, rel=0.05)
    dup = tmp_path / "dup.csv"
    dup.write_text("# x_m,y_m\n0,0\n5,0\n5,0\n10,1\n")
    with pytest.raises(ConfigError, match=r"dup\.csv:4: row 4: the same point as the row"):
        read_waypoints_csv(dup)
    feet = tmp_path / "feet.csv"
    feet.write_text("x_ft,y_ft\n0,0\n5,0\n10,1\n")
    with pytest.raises(ConfigError, match=r"missing column 'x' .*'x' or 'x_m'"):
        read_waypoints_csv(feet)
