"""MPC: fast mode agrees with IPOPT, hard constraints hold, failures fall back."""

from __future__ import annotations

import numpy as np
import pytest

from pathbench.errors import ConfigError
from pathbench.trackers import TRACKERS
from pathbench.vehicle.params import VEHICLES
from tests.conftest import run


@pytest.fixture(scope="module")
def sinusoid_runs():
    veh = VEHICLES.get("e2o")
    return {s: run("sinusoid", veh, "mpc", 35.0, {"solver": s}, initial_offset=0.5)
            for s in ("sqp", "ipopt")}  # fmt: skip


def test_fast_mode_agrees_with_ipopt(sinusoid_runs):
    fast, ref = sinusoid_runs["sqp"].metrics, sinusoid_runs["ipopt"].metrics
    assert sinusoid_runs["sqp"].status == sinusoid_runs["ipopt"].status == "ok"
    assert fast["rms_cte"] == pytest.approx(ref["rms_cte"], rel=0.05)
    # in fact the two closed loops are the same to well below a millimetre
    diff = np.abs(sinusoid_runs["sqp"].trace["cte"] - sinusoid_runs["ipopt"].trace["cte"])
    assert diff.max() < 1e-3
    assert fast["solver_failures"] == 0


def test_rate_and_angle_constraints_hold_in_the_trace(sinusoid_runs):
    veh = VEHICLES.get("e2o")
    for res in sinusoid_runs.values():
        cmd = res.trace["steer_cmd"]
        rate = np.abs(np.diff(cmd)) / np.diff(res.trace["t"])
        assert rate.max() <= veh.max_steer_rate * (1 + 1e-9)
        assert np.abs(cmd).max() <= veh.max_steer
        assert rate.max() > 0.9 * veh.max_steer_rate  # the constraint was active


def test_failures_fall_back_and_are_counted(monkeypatch):
    veh = VEHICLES.get("e2o")
    cls = TRACKERS.get("mpc")

    def broken(self, *args):
        return (np.full(self.n, np.nan),) * 3 + (np.nan, np.nan)

    monkeypatch.setattr(cls, "_build_gauss_newton", lambda self: setattr(
        self, "_gn_step", broken.__get__(self)))  # fmt: skip
    res = run("lane_change", veh, "mpc", 20.0)
    assert res.status == "ok"
    n_ctrl = len(res.trace)
    assert res.metrics["solver_fallbacks"] == n_ctrl  # every step re-solved with IPOPT
    assert res.metrics["solver_failures"] == 0

    def ipopt_fails(self, kind, *a):
        return None

    monkeypatch.setattr(cls, "_solve", ipopt_fails)
    res = run("straight", veh, "mpc", 20.0)
    assert res.metrics["solver_failures"] == len(res.trace)  # the previous plan was applied


@pytest.mark.parametrize(
    ("params", "needle"),
    [({"horizon": 0}, "horizon: must be between 1 and 200"),
     ({"step": 0}, "step: must be > 0"),
     ({"solver": "osqp"}, "solver: expected one of sqp, ipopt"),
     ({"w_cte": 0, "w_psi": 0}, "cannot both be 0"),
     ({"horizn": 10}, "horizn: unknown parameter (did you mean 'horizon'?)")],
)  # fmt: skip
def test_bad_parameters(params, needle):
    with pytest.raises(ConfigError) as exc:
        TRACKERS.get("mpc")(params, VEHICLES.get("e2o"))
    assert needle in str(exc.value)
