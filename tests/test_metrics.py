"""Metrics on synthetic traces whose values are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pathbench import metrics
from pathbench.courses import build_course
from pathbench.trace import COLUMNS, Trace


def synthetic(n=2001, length=100.0, **cols):
    t = np.linspace(0.0, 40.0, n)
    s = np.linspace(0.0, length * 0.999, n)
    base = {k: np.zeros(n) for k in COLUMNS}
    base.update(t=t, s=s, dist=s, v=np.full(n, 2.5), v_ref=np.full(n, 2.5))
    base.update(cols)
    return Trace(base, meta={"status": "ok", "reason": "end of course reached"})


def test_cte_statistics():
    path = build_course("straight").path
    n = 4001
    s = np.linspace(0, 99.9, n)
    cte = 0.2 * np.sin(2 * math.pi * s / 10.0)  # ten whole periods
    m = metrics.compute(synthetic(n, cte=cte), path)
    assert m["rms_cte"] == pytest.approx(0.2 / math.sqrt(2), rel=1e-3)
    assert m["max_abs_cte"] == pytest.approx(0.2, rel=1e-4)
    assert m["mean_abs_cte"] == pytest.approx(0.4 / math.pi, rel=1e-3)
    assert m["completion"] == 1.0


def test_settle_distance_of_exponential_decay():
    path = build_course("straight").path
    n = 10001
    s = np.linspace(0, 99.9, n)
    cte = np.exp(-s / 5.0)  # |cte| = 0.1 at s = 5 ln 10
    m = metrics.compute(synthetic(n, cte=cte), path)
    assert m["settle_distance"] == pytest.approx(5 * math.log(10), abs=0.02)
    never = metrics.compute(synthetic(n, cte=np.full(n, 0.5)), path)
    assert math.isnan(never["settle_distance"])
    always = metrics.compute(synthetic(n, cte=np.full(n, 0.01)), path)
    assert always["settle_distance"] == 0.0


def test_steady_state_only_on_constant_curvature():
    circle = build_course("circle").path
    n = 2001
    s = np.linspace(0, circle.length - 0.1, n)
    cte = np.where(s > 0.5 * circle.length, -0.07, 0.3)
    m = metrics.compute(synthetic(n, length=circle.length, s=s, dist=s, cte=cte), circle)
    assert m["ss_cte"] == pytest.approx(-0.07)
    sine = build_course("sinusoid").path
    m = metrics.compute(synthetic(n, length=sine.length), sine)
    assert math.isnan(m["ss_cte"])


def test_rates_and_speed_error():
    path = build_course("straight").path
    n = 2001
    t = np.linspace(0.0, 40.0, n)
    steer = 0.05 * t  # constant rate 0.05 rad/s
    lat = 0.5 * t  # jerk 0.5 m/s³
    v = np.full(n, 3.0)
    m = metrics.compute(
        synthetic(n, t=t, steer=steer, lat_accel=lat, v=v, v_ref=np.full(n, 2.5)), path
    )
    assert m["rms_steer_rate"] == pytest.approx(0.05)
    assert m["rms_lat_jerk"] == pytest.approx(0.5)
    assert m["max_lat_accel"] == pytest.approx(20.0)
    assert m["rms_speed_error"] == pytest.approx(0.5)


def test_every_metric_declared_with_unit_and_description():
    required = {
        "rms_cte",
        "max_abs_cte",
        "mean_abs_cte",
        "ss_cte",
        "rms_heading_err",
        "settle_distance",
        "rms_steer_rate",
        "max_lat_accel",
        "rms_lat_jerk",
        "rms_speed_error",
        "completion",
        "ctrl_ms_mean",
        "ctrl_ms_p99",
    }
    assert required <= set(metrics.METRICS.names())
    for _, m in metrics.METRICS.items():
        assert m.unit and len(m.description) > 10
