"""CommonRoad's vehicle models as plants (pathbench/model/vehicle/commonroad.py): the compiled
models are the package's own functions, and the closed loop runs on them behind pathbench's
actuators (issue 29: a plant no one here wrote)."""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest

pytest.importorskip("vehiclemodels", reason="pip install 'pathbench[commonroad]'")

import pathbench as pb
from pathbench.campaign.schema import loads_campaign
from pathbench.core.errors import ConfigError
from pathbench.model.vehicle import commonroad as cr
from pathbench.sim.runspec import RunSpec


@pytest.mark.parametrize("model", ["st", "std", "mb"])
def test_the_compiled_model_is_the_packages_function(model):
    """On 300 random states and inputs, across speeds, the compiled right-hand side equals
    CommonRoad's Python function to 1e-9 (relative); measured: bit for bit."""
    p, compiled_p = cr.parameters(2)
    ref = getattr(importlib.import_module(f"vehiclemodels.vehicle_dynamics_{model}"),
                  f"vehicle_dynamics_{model}")  # fmt: skip
    f = cr.rhs(model)
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(300):
        x = cr.initial_state(
            model, p, *rng.normal(size=2), rng.uniform(-3, 3), rng.uniform(0.2, 40)
        )
        x = x + 0.02 * rng.standard_normal(len(x)) * (1.0 + np.abs(x))
        u = np.array([rng.uniform(-0.4, 0.4), rng.uniform(-8.0, 8.0)])
        a = np.array(f(x.copy(), u, compiled_p))
        b = np.array(ref(list(x), list(u), p))
        worst = max(worst, float(np.max(np.abs(a - b) / (1.0 + np.abs(b)))))
    assert worst <= 1e-9


def test_the_multibody_car_follows_a_circle_at_the_kinematic_yaw_rate():
    """At 10 km/h on the 20 m circle (0.4 m/s² lateral), the MB car's steady yaw rate is
    v / R to 1 % and its path within 5 cm of the circle: the plant and the actuators'
    mapping are wired right (Rajamani §2.2: r = v / R at low lateral acceleration)."""
    spec = RunSpec.create(course="circle", speed_kmh=10, tracker="lqr", vehicle="bmw320i",
                          sim={"model": "commonroad_mb"})  # fmt: skip
    res = pb.simulate(spec)
    assert res.status == "ok"
    tr = res.trace
    late = tr["t"] > tr["t"][-1] - 10.0
    v = float(np.mean(tr["v"][late]))
    r = float(np.mean(tr["yaw_rate"][late]))
    assert r == pytest.approx(v / 20.0, rel=0.01)
    assert float(np.max(np.abs(tr["cte"][late]))) < 0.05


@pytest.mark.parametrize("model", ["commonroad_st", "commonroad_std", "commonroad_mb"])
def test_a_campaign_runs_on_commonroads_plants(model):
    camp = loads_campaign(
        "courses: [lane_change]\nspeeds_kmh: [30]\ntrackers: {stanley: {}, lqr: {}}\n"
        f"vehicle: bmw320i\nsim: {{model: {model}}}\n",
        file="cr.yaml",
    )
    from pathbench.campaign.job import execute

    for job in camp.jobs:
        assert job.spec["sim"]["commonroad_vehicle"] == 2
        out = execute(job)
        assert out.status == "ok", out.reason
        # the plant is not the design model, but a well-tuned loop still tracks to cm
        assert out.metrics["max_abs_cte"] < 0.05
        assert math.isfinite(out.metrics["max_lat_accel"])


def test_road_disturbances_are_refused_on_commonroads_plants():
    with pytest.raises(ConfigError, match="road disturbances act on pathbench's own models"):
        loads_campaign(
            "courses: [straight]\nspeeds_kmh: [20]\ntrackers: {stanley: {}}\n"
            "sim: {model: commonroad_mb}\nroad: {bank_deg: 2}\n",
            file="cr.yaml",
        )


def test_the_ids_of_the_bicycles_runs_do_not_change():
    """commonroad_vehicle enters a job's spec only with a CommonRoad model."""
    spec = RunSpec.create(course="straight", speed_kmh=20, tracker="stanley",
                          sim={"initial_offset": 0.5})  # fmt: skip
    assert "commonroad_vehicle" not in spec.to_job_spec()["sim"]
    assert spec.job_id == "bb34cd5e25b7"  # the id in RunSpec.create's docstring
