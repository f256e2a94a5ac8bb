"""Write courses/road_3km.csv: a synthetic ~3 km road with curvature of both signs.

The curvature is a smooth function of distance (a sum of sinusoids, so heading and
curvature are continuous like a road built from clothoids), its peaks at radius 25–60 m
to the left and to the right; the centre line is integrated from it and sampled every
5 m, as published track files are. Run with ``python tools/make_road_course.py``; the
file is committed, and tests/test_speed_profiles.py checks it matches this generator.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
LENGTH, STEP = 3000.0, 5.0


def centre_line() -> tuple[np.ndarray, np.ndarray]:
    """``(x, y)`` [m] every ``STEP`` metres."""
    s = np.arange(0.0, LENGTH + STEP / 2, 0.5)
    kappa = (0.022 * np.sin(2 * math.pi * s / 700.0) + 0.012 * np.sin(2 * math.pi * s / 260.0 + 1.0)
             + 0.006 * np.sin(2 * math.pi * s / 130.0 + 2.0))  # fmt: skip
    heading = np.concatenate([[0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * np.diff(s))])
    x = np.concatenate([[0.0], np.cumsum(np.cos(heading[:-1] + 0.5 * np.diff(heading)) * 0.5)])
    y = np.concatenate([[0.0], np.cumsum(np.sin(heading[:-1] + 0.5 * np.diff(heading)) * 0.5)])
    keep = np.arange(0, len(s), int(round(STEP / 0.5)))
    return x[keep], y[keep]


def text() -> str:
    x, y = centre_line()
    rows = "".join(f"{a:.3f},{b:.3f}\n" for a, b in zip(x, y, strict=True))
    return "# x_m,y_m\n" + rows


if __name__ == "__main__":
    dest = ROOT / "courses" / "road_3km.csv"
    dest.write_text(text(), encoding="utf-8")
    print(f"wrote {dest}")
