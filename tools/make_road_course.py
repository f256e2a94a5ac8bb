"""Write the generated track files in the published race-track CSV format.

* ``courses/road_3km.csv`` — a synthetic ~3 km road: the heading is a sum of sinusoids of
  distance (so heading and curvature are smooth, like a road built from clothoids), staying
  within ±85° of the road's general direction, so the road never crosses itself; curvature
  of both signs, its tightest bends about 25 m in radius; a 3.5 m lane whose half-widths
  narrow to 1.5 m and widen to 2 m along the way.
* ``courses/circuit.csv`` — a closed ~2 km circuit, a star-shaped (hence simple) curve
  ``r(θ)`` with curvature of both signs (its tightest bend about 23 m in radius), 10–12 m
  wide; the
  first point is not repeated at the end, as published closed tracks are
  (``courses/circuit.yaml`` sets ``closed: true`` and the laps).

Both are sampled every 5 m with the header ``# x_m,y_m,w_tr_right_m,w_tr_left_m`` (centre
line, then the distances from it to the right and to the left track edges). Run with
``python tools/make_road_course.py``; the files are committed, and
tests/test_speed_profiles.py checks that they match this generator.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
LENGTH, STEP, FINE = 3000.0, 5.0, 0.25
HEADER = "# x_m,y_m,w_tr_right_m,w_tr_left_m\n"


def _integrate(s: np.ndarray, heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions [m] from a heading [rad] sampled on the arc lengths ``s`` (midpoint rule)."""
    mid = heading[:-1] + 0.5 * np.diff(heading)
    ds = np.diff(s)
    x = np.concatenate([[0.0], np.cumsum(np.cos(mid) * ds)])
    y = np.concatenate([[0.0], np.cumsum(np.sin(mid) * ds)])
    return x, y


def road() -> np.ndarray:
    """Rows ``x, y, w_right, w_left`` [m] of the road, every ``STEP`` metres."""
    s = np.arange(0.0, LENGTH + STEP / 2, FINE)
    w = 2.0 * math.pi
    heading = (0.95 * np.sin(w * s / 420.0) + 0.32 * np.sin(w * s / 150.0 + 1.0)
               + 0.10 * np.sin(w * s / 65.0 + 2.0))  # fmt: skip
    x, y = _integrate(s, heading)
    right = 1.75 + 0.25 * np.sin(w * s / 900.0)
    left = 1.75 - 0.25 * np.sin(w * s / 610.0 + 0.5)
    keep = np.arange(0, len(s), int(round(STEP / FINE)))
    return np.column_stack([x, y, right, left])[keep]


def circuit() -> np.ndarray:
    """Rows ``x, y, w_right, w_left`` [m] of the closed circuit, ~``STEP`` metres apart,
    the first point not repeated."""
    th = np.linspace(0.0, 2.0 * math.pi, 20001)
    r = 280.0 * (
        1.0
        + 0.30 * np.cos(2 * th)
        + 0.12 * np.sin(3 * th)
        + 0.06 * np.cos(5 * th)
        + 0.03 * np.sin(7 * th)
    )
    x, y = r * np.cos(th), r * np.sin(th)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    n = int(round(s[-1] / STEP))
    at = np.linspace(0.0, s[-1], n + 1)[:-1]  # equal spacing, the start not repeated
    xs, ys = np.interp(at, s, x), np.interp(at, s, y)
    phase = 2.0 * math.pi * at / s[-1]
    right = 5.5 + 0.5 * np.cos(3 * phase)
    left = 5.5 - 0.5 * np.sin(2 * phase)
    return np.column_stack([xs, ys, right, left])


def text(rows: np.ndarray) -> str:
    """The CSV text of ``rows`` (mm resolution, as published files are)."""
    return HEADER + "".join(f"{a:.3f},{b:.3f},{c:.3f},{d:.3f}\n" for a, b, c, d in rows)


FILES = {"road_3km.csv": road, "circuit.csv": circuit}

if __name__ == "__main__":
    for name, make in FILES.items():
        dest = ROOT / "courses" / name
        dest.write_text(text(make()), encoding="utf-8")
        print(f"wrote {dest}")
