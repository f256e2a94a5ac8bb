"""Model mismatch (plant axes), road disturbances and their campaign plumbing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pathbench.campaign.job import execute
from pathbench.campaign.schema import loads_campaign
from pathbench.control.speed.pid import PIDSpeed
from pathbench.control.trackers.lqr import LQR
from pathbench.control.trackers.stanley import Stanley
from pathbench.model.courses import build_course
from pathbench.model.disturbances import RoadSpec
from pathbench.model.vehicle.params import G
from pathbench.model.vehicle_files import load_vehicle
from pathbench.sim.loop import SimSettings, closed_loop

BASE = """
courses: [lane_change]
speeds_kmh: [20]
trackers: {lqr: {}}
"""


def test_mismatch_axes_change_the_plant_only() -> None:
    camp = loads_campaign(
        BASE + "plant: {cornering_stiffness_scale: [0.7, 1.3], iz_scale: 1.2, steer_delay: 0.1,"
        " steer_deadband: 0.002, mu: 0.7, mass_delta_kg: 180, extra_steer_delay: 0.05}\n"
    )
    nominal = load_vehicle("e2o")
    assert len(camp) == 2
    for job, k in zip(camp.jobs, (0.7, 1.3), strict=True):
        assert job.spec["vehicle"] == nominal.to_dict()
        p = job.spec["plant"]
        m = nominal.mass + 180.0
        assert p["mass"] == pytest.approx(m)
        assert p["iz"] == pytest.approx(nominal.iz * m / nominal.mass * 1.2)
        assert p["cf"] == pytest.approx(nominal.cf * k)
        assert p["cr"] == pytest.approx(nominal.cr * k)
        assert p["steer_delay"] == pytest.approx(0.15)
        assert (p["steer_deadband"], p["mu"]) == (0.002, 0.7)
        assert job.axes["plant.cornering_stiffness_scale"] == k
        # the controller is designed on the nominal car: same LQR gains as from the preset
        spec = job.run_spec()
        tracker, _ = spec.controllers()
        assert spec.vehicle == nominal and spec.car.cf != nominal.cf
        ref = LQR(LQR.Params(), nominal, tracker.dt)
        v = 20.0 / 3.6
        np.testing.assert_array_equal(tracker.gain(v), ref.gain(v))


def test_zero_perturbation_reproduces_the_nominal_job() -> None:
    nominal = loads_campaign(BASE).jobs[0]
    zero = loads_campaign(
        BASE + "plant: {cornering_stiffness_scale: 1.0, iz_scale: 1.0, extra_steer_delay: 0,"
        " mass_delta_kg: 0}\nroad: {bank_deg: 0, gust_std_n: 0}\n"
    ).jobs[0]
    assert zero.job_id == nominal.job_id
    a, b = execute(nominal), execute(zero)
    assert a.status == b.status == "ok"
    assert a.metrics.keys() == b.metrics.keys()
    for k, x in a.metrics.items():
        if k.startswith("ctrl_ms"):  # wall-clock time of the controller calls
            continue
        y = b.metrics[k]
        assert x == y or (math.isnan(x) and math.isnan(y)), k
    np.testing.assert_array_equal(a.trace["cte"], b.trace["cte"])


def test_delay_degrades_tracking_and_tyre_stiffness_reaches_the_plant() -> None:
    """+0.2 s of steering latency triples the error; 30 % softer tyres change it measurably
    (measured: Stanley on the lane change at 20 km/h, started on the path, 3.5 → 2.3 mm —
    smaller: the more understeering car damps Stanley's response; not a degradation)."""
    camp = loads_campaign(
        BASE.replace("{lqr: {}}", "{stanley: {}}")
        + "plant: {cornering_stiffness_scale: [1.0, 0.7], extra_steer_delay: [0.0, 0.2]}\n"
    )
    rms = {
        (j.axes["plant.cornering_stiffness_scale"], j.axes["plant.extra_steer_delay"]): execute(
            j
        ).metrics["rms_cte"]
        for j in camp.jobs
    }
    assert rms[(1.0, 0.2)] > 1.5 * rms[(1.0, 0.0)]
    assert abs(rms[(0.7, 0.0)] / rms[(1.0, 0.0)] - 1.0) > 0.2


def _straight(road: RoadSpec | None, veh, seed: int = 0, tracker=Stanley):
    course = build_course("straight", {"length": 300.0})
    tr = tracker(tracker.Params(), veh, 0.02)
    sp = PIDSpeed(PIDSpeed.Params(), veh)
    return closed_loop(course, veh, tr, sp, 20 / 3.6, SimSettings(), road=road, seed=seed)


def test_bank_angle_steady_state_sideslip() -> None:
    """On a straight across a bank φ the tyres carry m g sin φ; with linear tyres the
    moment balance gives the rear slip, so vy = −vx m g sin φ lf / (L cr)."""
    veh = load_vehicle("e2o").replace(tire="linear")
    phi = math.radians(3.0)
    res = _straight(RoadSpec(bank=phi), veh)
    assert res.status == "ok"
    vx, vy = res.trace["vx"][-200:].mean(), res.trace["vy"][-200:].mean()
    expected = -vx * veh.mass * G * math.sin(phi) * veh.lf / (veh.wheelbase * veh.cr)
    assert vy == pytest.approx(expected, rel=0.03)
    # Stanley has no integral action: the car settles off the path, on the downhill side
    assert res.trace["cte"][-200:].mean() < -0.01


def test_bumps_and_gusts_are_seeded() -> None:
    veh = load_vehicle("e2o")
    road = RoadSpec(bump_force_std_n=300.0, gust_std_n=300.0, gust_tau_s=1.0)
    a, b, c = _straight(road, veh, 1), _straight(road, veh, 1), _straight(road, veh, 2)
    calm = _straight(None, veh, 1)
    np.testing.assert_array_equal(a.trace["v"], b.trace["v"])
    assert not np.array_equal(a.trace["v"], c.trace["v"])
    # the bumpy surface makes the speed oscillate; gusts push the car about
    assert a.metrics["rms_speed_error"] > 3.0 * calm.metrics["rms_speed_error"]
    assert a.metrics["rms_cte"] > 3.0 * calm.metrics["rms_cte"]


def test_road_section_in_a_campaign() -> None:
    camp = loads_campaign(BASE + "road: {bank_deg: [0, 2], wind_force_n: 100}\n")
    assert [j.axes["road.bank_deg"] for j in camp.jobs] == [0, 2]
    assert camp.jobs[1].spec["road"]["bank"] == pytest.approx(math.radians(2.0))
    assert camp.units["road.bank_deg"] == "deg"
    assert camp.units["road.wind_force_n"] == "N"


def test_bank_force_is_the_lateral_component_of_gravity() -> None:
    """A positive bank (right side low) pushes the car right with m g sin(φ)."""
    from pathbench.model.disturbances import RoadDisturbance

    d = RoadDisturbance(RoadSpec(bank=math.radians(3.0)), 1000.0, 0)
    assert d.forces(0.01, 0.1)[1] == pytest.approx(-1000.0 * G * math.sin(math.radians(3.0)))
