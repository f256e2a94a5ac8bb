"""Plant identification and PID design."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import pathbench as pb
from pathbench import identify as ident
from pathbench.errors import ConfigError


def test_recovers_a_known_first_order_plant():
    true = ident.FOPDT(K=3.0, tau=4.0, theta=0.3, b=0.2)
    t = np.arange(0, 80, 0.02)
    u = 0.5 + 0.2 * np.sign(np.sin(2 * np.pi * t / 10))
    rng = np.random.default_rng(0)
    v = true.simulate(t, u, 0.0) + rng.normal(0, 0.005, len(t))
    fit, r2 = ident.fit_fopdt(t, u, v)
    gain = fit.K
    assert gain == pytest.approx(3.0, rel=0.02)
    assert fit.tau == pytest.approx(4.0, rel=0.02)
    assert fit.theta == pytest.approx(0.3, abs=0.05) and r2 > 0.999


def test_identified_and_designed_pid_meets_specs_on_the_simulator():
    """e2o, step 0 → 20 km/h: overshoot < 10 %, steady-state error < 2 %."""
    veh = pb.load_vehicle("e2o")
    t, u, v = ident.excite(veh, "square", amplitude=0.05, period=10, duration=60)
    fo, r2 = ident.fit_fopdt(t, u, v)
    assert r2 > 0.99
    so, r2s = ident.fit_sopdt(t, u, v, fo)
    assert r2s >= r2 - 1e-9
    assert so.tau2 == pytest.approx(veh.powertrain_tau, rel=0.2)  # the powertrain lag, found
    gains = ident.design_pid(fo, 20 / 3.6, rise_time=4.0)
    chk = ident.check_on_simulator(veh, gains, 20.0)
    assert chk["status"] == "ok"
    assert chk["overshoot"] < 10.0 and chk["ss_error_pct"] < 2.0
    assert chk["rise_time"] == pytest.approx(4.0, rel=0.35)
    sine = ident.excite(veh, "sine", amplitude=0.05, period=10, duration=40)
    assert ident.fit_fopdt(*sine)[1] > 0.99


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
