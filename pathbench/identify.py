"""Longitudinal plant identification (throttle → speed) and PID gain design.

1. **Excite** — drive the simulated car open-loop on a straight with a square or
   sine throttle around the throttle that holds the start speed (or read a log of
   a real car: CSV with ``t, throttle, speed`` columns).
2. **Fit** — by least squares (``scipy.optimize.least_squares``) on the measured
   speed, a first order plus dead time model and a second-order one::

       FOPDT:  τ v̇ = K u(t − θ) − v + b
       SOPDT:  two first-order lags τ1, τ2 in series, gain K, delay θ, offset b

   (``b`` absorbs the resistances at the operating point). The fit is reported with
   its parameters and R².
3. **Design** — PID gains for the identified FOPDT model: Skogestad's SIMC rule
   (``τ_c = t_rise / 2.2``) gives the start, then Nelder–Mead minimises the
   integrated squared error of the model's closed-loop step response (same
   discrete PID law, saturation and anti-windup as the ``pid`` speed controller)
   with penalties that enforce overshoot < 10 %, steady-state error < 2 % and the
   chosen rise time.
4. **Check** — the gains on the full simulator: a step 0 → target on a straight.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np
from scipy.optimize import least_squares, minimize

from pathbench.errors import ConfigError
from pathbench.metrics import overshoot_of, rise_time_of, settled_after
from pathbench.speed.pid import pid_output
from pathbench.vehicle.params import VehicleParams


# --------------------------------------------------------------------------- models
def _delayed(t: np.ndarray, u: np.ndarray, theta: float) -> np.ndarray:
    """``u(t − θ)`` by linear interpolation (u before the start held at u[0])."""
    return np.interp(t - theta, t, u, left=u[0])


def _lag(t: np.ndarray, x: np.ndarray, tau: float, y0: float) -> np.ndarray:
    """Response of ``τ ẏ = x − y`` to a piecewise-constant ``x`` sampled at ``t``."""
    y = np.empty_like(x)
    y[0] = y0
    dt = np.diff(t)
    a = np.exp(-dt / max(tau, 1e-9))
    for k in range(len(x) - 1):
        y[k + 1] = a[k] * y[k] + (1.0 - a[k]) * x[k]
    return y


@dataclass(frozen=True)
class FOPDT:
    """First order plus dead time: ``τ v̇ = K u(t − θ) − v + b``."""

    K: float  # [m/s per unit throttle]
    tau: float  # [s]
    theta: float  # [s]
    b: float  # [m/s]

    def simulate(self, t: np.ndarray, u: np.ndarray, v0: float) -> np.ndarray:
        return _lag(t, self.K * _delayed(t, u, self.theta) + self.b, self.tau, v0)


@dataclass(frozen=True)
class SOPDT:
    """Two lags in series with gain ``K``, delay ``θ`` and offset ``b``."""

    K: float
    tau1: float
    tau2: float
    theta: float
    b: float

    def simulate(self, t: np.ndarray, u: np.ndarray, v0: float) -> np.ndarray:
        x = self.K * _delayed(t, u, self.theta) + self.b
        return _lag(t, _lag(t, x, self.tau1, v0), self.tau2, v0)


def r_squared(y: np.ndarray, yhat: np.ndarray) -> float:
    """Coefficient of determination."""
    ss_tot = float(np.sum((y - np.mean(y)) ** 2))
    return 1.0 - float(np.sum((y - yhat) ** 2)) / ss_tot if ss_tot > 0 else math.nan


def fit_fopdt(t: np.ndarray, u: np.ndarray, v: np.ndarray) -> tuple[FOPDT, float]:
    """Least-squares FOPDT fit; returns the model and R²."""
    slope = np.polyfit(t, v, 1)[0]
    du = float(np.std(u)) or 1.0
    x0 = [max(abs(slope) * 20 / du, 0.1), 20.0, 0.2, 0.0]

    def res(p: np.ndarray) -> np.ndarray:
        return FOPDT(*p).simulate(t, u, float(v[0])) - v

    lo, hi = [1e-6, 0.05, 0.0, -np.inf], [np.inf, 1e4, 5.0, np.inf]
    best = None
    for tau0 in (2.0, 20.0, 200.0):
        x0[1] = tau0
        x0[0] = max(abs(slope) * tau0 / du, 0.1)
        r = least_squares(res, x0, bounds=(lo, hi), x_scale="jac")
        if best is None or r.cost < best.cost:
            best = r
    assert best is not None
    m = FOPDT(*best.x)
    return m, r_squared(v, m.simulate(t, u, float(v[0])))


def fit_sopdt(t: np.ndarray, u: np.ndarray, v: np.ndarray, first: FOPDT) -> tuple[SOPDT, float]:
    """Least-squares second-order fit started from the FOPDT one; model and R²."""

    def res(p: np.ndarray) -> np.ndarray:
        return SOPDT(*p).simulate(t, u, float(v[0])) - v

    x0 = [first.K, first.tau, max(0.1 * first.tau, 0.05), first.theta, first.b]
    r = least_squares(
        res,
        x0,
        bounds=([1e-6, 0.05, 0.01, 0.0, -np.inf], [np.inf, 1e4, 1e3, 5.0, np.inf]),
        x_scale="jac",
    )
    m = SOPDT(*r.x)
    return m, r_squared(v, m.simulate(t, u, float(v[0])))


# --------------------------------------------------------------------------- data
def excite(
    vehicle: VehicleParams,
    kind: str = "square",
    *,
    amplitude: float = 0.05,
    period: float = 10.0,
    duration: float = 60.0,
    v0_kmh: float = 20.0,
    offset: float | None = None,
    dt: float = 0.02,
) -> tuple[np.ndarray, ...]:
    """Open-loop throttle experiment on the simulated car (straight, steering held at 0).

    Returns ``(t [s], throttle [-], speed [m/s])`` sampled every ``dt``. The default
    offset is the throttle that holds ``v0_kmh``; keep ``offset − amplitude ≥ 0`` or the
    input reaches the brakes, whose gain is several times the drive's.
    """
    from pathbench.vehicle.actuators import Powertrain, resistance_force
    from pathbench.vehicle.models import BicycleModel

    if kind not in ("square", "sine"):
        raise ConfigError(f"unknown input '{kind}'", key="--input", hint="square or sine")
    v = v0_kmh / 3.6
    pt = Powertrain(vehicle, 0.01)
    f0 = resistance_force(vehicle, v) if v > 0 else 0.0
    pt.reset(f0)
    u0 = pt.throttle_for(f0, v) if offset is None else offset
    model = BicycleModel(vehicle)
    n = int(round(duration / dt)) + 1
    ts = np.arange(n) * dt
    us = np.empty(n)
    vs = np.empty(n)
    st = (0.0, 0.0, 0.0, v, 0.0, 0.0)
    sub = int(round(dt / 0.01))
    for k in range(n):
        t = ts[k]
        if kind == "square":
            u = u0 + (amplitude if (t % period) < 0.5 * period else -amplitude)
        else:
            u = u0 + amplitude * math.sin(2 * math.pi * t / period)
        us[k] = u
        vs[k] = st[3]
        for _ in range(sub):
            fx = pt.advance(u, st[3])
            st = model.step(*st, 0.0, 0.0, fx, 0.01)
    return ts, us, vs


def read_log(path: str | FsPath) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``t, throttle, speed`` columns of a CSV log (time strictly increasing, ≥ 10 rows)."""
    from pathbench.csvio import read_columns

    c = read_columns(path, ("t", "throttle", "speed"), what="log", increasing="t", min_rows=10)
    return c["t"], c["throttle"], c["speed"]


# --------------------------------------------------------------------------- design
def closed_loop(
    model: FOPDT,
    kp: float,
    ki: float,
    kd: float,
    v_target: float,
    duration: float = 40.0,
    dt: float = 0.02,
) -> tuple[np.ndarray, np.ndarray]:
    """Step 0 → v_target of the model under the ``pid`` speed law (saturation, anti-windup)."""
    n = int(round(duration / dt)) + 1
    t = np.arange(n) * dt
    nd = int(round(model.theta / dt))
    a = math.exp(-dt / model.tau)
    v = 0.0
    integ = 0.0
    v_prev = 0.0
    buf = [0.0] * (nd + 1)
    out = np.empty(n)
    for k in range(n):
        out[k] = v
        dv = (v - v_prev) / dt
        v_prev = v
        u, integ = pid_output(0.0, kp, ki, v_target - v, integ, dt, -kd * dv)
        buf.append(u)
        ud = buf.pop(0)
        # the offset b is the resistance at the operating point: it acts when moving
        b = model.b if v > 0.1 else 0.0
        v = a * v + (1 - a) * (model.K * ud + b)
        v = max(v, 0.0)
    return t, out


def step_figures(t: np.ndarray, v: np.ndarray, target: float) -> dict[str, float]:
    """Rise time (10–90 %), overshoot [%], 2 % settling time, steady-state error [%]
    (NaN where the response never gets there), as in :mod:`pathbench.metrics`."""
    frac = v / target
    ss = abs(float(np.mean(frac[t >= t[-1] - 2.0])) - 1.0) * 100.0
    return {
        "rise_time": rise_time_of(t, frac),
        "overshoot": overshoot_of(frac),
        "settling_time": settled_after(t, np.abs(frac - 1.0) > 0.02),
        "ss_error_pct": ss,
    }


def design_pid(
    model: FOPDT,
    v_target: float,
    rise_time: float = 4.0,
    overshoot_max: float = 10.0,
    ss_max: float = 2.0,
) -> dict[str, Any]:
    """PID gains (kd = 0: a PI is enough for a first-order plant) meeting the specs on ``model``."""
    tau_c = max(rise_time / 2.2, 1e-3)
    kp0 = model.tau / (model.K * (tau_c + model.theta))  # SIMC
    ki0 = kp0 / min(model.tau, 4.0 * (tau_c + model.theta))

    def cost(x: np.ndarray) -> float:
        kp, ki = float(np.exp(x[0])), float(np.exp(x[1]))
        t, v = closed_loop(model, kp, ki, 0.0, v_target)
        f = step_figures(t, v, v_target)
        ise = float(np.mean((v - v_target) ** 2)) / v_target**2
        pen = 0.0
        pen += 10.0 * max(0.0, f["overshoot"] - 0.8 * overshoot_max) ** 2
        pen += 10.0 * max(0.0, f["ss_error_pct"] - 0.5 * ss_max) ** 2
        rt = f["rise_time"] if math.isfinite(f["rise_time"]) else 10 * rise_time
        pen += ((rt - rise_time) / rise_time) ** 2
        return ise + pen

    r = minimize(
        cost,
        np.log([kp0, ki0]),
        method="Nelder-Mead",
        options={"xatol": 1e-3, "fatol": 1e-6, "maxiter": 300},
    )
    kp, ki = float(np.exp(r.x[0])), float(np.exp(r.x[1]))
    t, v = closed_loop(model, kp, ki, 0.0, v_target)
    return {
        "kp": kp,
        "ki": ki,
        "kd": 0.0,
        "start": {"kp": kp0, "ki": ki0},
        "model_step": step_figures(t, v, v_target),
    }


def check_on_simulator(
    vehicle: VehicleParams,
    gains: dict[str, float],
    v_target_kmh: float = 20.0,
    duration: float = 40.0,
) -> dict[str, float]:
    """Step 0 → target on the full simulator (long straight, Stanley); step-response metrics."""
    from pathbench.courses import build_course
    from pathbench.runspec import RunSpec
    from pathbench.sim import simulate

    spec = RunSpec.create(
        course=build_course("straight", {"length": 2000.0}),
        speed_kmh=v_target_kmh,
        tracker="stanley",
        vehicle=vehicle,
        speed_params={k: gains[k] for k in ("kp", "ki", "kd")},
        profile=("step", {"v0_kmh": 0.0, "t_step": 1.0}),
        sim={"duration_s": duration},
    )
    res = simulate(spec)
    m = res.metrics
    v1 = v_target_kmh / 3.6
    return {
        "rise_time": m["rise_time"],
        "overshoot": m["overshoot"],
        "settling_time": m["settling_time"],
        "ss_error_pct": abs(m["ss_speed_error"]) / v1 * 100.0,
        "status": res.status,
    }


def summary(fo: FOPDT, r2_fo: float, so: SOPDT, r2_so: float) -> dict[str, Any]:
    """JSON-able fit summary."""
    return {"fopdt": {**asdict(fo), "r2": r2_fo}, "sopdt": {**asdict(so), "r2": r2_so}}


@dataclass
class Identification:
    """What :func:`identify_plant` found, designed, checked and wrote.

    Attributes
    ----------
    source : str
        Where the data came from (a log file, or the simulated car and input).
    fopdt, sopdt : FOPDT, SOPDT
        The fitted models, with ``r2_fopdt``, ``r2_sopdt`` their coefficients of
        determination.
    design : dict
        PID gains designed on the FOPDT model and its closed-loop step figures.
    check : dict or None
        The gains' step response on the full simulator of ``check_vehicle``; None when
        a log of another car was given without a vehicle to check on.
    files : list of Path
        ``fit.png``, ``ident.json``, ``pid.yaml``.
    """

    source: str
    fopdt: FOPDT
    r2_fopdt: float
    sopdt: SOPDT
    r2_sopdt: float
    design: dict[str, Any]
    check: dict[str, Any] | None
    check_vehicle: str | None
    target_kmh: float
    csv: str | None = None
    files: list[FsPath] = field(default_factory=list)

    def snippet(self) -> str:
        """The designed gains as a campaign's ``speed_controller`` section."""
        d = self.design
        return (
            f"speed_controller:\n  pid: {{kp: {d['kp']:.4g}, ki: {d['ki']:.4g}, kd: {d['kd']:.4g}}}"
        )

    def model_rows(self) -> list[tuple[str, str, str]]:
        """(model, parameters, R²) for display (dead times in plain seconds)."""
        fo, so = self.fopdt, self.sopdt
        return [
            ("FOPDT", f"K={fo.K:.4g} m/s, τ={fo.tau:.4g} s, θ={fo.theta:.3f} s, b={fo.b:.4g}",
             f"{self.r2_fopdt:.5f}"),
            ("2nd order", f"K={so.K:.4g}, τ1={so.tau1:.4g} s, τ2={so.tau2:.3f} s, "
             f"θ={so.theta:.3f} s", f"{self.r2_sopdt:.5f}"),
        ]  # fmt: skip

    def summary_lines(self) -> list[str]:
        """The design and the check, in words."""
        ms, cs = self.design["model_step"], self.check
        lines = [
            f"designed on the FOPDT model: rise {ms['rise_time']:.2f} s, overshoot "
            f"{ms['overshoot']:.1f} %, steady-state error {ms['ss_error_pct']:.2f} %"
        ]
        if cs is None:
            lines.append(
                f"not checked on a simulator: {self.csv} is a log of another car; give "
                "--vehicle (a preset or a vehicle file of that car) to check the gains on "
                "its simulation"
            )
        else:
            lines.append(
                f"checked on the full simulator with vehicle {self.check_vehicle} (0 → "
                f"{self.target_kmh:g} km/h): rise {cs['rise_time']:.2f} s, overshoot "
                f"{cs['overshoot']:.1f} %, settling {cs['settling_time']:.2f} s, steady-state "
                f"error {cs['ss_error_pct']:.2f} %"
            )
        return lines


def identify_plant(
    *,
    vehicle: str | None = None,
    input_: str = "square",
    amplitude: float = 0.05,
    period: float = 10.0,
    duration: float = 60.0,
    v0_kmh: float = 20.0,
    csv: str | os.PathLike[str] | None = None,
    target_kmh: float = 20.0,
    rise_time: float = 4.0,
    out: str | os.PathLike[str] = "results/identify",
) -> Identification:
    """Identify the throttle → speed plant, design PID gains for it, check them, and write
    ``fit.png``, ``ident.json`` and ``pid.yaml`` into ``out``.

    The data is a log (``csv``: ``t, throttle, speed``) or an open-loop drive of the
    simulated ``vehicle`` (default e2o) with a square or sine throttle around the throttle
    that holds ``v0_kmh``. The gains are checked on the simulator of ``vehicle``; for a
    log of another car only when ``vehicle`` is given.
    """
    from pathbench.report.plots import identification_fit, save
    from pathbench.store import write_json, write_text
    from pathbench.vehicle_files import load_vehicle

    veh = load_vehicle(vehicle or "e2o") if (vehicle or csv is None) else None
    if csv is not None:
        t, u, v = read_log(csv)
        source = str(csv)
    else:
        assert veh is not None
        t, u, v = excite(
            veh, input_, amplitude=amplitude, period=period, duration=duration, v0_kmh=v0_kmh
        )
        source = f"simulated {veh.name}, {input_} input"
    fo, r2_fo = fit_fopdt(t, u, v)
    so, r2_so = fit_sopdt(t, u, v, fo)
    dest = FsPath(out)
    dest.mkdir(parents=True, exist_ok=True)
    curves = {
        f"FOPDT (R² {r2_fo:.4f})": fo.simulate(t, u, v[0]),
        f"second order (R² {r2_so:.4f})": so.simulate(t, u, v[0]),
    }
    save(identification_fit(t, u, v, curves), dest / "fit.png")
    design = design_pid(fo, target_kmh / 3.6, rise_time=rise_time)
    check = check_on_simulator(veh, design, target_kmh) if veh is not None else None
    res = Identification(
        source, fo, r2_fo, so, r2_so, design, check,
        veh.name if (veh is not None and check is not None) else None,
        target_kmh, str(csv) if csv is not None else None,
    )  # fmt: skip
    write_json(dest / "ident.json", {"source": source, **summary(fo, r2_fo, so, r2_so),
                                     "design": design, "check": check,
                                     "check_vehicle": res.check_vehicle})  # fmt: skip
    write_text(dest / "pid.yaml", res.snippet() + "\n")
    res.files = [dest / "fit.png", dest / "ident.json", dest / "pid.yaml"]
    return res
