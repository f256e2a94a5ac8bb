"""Path geometry: exact for analytic courses, arc-length splines, projection."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pathbench.model.path import Path, wrap_angle


@pytest.mark.parametrize("radius", [5.0, 20.0, 150.0])
@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_circle_cte_and_curvature_exact(radius, direction):
    p = Path.from_segments([("arc", 2 * math.pi * radius, direction / radius)])
    cx, cy = 0.0, direction * radius  # centre
    rng = np.random.default_rng(1)
    for _ in range(200):
        phi = rng.uniform(-math.pi, math.pi)
        rho = radius + rng.uniform(-0.8, 0.8) * min(radius, 3.0)
        x, y = cx + rho * math.cos(phi), cy + rho * math.sin(phi)
        pr = p.project(x, y, None)
        # left of a left (CCW) circle is inside: cte = R - rho
        expected = direction * (radius - rho)
        assert pr.cte == pytest.approx(expected, rel=1e-6, abs=1e-9 * radius)
        assert pr.curvature == pytest.approx(direction / radius, rel=1e-12)
        assert math.hypot(pr.x - cx, pr.y - cy) == pytest.approx(radius, rel=1e-12)


def test_straight_heading_exact_and_cte():
    th = 0.3
    p = Path.from_segments([("line", 50.0)], start=(1.0, 2.0, th))
    for s in np.linspace(0, 50, 11):
        assert p.heading(float(s)) == th
        assert p.curvature(float(s)) == 0.0
        x, y = p.position(float(s), 1.5)
        pr = p.project(x, y, 0.0)
        assert pr.s == pytest.approx(s, abs=1e-12)
        assert pr.cte == pytest.approx(1.5, abs=1e-12)


def test_extension_beyond_ends():
    p = Path.from_segments([("line", 10.0), ("arc", math.pi * 5, 0.2)])
    x, y = p.position(-3.0)
    assert (x, y) == pytest.approx((-3.0, 0.0))
    xe, ye, the, _ = p.evaluate(p.length)
    x, y = p.position(p.length + 2.0)
    assert (x, y) == pytest.approx((xe + 2 * math.cos(the), ye + 2 * math.sin(the)))
    pr = p.project(x, y, p.length - 1)
    assert pr.s == pytest.approx(p.length + 2.0)


def test_spline_is_arc_length_parameterised():
    th = np.linspace(0, 2 * math.pi, 120)
    r = 20.0
    p = Path.from_waypoints(r * np.sin(th), r * (1 - np.cos(th)))
    assert p.closed
    assert p.length == pytest.approx(2 * math.pi * r, rel=1e-6)
    smp = p.sample(0.05)
    ds = np.hypot(np.diff(smp["x"]), np.diff(smp["y"]))
    assert ds.sum() == pytest.approx(p.length, rel=1e-5)
    # curvature of the interpolating spline approximates 1/R (cubic spline: O(h²))
    assert np.max(np.abs(smp["curvature"] * r - 1.0)) < 1e-3


def test_heading_matches_numerical_derivative():
    xs = np.linspace(0, 100, 201)
    p = Path.from_waypoints(xs, 3 * np.sin(xs / 10))
    for s in np.linspace(1, p.length - 1, 37):
        s = float(s)
        h = 1e-5
        (x0, y0), (x1, y1) = p.position(s - h), p.position(s + h)
        assert p.heading(s) == pytest.approx(math.atan2(y1 - y0, x1 - x0), abs=1e-7)
        k_num = wrap_angle(p.heading(s + 1e-4) - p.heading(s - 1e-4)) / 2e-4
        assert p.curvature(s) == pytest.approx(k_num, abs=1e-5)


def test_projection_fallback_when_hint_is_lost():
    xs = np.linspace(0, 300, 601)
    p = Path.from_waypoints(xs, np.zeros_like(xs) + 0.01 * xs)
    x, y = p.position(250.0, 0.7)
    far = p.project(x, y, 10.0)  # hint 240 m away: beyond the window, global search
    assert far.s == pytest.approx(250.0, abs=1e-6)
    assert far.cte == pytest.approx(0.7, abs=1e-6)


def test_projection_follows_the_hint_where_the_path_meets_itself():
    r = 15.0
    p = Path.from_segments([("arc", 2 * math.pi * r, 1 / r), ("arc", 2 * math.pi * r, -1 / r)])
    lap = 2 * math.pi * r
    # (0.3, 0) is 0.3 m past the origin, where both loops pass heading +x
    late = p.project(0.3, 0.0, lap - 1.0)
    early = p.project(0.3, 0.0, 0.5)
    assert late.s == pytest.approx(lap + 0.3, abs=1e-2)
    assert early.s == pytest.approx(0.3, abs=1e-2)
    assert abs(late.cte) < 0.01 and abs(early.cte) < 0.01


@settings(max_examples=200, deadline=None)
@given(
    s=st.floats(min_value=0.0, max_value=150.0),
    lateral=st.floats(min_value=-2.0, max_value=2.0),
)
def test_position_local_coordinates_roundtrip(s, lateral):
    p = _SINE
    x, y = p.position(s, lateral)
    s2, lat2 = p.local_coordinates(x, y)
    assert s2 == pytest.approx(s, abs=1e-6)
    assert lat2 == pytest.approx(lateral, abs=1e-6)


_XS = np.linspace(0, 150, 601)
_SINE = Path.from_waypoints(_XS, 2.5 * np.sin(2 * math.pi * _XS / 50))


def test_invalid_inputs():
    with pytest.raises(ValueError):
        Path.from_waypoints([0, 1], [0, 0])
    with pytest.raises(ValueError):
        Path.from_waypoints([0, 1, np.nan], [0, 0, 1])
    with pytest.raises(ValueError):
        Path.from_segments([("arc", 10.0, 0.0)])
    with pytest.raises(ValueError):
        Path.from_segments([("spiral", 10.0)])
