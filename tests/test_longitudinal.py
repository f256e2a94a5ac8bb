"""Speed control: the adaptive rule by hand, profiles, step metrics, the 180 kg experiment."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import pathbench as pb
from pathbench.campaign.job import execute
from pathbench.control.observation import Observation
from pathbench.control.speed import SPEED_CONTROLLERS
from pathbench.control.speed.profiles import make_profile
from pathbench.model.courses import build_course
from pathbench.sim import metrics
from pathbench.sim.trace import COLUMNS, Trace


def test_adaptive_rule_matches_the_papers_equations_step_by_step():
    veh = pb.load_vehicle("e2o")
    p = {"kp": 0.5, "ki": 0.1, "kd": 0.05, "gamma_p": 0.1, "gamma_i": 0.1, "gamma_d": 0.1,
         "tau_m": 0.5, "gain_max": 1e9, "leak": 0.0}  # fmt: skip
    ctl = SPEED_CONTROLLERS.get("adaptive_pid")(p, veh)
    ctl.reset()
    dt = 0.1
    speeds = [0.0, 0.4, 1.1, 1.9, 2.5, 2.8, 3.05, 3.0, 2.95, 3.0]
    v_ref = 3.0
    # the paper's equations, written out independently
    kp, ki, kd = 0.5, 0.1, 0.05
    e_prev = em = em_prev = None
    for v in speeds:
        e = v_ref - v
        if e_prev is None:
            e_prev, em, em_prev = e, e, e
        em_new = em + dt / (0.5 + dt) * (e - em)
        d, dm = (e - e_prev) / dt, (em_new - em_prev) / dt
        kp += 0.1 * abs(e - em_new)
        ki += 0.1 * em_new
        kd += 0.1 * abs(d - dm)
        e_prev, em_prev, em = e, em_new, em_new
        ctl.command(v_ref, Observation(vx=v), dt)
        assert (ctl.kp, ctl.ki, ctl.kd) == pytest.approx((kp, ki, kd), rel=1e-12)
    assert kp > 0.5 and ki > 0.1  # it did adapt


def test_gain_bounds_and_leak():
    veh = pb.load_vehicle("e2o")
    ctl = SPEED_CONTROLLERS.get("adaptive_pid")({"gain_max": 2.0, "leak": 0.5}, veh)
    ctl.reset()
    for k in range(2000):  # a large, changing error for 40 s
        ctl.command(5.0, Observation(vx=2.0 * math.sin(0.5 * k * 0.02)), 0.02)
    assert ctl.kp <= 2.0 * 0.5 + 1e-12 and ctl.ki <= 2.0 * 0.1 + 1e-12
    for _ in range(3000):  # no error: the leak pulls the gains back to their initial values
        ctl.command(5.0, Observation(vx=5.0), 0.02)
    assert ctl.kp == pytest.approx(0.5, rel=0.01) and ctl.ki == pytest.approx(0.1, rel=0.01)


def test_profiles():
    v = 20 / 3.6
    step = make_profile("step", {"v0_kmh": 5.0, "t_step": 2.0}, v)
    assert step(1.99) == pytest.approx(5 / 3.6) and step(2.0) == v
    trap = make_profile("trapezium", {"ramp_s": 10.0, "hold_s": 5.0}, v)
    assert [trap(t) for t in (0, 5, 12, 20, 30)] == pytest.approx([0, v / 2, v, v / 2, 0])
    sq = make_profile("square", {"amplitude_kmh": 3.6, "period_s": 4.0}, v)
    assert sq(0.5) == pytest.approx(v + 1) and sq(2.5) == pytest.approx(v - 1)
    sine = make_profile("sine", {"amplitude_kmh": 3.6, "period_s": 4.0}, v)
    assert sine(1.0) == pytest.approx(v + 1)


def test_step_metrics_of_a_first_order_response():
    tau, v1 = 2.0, 5.0
    t = np.arange(0, 30, 0.01)
    t_step = 1.0
    v = np.where(t < t_step, 0.0, v1 * (1 - np.exp(-(t - t_step) / tau)))
    cols = {k: np.zeros_like(t) for k in COLUMNS}
    cols.update(t=t, v=v, v_ref=np.where(t < t_step, 0.0, v1), s=t, dist=t)
    m = metrics.compute(Trace(cols, {"status": "ok"}), build_course("straight").path)
    assert m["rise_time"] == pytest.approx(tau * math.log(9), abs=0.02)
    assert m["settling_time"] == pytest.approx(tau * math.log(50), abs=0.02)
    assert m["overshoot"] == 0.0
    assert abs(m["ss_speed_error"]) < 1e-3


def _longitudinal_jobs():
    from pathbench.campaign.schema import load_campaign

    camp = load_campaign(Path(__file__).parent.parent / "campaigns" / "longitudinal.yaml")
    others = ("plant.drive_force_scale", "plant.rolling_resistance_scale", "road.grade_pct")
    neutral = {"plant.drive_force_scale": 1.0, "plant.rolling_resistance_scale": 1.0,
               "road.grade_pct": 0.0}  # fmt: skip
    return {(j.axes["speed_controller"], j.axes["plant.mass_delta_kg"]): j for j in camp.jobs
            if all(j.axes.get(k, neutral[k]) == neutral[k] for k in others)}  # fmt: skip


def test_mass_change_hurts_adaptive_pid_less_but_the_bound_decides_it():
    """The paper's finding, as measured: adding 180 kg changes the settling time of the
    bounded adaptive PID less than that of a fixed PID with the same initial gains (PID
    7.24 → 9.42 s, adaptive PID 3.24 → 3.88 s). But a fixed PID at the adaptive controller's
    gain bounds (3 × the initial gains) gives the same responses to the hundredth: the bound,
    reached within a fraction of a second of the step, not the adaptation, makes it fast.
    The paper's own rule (no bound, no leak) winds its gains up (Kp from 0.5 to > 10) and
    settles later than the bounded one."""
    jobs = _longitudinal_jobs()
    out = {k: execute(j) for k, j in jobs.items()}
    st = {k: o.metrics["settling_time"] for k, o in out.items()}
    rt = {k: o.metrics["rise_time"] for k, o in out.items()}
    for m in (0, 180):
        assert st[("pid_at_bound", m)] == pytest.approx(st[("adaptive_pid", m)], abs=0.01)
        assert rt[("pid_at_bound", m)] == pytest.approx(rt[("adaptive_pid", m)], abs=0.01)
        paper = out[("adaptive_pid_paper", m)].metrics
        assert paper["kp_final"] > 20 * 0.5 and paper["ki_final"] > 20 * 0.1
        assert st[("adaptive_pid_paper", m)] > st[("adaptive_pid", m)]
    # the gains are recorded at every sample: the bounded controller sits at Kp = 3 × 0.5
    # from within 0.1 s of the step (t = 1 s) for seconds; the paper's rule has no bound
    bounded = out[("adaptive_pid", 0)]
    kp, ki, t = (bounded.trace[c] for c in ("speed_kp", "speed_ki", "t"))
    assert len(kp) == len(t)
    assert t[kp >= 1.5 * (1 - 1e-6)][0] < 1.1
    at = (kp >= 1.5 * (1 - 1e-9)) | (ki >= 0.3 * (1 - 1e-9))  # any gain at its bound
    assert bounded.metrics["time_at_bound"] == pytest.approx(at.sum() * 0.02, abs=0.021)
    assert bounded.metrics["time_at_bound"] > 5.0
    assert math.isnan(out[("adaptive_pid_paper", 0)].metrics["time_at_bound"])
    assert "speed_kp" not in out[("pid", 0)].trace
    assert jobs[("adaptive_pid_paper", 0)].spec["speed_controller"]["name"] == "adaptive_pid"
    assert jobs[("adaptive_pid_paper", 0)].spec["speed_controller"]["params"]["gain_max"] is None
    for k, j in jobs.items():
        assert j.spec["vehicle"]["mass"] == pytest.approx(905.0)  # controllers: nominal
        assert j.spec["plant"]["mass"] == pytest.approx(905.0 + k[1])
    d_pid = st[("pid", 180)] - st[("pid", 0)]
    d_ada = st[("adaptive_pid", 180)] - st[("adaptive_pid", 0)]
    assert d_pid > 0 and d_ada > 0
    assert d_ada < d_pid
    assert st[("adaptive_pid", 0)] < st[("pid", 0)]


def _steady_throttle(plant: dict, road: dict) -> tuple[float, float, pb.VehicleParams]:
    """(throttle, speed) at the end of 300 m at 20 km/h under the PID speed controller, and
    the simulated car, for a plant change and a road."""
    import json

    from pathbench.campaign.schema import loads_campaign

    text = ("name: balance\ncourses: [{kind: straight, length: 300}]\nspeeds_kmh: [20]\n"
            "trackers: {stanley: {}}\n"
            f"plant: {json.dumps(plant)}\nroad: {json.dumps(road)}\n")  # fmt: skip
    job = loads_campaign(text).jobs[0]
    out = execute(job)
    assert out.status == "ok", out.reason
    car = job.run_spec().car
    return float(out.trace["throttle"][-1]), float(out.trace["v"][-1]), car


@pytest.mark.parametrize(
    ("plant", "road"),
    [({}, {}), ({}, {"grade_pct": 5.0}), ({}, {"grade_pct": -2.0}),
     ({"drive_force_scale": 0.5}, {"grade_pct": 5.0}), ({"rolling_resistance_scale": 3.0}, {}),
     ({"mass_delta_kg": 180}, {"grade_pct": 8.0})],
)  # fmt: skip
def test_plant_changes_obey_the_force_balance(plant, road):
    """At steady speed the drive force equals rolling resistance on the normal load, drag and
    the grade's gravity component: throttle · min(F_max, P/v) = c_rr m g cos θ + c_d v²
    + m g sin θ, θ = atan(grade / 100) (a weaker motor scales F_max and P; a rolling scale,
    c_rr; added mass, m), within 1 %; downhill the balance needs the brake (−u · F_brake)."""
    from pathbench.model.vehicle.params import G as g

    e2o = pb.load_vehicle("e2o")
    u, v, car = _steady_throttle(plant, road)
    th = math.atan(road.get("grade_pct", 0.0) / 100.0)
    scale = plant.get("drive_force_scale", 1.0)
    assert car.max_drive_force == pytest.approx(e2o.max_drive_force * scale)
    assert car.max_drive_power == pytest.approx(e2o.max_drive_power * scale)
    assert car.c_rr == pytest.approx(e2o.c_rr * plant.get("rolling_resistance_scale", 1.0))
    assert car.mass == pytest.approx(e2o.mass + plant.get("mass_delta_kg", 0.0))
    force = car.c_rr * car.mass * g * math.cos(th) + car.drag_coeff * v * v
    force += car.mass * g * math.sin(th)
    available = min(car.max_drive_force, car.max_drive_power / v) if u >= 0 else car.max_brake_force
    assert v == pytest.approx(20 / 3.6, rel=2e-3)
    assert u * available == pytest.approx(force, rel=0.01)


def test_grade_enters_the_job_id_only_when_set():
    """Jobs from before ``grade_pct`` existed keep their ids: a road without a grade writes
    no grade into the spec; a grade does."""
    from pathbench.campaign.schema import loads_campaign

    base = "name: g\ncourses: [straight]\nspeeds_kmh: [20]\ntrackers: {stanley: {}}\n"
    flat = loads_campaign(base + "road: {wind_force_n: 100}\n").jobs[0]
    hill = loads_campaign(base + "road: {wind_force_n: 100, grade_pct: 3}\n").jobs[0]
    assert "grade_pct" not in flat.spec["road"] and hill.spec["road"]["grade_pct"] == 3.0
    assert flat.job_id != hill.job_id
