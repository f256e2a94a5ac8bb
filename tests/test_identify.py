"""Plant identification and PID design."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pathbench as pb
from pathbench.core.errors import ConfigError
from pathbench.longitudinal import identify as ident
from pathbench.longitudinal import plant_models as pm
from pathbench.longitudinal.identify import identify_plant
from pathbench.longitudinal.pid_design import check_on_simulator, design_pid
from pathbench.longitudinal.plant_models import FOPDT


def test_recovers_a_known_first_order_plant():
    true = FOPDT(K=3.0, tau=4.0, theta=0.3, b=0.2)
    t = np.arange(0, 80, 0.02)
    u = 0.5 + 0.2 * np.sign(np.sin(2 * np.pi * t / 10))
    rng = np.random.default_rng(0)
    v = true.simulate(t, u, 0.0) + rng.normal(0, 0.005, len(t))
    fit = pm.fit_fopdt(t, u, v)
    for name, value in (("K", 3.0), ("tau", 4.0), ("theta", 0.3), ("b", 0.2)):
        lo, hi = fit.interval(name)
        assert lo <= value <= hi, (name, lo, hi)
    assert fit.values["K"] == pytest.approx(3.0, rel=0.02) and fit.r2 > 0.999
    assert fit.unidentifiable() == []


def test_filtered_lag_equals_the_step_by_step_recursion():
    rng = np.random.default_rng(1)
    t = np.arange(0, 10, 0.02)
    x = rng.normal(size=len(t))
    fast = pm._lag(t, x, 0.7, 0.3)
    jittered = t + np.r_[0, rng.uniform(-1e-3, 1e-3, len(t) - 2), 0]  # not uniform: loop
    a = np.exp(-0.02 / 0.7)
    ref = [0.3]
    for k in range(len(t) - 1):
        ref.append(a * ref[-1] + (1 - a) * x[k])
    assert fast == pytest.approx(np.array(ref), abs=1e-12)
    assert pm._lag(jittered, x, 0.7, 0.3) == pytest.approx(np.array(ref), abs=0.05)


def _coverage(vehicle, seeds, **kw):
    """Fraction of seeds whose chosen structure's 95 % intervals hold the physical K and τ
    (at the record's mean speed), and the last identification."""
    inside = 0
    for seed in seeds:
        t, u, v = ident.excite(vehicle, seed=seed, **kw)
        fits = pm.fit_all(t, u, v)
        f = fits["fopdt"] if pm.choose(fits) == "integrator" else fits[pm.choose(fits)]
        true = pm.linearised(vehicle, float(np.mean(v)))
        tau = "tau" if f.structure == "fopdt" else "tau1"
        pairs = (("K", "K"), (tau, "tau"))
        ok = [f.interval(n)[0] <= true[k] <= f.interval(n)[1] for n, k in pairs]
        inside += all(ok)
    return inside / len(seeds)


def test_true_parameters_lie_inside_the_intervals_of_a_fast_plant(tmp_path):
    """A car with 10× the e2o's drag (τ ≈ 20 s at 20 km/h, a vehicle file): over 12 noise
    seeds the 95 % intervals of K and τ hold the physical values at least 9 times (with a
    calibrated interval both hold in ~90 %; 8 or fewer of 12 has probability < 1 %)."""
    f = tmp_path / "draggy.yaml"
    f.write_text("base: e2o\nname: draggy\ndrag_coeff: 4.07\n")
    veh = pb.load_vehicle(str(f))
    assert pm.linearised(veh, 20 / 3.6)["tau"] == pytest.approx(20.0, rel=0.01)
    assert _coverage(veh, range(12), amplitude=0.01, period=20, duration=120) >= 9 / 12


def test_e2o_60s_record_names_what_it_cannot_identify():
    """The e2o at 20 km/h (τ ≈ 200 s) from the default 60 s square wave: the intervals hold
    the physical K and τ, are wider than the values, and the warning says only K/τ is
    identified and how long to drive; following the suggestion pins τ to a few %."""
    veh = pb.load_vehicle("e2o")
    assert _coverage(veh, range(6), amplitude=0.05, period=10, duration=60) >= 5 / 6
    res = identify_plant(out=None)
    assert res.chosen in ("second_order", "integrator")
    text = " ".join(res.warnings())
    assert "not identifiable from a 60 s record" in text or "no time constant" in text
    assert "only K/τ" in text or "only the initial slope K/τ" in text
    k, ks = res.fit.slope()
    assert abs(k - pm.linearised(veh, 20 / 3.6)["slope"]) < 3 * ks + 0.01 * k
    hint = res.suggestion()
    assert hint is not None and hint.startswith("--duration ")
    args = dict(zip(hint.split()[::2], map(float, hint.split()[1::2]), strict=True))
    t, u, v = ident.excite(veh, duration=args["--duration"], period=args["--period"],
                           amplitude=args["--amplitude"])  # fmt: skip
    fo = pm.fit_fopdt(t, u, v)
    lo, hi = fo.interval("tau")
    assert fo.unidentifiable() == [] and (hi - lo) / fo.values["tau"] < 0.1
    assert lo <= pm.linearised(veh, float(np.mean(v)))["tau"] <= hi


def test_information_criteria_choose_the_structure_that_generated_the_data():
    t = np.arange(0, 120, 0.02)
    u = 0.5 + 0.2 * np.sign(np.sin(2 * np.pi * t / 20))
    rng = np.random.default_rng(3)
    truths = {"integrator": pm.IPDT(k=0.4, theta=0.3, c=-0.2),
              "fopdt": FOPDT(K=3.0, tau=4.0, theta=0.3, b=0.2),
              "second_order": pm.SOPDT(K=3.0, tau1=4.0, tau2=1.0, theta=0.1, b=0.2)}  # fmt: skip
    for name, model in truths.items():
        v = model.simulate(t, u, 1.0) + rng.normal(0, 0.01, len(t))
        fits = pm.fit_all(t, u, v)
        assert pm.choose(fits) == name, {n: f.bic for n, f in fits.items()}
        assert fits[name].aic < min(f.aic for n, f in fits.items() if n != name) + 2


def test_identified_and_designed_pid_meets_specs_on_the_simulator():
    """e2o, step 0 → 20 km/h: overshoot < 10 %, steady-state error < 2 %."""
    veh = pb.load_vehicle("e2o")
    t, u, v = ident.excite(veh, "square", amplitude=0.05, period=10, duration=60)
    fits = pm.fit_all(t, u, v)
    assert fits["fopdt"].r2 > 0.97
    so = fits["second_order"]
    assert so.r2 >= fits["fopdt"].r2 - 1e-9
    lo, hi = so.interval("tau2")
    assert lo <= veh.powertrain_tau <= hi  # the powertrain lag, found
    gains = design_pid(fits[pm.choose(fits)].model, 20 / 3.6, rise_time=4.0)
    assert gains["reachable"]
    chk = check_on_simulator(veh, gains, 20.0)
    assert chk["status"] == "ok"
    assert chk["overshoot"] < 10.0 and chk["ss_error_pct"] < 2.0
    assert chk["rise_time"] == pytest.approx(4.0, rel=0.35)


def test_the_papers_100ms_rise_time_is_reported_unreachable():
    """Full throttle (1800 N on 905 kg, ~2 m/s²) cannot take the e2o 0 → 20 km/h from 10 %
    to 90 % in 0.1 s: at best 0.8 × 5.56 / 1.99 ≈ 2.2 s, plus the powertrain lag."""
    veh = pb.load_vehicle("e2o")
    fits = pm.fit_all(*ident.excite(veh, "square", amplitude=0.05, period=10, duration=60))
    d = design_pid(fits["second_order"].model, 20 / 3.6, rise_time=0.1)
    physical = 0.8 * (20 / 3.6) / (veh.max_drive_force / veh.mass)
    assert not d["reachable"] and d["min_rise_time"] == pytest.approx(physical, rel=0.15)
    assert design_pid(fits["second_order"].model, 20 / 3.6, rise_time=4.0)["reachable"]


@pytest.mark.parametrize(
    ("text", "needle"),
    [("", "missing column 't'"),
     ("t,throttle\n0,1\n", "missing column 'speed'"),
     ("t,throttle,speed\n" + "".join(f"{i},0.1,{i}\n" for i in range(5)) + "3,0.1,2\n",
      ":7: row 7: t 3 does not increase"),
     ("t,throttle,speed\n0,0.1,nan\n", ":2: row 2: NaN"),
     ("t,throttle,speed\n0,abc,1\n", ":2: row 2: expected numbers"),
     ("t,throttle,speed\n0,0.1,1\n1,0.1,1\n", "need at least 10 log rows")],
)  # fmt: skip
def test_bad_logs(tmp_path, text, needle):
    f = tmp_path / "log.csv"
    f.write_text(text)
    with pytest.raises(ConfigError) as exc:
        ident.read_log(f)
    assert str(exc.value).startswith(str(f)) and needle in str(exc.value)


def test_identify_cli_from_a_log(tmp_path):
    veh = pb.load_vehicle("e2o")
    t, u, v = ident.excite(veh, amplitude=0.05, duration=40)
    log = tmp_path / "drive.csv"
    log.write_text(
        "t,throttle,speed\n" + "".join(f"{a},{b},{c}\n" for a, b, c in zip(t, u, v, strict=True))
    )
    out = tmp_path / "id"
    cmd = [sys.executable, "-m", "pathbench", "identify", "--csv", str(log), "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "pid: {kp:" in proc.stdout
    assert (out / "fit.png").read_bytes()[:4] == b"\x89PNG" and (out / "ident.json").is_file()
    # a log of another car: the gains are not checked on the e2o unless --vehicle says so
    assert "not checked on a simulator" in proc.stdout and "e2o" not in proc.stdout
    info = json.loads((out / "ident.json").read_text())
    assert info["check"] is None and info["check_vehicle"] is None
    # dead time printed as a plain number, never as 1e-27
    assert "e-" not in proc.stdout.split("θ=")[1].split(" s")[0]
    checked = subprocess.run([*cmd, "--vehicle", "e2o"], capture_output=True, text=True,
                             timeout=120)  # fmt: skip
    assert checked.returncode == 0, checked.stderr
    assert "checked on the full simulator with vehicle e2o" in checked.stdout
    bad = subprocess.run([sys.executable, "-m", "pathbench", "identify", "--csv",
                          str(tmp_path / "none.csv")], capture_output=True, text=True)  # fmt: skip
    assert bad.returncode == 2 and "none.csv: file not found" in bad.stderr


def test_square_and_sine_compared_as_a_campaign_with_the_claim(tmp_path):
    """``--input square,sine``: one identification per input, the designs run side by side
    (truth and EKF), the report has the fits with intervals, the designs and the paper's
    square-against-sine claim with a verdict (a tie is a verdict: not "more fluctuation")."""
    from pathbench.longitudinal.compare import compare_inputs, parse_inputs
    from pathbench.report.build import build_report

    out = tmp_path / "id"
    claims = Path(__file__).resolve().parent.parent / "campaigns/claims/paper.yaml"
    res = compare_inputs(["square", "sine"], out, claims=claims, duration=40.0,
                         run_kwargs={"executor": "serial"})  # fmt: skip
    assert res.summary.exit_code == 0 and set(res.designs) == {"square", "sine"}
    assert (out / "square/ident.json").is_file() and (out / "sine/fit.png").is_file()
    rep = build_report(out)
    md = (rep.out / "report.md").read_text()
    assert "## Identification: fitted models" in md and "## Identification: designs" in md
    assert "pid_square, ekf" in md and "pid_sine, truth" in md
    row = next(ln for ln in md.splitlines() if "the sine's make the throttle fluctuate" in ln)
    assert "| holds |" in row or "| does not hold |" in row or "| partly |" in row
    with pytest.raises(ConfigError, match="expected distinct inputs"):
        parse_inputs("square,square")
    with pytest.raises(ConfigError, match="unknown input 'saw'"):
        parse_inputs("square,saw")
