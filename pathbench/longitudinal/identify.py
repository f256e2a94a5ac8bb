"""Longitudinal plant identification (throttle → speed) and PID gain design.

1. **Excite** — drive the simulated car open-loop on a straight with a square or
   sine throttle around the throttle that holds the start speed, its speed measured with
   the wheel encoder's noise (or read a log of a real car: CSV with ``t, throttle,
   speed`` columns).
2. **Fit** — three structures by least squares, each with standard errors and 95 %
   confidence intervals, and the one with the lowest BIC chosen
   (:mod:`pathbench.longitudinal.plant_models`). A parameter whose interval is wider than its
   value is named as not identifiable from the record, with what is (the initial slope ``K/τ``),
   and a longer experiment is suggested (:meth:`Identification.warnings`).
3. **Design** — PI gains for the chosen model (:mod:`pathbench.longitudinal.pid_design`), with the
   rise-time target checked against what full throttle allows.
4. **Check** — the gains on the full simulator: a step 0 → target on a straight.

:func:`identify_plant` does all four and writes ``fit.png``, ``ident.json`` and
``pid.yaml``; :mod:`pathbench.longitudinal.compare` runs it for several inputs and compares the
designs on the simulator.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np

from pathbench.core.errors import ConfigError
from pathbench.longitudinal.plant_models import Fit, choose, fit_all, linearised
from pathbench.model.vehicle.params import VehicleParams

#: the symbols the messages use for the parameters
SYMBOL = {
    "k": "k",
    "K": "K",
    "tau": "τ",
    "tau1": "τ1",
    "tau2": "τ2",
    "theta": "θ",
    "b": "b",
    "c": "c",
}
#: the display names of the structures
TITLE = {"integrator": "integrator + dead time", "fopdt": "FOPDT", "second_order": "2nd order"}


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
    noise: float = 0.02,
    seed: int = 0,
) -> tuple[np.ndarray, ...]:
    """Open-loop throttle experiment on the simulated car (straight, steering held at 0).

    Returns ``(t [s], throttle [-], measured speed [m/s])`` sampled every ``dt``; the speed
    carries white measurement noise of standard deviation ``noise`` [m/s] (default the
    wheel encoder's, :mod:`pathbench.control.estimation`; seeded by ``seed``). The default offset is
    the throttle that holds ``v0_kmh``; keep ``offset − amplitude ≥ 0`` or the input
    reaches the brakes, whose gain is several times the drive's.
    """
    from pathbench.model.vehicle.actuators import Powertrain, resistance_force
    from pathbench.model.vehicle.models import BicycleModel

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
    if noise > 0:
        vs = vs + np.random.default_rng(seed).normal(0.0, noise, n)
    return ts, us, vs


def read_log(path: str | FsPath) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``t, throttle, speed`` columns of a CSV log (time strictly increasing, ≥ 10 rows)."""
    from pathbench.core.csvio import read_columns

    c = read_columns(path, ("t", "throttle", "speed"), what="log", increasing="t", min_rows=10)
    return c["t"], c["throttle"], c["speed"]


def plain(x: float, digits: int = 4) -> str:
    """``x`` to ``digits`` significant digits, 0 for a value below 1e-9 (a dead time at
    its bound prints as 0, never as 5e-29)."""
    return "0" if abs(x) < 1e-9 else f"{x:.{digits}g}"


def _rounded(x: float, step: float) -> float:
    return max(step, math.ceil(x / step) * step)


@dataclass
class Identification:
    """What :func:`identify_plant` found, designed, checked and wrote.

    Attributes
    ----------
    source : str
        Where the data came from (a log file, or the simulated car and input).
    fits : dict of str to Fit
        The three fitted structures; ``chosen`` the one with the lowest BIC.
    design : dict
        PI gains designed on the chosen model and its closed-loop step figures
        (:func:`pathbench.longitudinal.pid_design.design_pid`).
    check : dict or None
        The gains' step response on the full simulator of ``check_vehicle``; None when
        a log of another car was given without a vehicle to check on.
    experiment : dict
        The input's settings (``input``, ``amplitude``, ``period`` [s], ``duration`` [s],
        ``v0_kmh``), empty for a log.
    truth : dict or None
        For the simulated car, its physical linearisation at the record's mean speed
        (:func:`pathbench.longitudinal.plant_models.linearised`).
    files : list of Path
        ``fit.png``, ``ident.json``, ``pid.yaml``.
    """

    source: str
    fits: dict[str, Fit]
    chosen: str
    design: dict[str, Any]
    check: dict[str, Any] | None
    check_vehicle: str | None
    target_kmh: float
    experiment: dict[str, Any] = field(default_factory=dict)
    truth: dict[str, float] | None = None
    csv: str | None = None
    files: list[FsPath] = field(default_factory=list)

    @property
    def fit(self) -> Fit:
        """The chosen fit."""
        return self.fits[self.chosen]

    def snippet(self) -> str:
        """The designed gains as a campaign's ``speed_controller`` section."""
        d = self.design
        return (
            f"speed_controller:\n  pid: {{kp: {d['kp']:.4g}, ki: {d['ki']:.4g}, kd: {d['kd']:.4g}}}"
        )

    def model_rows(self) -> list[tuple[str, str, str, str, str]]:
        """(model, parameters ± 95 % half-widths, R², BIC, chosen) for display."""
        rows = []
        for name, f in self.fits.items():
            parts = []
            for p, val in f.values.items():
                lo, hi = f.interval(p)
                unit = {"theta": " s", "tau": " s", "tau1": " s", "tau2": " s"}.get(p, "")
                mark = " (not identifiable)" if p in f.unidentifiable() else ""
                parts.append(f"{SYMBOL[p]}={plain(val)} ± {plain((hi - lo) / 2, 2)}{unit}{mark}")
            rows.append(
                (
                    TITLE[name],
                    ", ".join(parts),
                    f"{f.r2:.5f}",
                    f"{f.bic:.1f}",
                    "chosen" if name == self.chosen else "",
                )
            )
        return rows

    def warnings(self) -> list[str]:
        """Plain statements of what the record does not pin down, and how to pin it."""
        f, out = self.fit, []
        dur = f"{f.duration:.0f} s"
        k, ks = f.slope()
        slope = f"{k:.4g} ± {1.96 * ks:.2g} m/s² per unit throttle"
        if self.chosen == "integrator":
            out.append(
                f"no time constant is visible in the {dur} record (BIC chooses an "
                f"integrator): τ is much longer than the record; only the initial "
                f"slope K/τ = {slope} is identified"
            )
        bad = [p for p in f.unidentifiable() if p != "tau2"]
        if bad:
            tau = "τ" if self.chosen == "fopdt" else "τ1"
            out.append(
                f"{', '.join(SYMBOL[p] for p in bad)} not identifiable from a {dur} "
                f"record (95 % interval wider than the value): only K/{tau} = "
                f"{slope} is identified"
            )
        if "tau2" in f.unidentifiable():
            out.append("the second lag τ2 is not identifiable from this record")
        hint = self.suggestion()
        if hint and (bad or self.chosen == "integrator"):
            out.append(f"to pin τ, drive several τ long: {hint}")
        return out

    def suggestion(self) -> str | None:
        """Experiment settings that should make the time constant identifiable (None for a
        log): a record about four times the estimated τ (at most 20 times the present
        record), a square period of half τ, and an amplitude that keeps the speed within
        about 10 % of the start speed. τ's interval may be very wide; if the new record's
        is still wide, its own suggestion goes further."""
        if not self.experiment:
            return None
        f = self.fit if self.chosen != "integrator" else self.fits["fopdt"]
        tau = f.values["tau" if f.structure == "fopdt" else "tau1"]
        tau = min(max(tau, f.duration), 20.0 * f.duration)
        period = _rounded(tau / 2, 10.0)
        slope = max(abs(f.slope()[0]), 1e-6)
        amp = min(
            self.experiment["amplitude"],
            0.1 * self.experiment["v0_kmh"] / 3.6 / (slope * period / 2),
        )
        amp = float(f"{amp:.2g}")
        return f"--duration {_rounded(4 * tau, 50.0):g} --period {period:g} --amplitude {amp:g}"

    def summary_lines(self) -> list[str]:
        """The choice, the warnings, the design and the check, in words."""
        ms, cs, d = self.design["model_step"], self.check, self.design
        lines = [f"chosen by BIC: {TITLE[self.chosen]}"]
        lines += [f"warning: {w}" for w in self.warnings()]
        tgt = d["target"]
        lines.append(
            f"designed on the {TITLE[self.chosen]} model: rise {ms['rise_time']:.2f} s "
            f"(target {tgt['rise_time']:g} s), overshoot {ms['overshoot']:.1f} %, "
            f"steady-state error {ms['ss_error_pct']:.2f} %"
        )
        if not d["reachable"]:
            lines.append(
                f"warning: a rise time of {tgt['rise_time']:g} s is unreachable: full "
                f"throttle gives at best {d['min_rise_time']:.2f} s on the identified model "
                "(the drive force limits the acceleration)"
            )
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
                f"error {cs['ss_error_pct']:.2f} %, throttle activity "
                f"{cs['throttle_activity']:.2g}"
            )
        return lines

    def to_dict(self) -> dict[str, Any]:
        """JSON-able record (``ident.json``)."""
        return {
            "source": self.source,
            "experiment": self.experiment,
            "chosen": self.chosen,
            "fits": {n: f.to_dict() for n, f in self.fits.items()},
            "warnings": self.warnings(),
            "suggestion": self.suggestion(),
            "truth": self.truth,
            "design": self.design,
            "check": self.check,
            "check_vehicle": self.check_vehicle,
            "target_kmh": self.target_kmh,
        }


def _fit_label(name: str, fit: Fit, chosen: str) -> str:
    """The legend label of one fitted model: its title, R², BIC and whether BIC chose it."""
    mark = ", chosen" if name == chosen else ""
    return f"{TITLE[name]} (R² {fit.r2:.4f}, BIC {fit.bic:.0f}{mark})"


def identify_plant(
    *,
    vehicle: str | None = None,
    input_: str = "square",
    amplitude: float = 0.05,
    period: float = 10.0,
    duration: float = 60.0,
    v0_kmh: float = 20.0,
    noise: float = 0.02,
    csv: str | os.PathLike[str] | None = None,
    target_kmh: float = 20.0,
    rise_time: float = 4.0,
    out: str | os.PathLike[str] | None = "results/identify",
) -> Identification:
    """Identify the throttle → speed plant, design PID gains for it, check them, and write
    ``fit.png``, ``ident.json`` and ``pid.yaml`` into ``out`` (None: write nothing).

    The data is a log (``csv``: ``t, throttle, speed``) or an open-loop drive of the
    simulated ``vehicle`` (default e2o) with a square or sine throttle around the throttle
    that holds ``v0_kmh``, speed noise ``noise`` [m/s]. The gains are checked on the
    simulator of ``vehicle``; for a log of another car only when ``vehicle`` is given.
    """
    from pathbench.longitudinal.pid_design import check_on_simulator, design_pid
    from pathbench.model.vehicle_files import load_vehicle
    from pathbench.plots.runs import save
    from pathbench.plots.speed import identification_fit
    from pathbench.results.files import write_json, write_text

    veh = load_vehicle(vehicle or "e2o") if (vehicle or csv is None) else None
    experiment: dict[str, Any] = {}
    if csv is not None:
        t, u, v = read_log(csv)
        source = str(csv)
    else:
        assert veh is not None
        t, u, v = excite(
            veh,
            input_,
            amplitude=amplitude,
            period=period,
            duration=duration,
            v0_kmh=v0_kmh,
            noise=noise,
        )
        source = f"simulated {veh.name}, {input_} input"
        experiment = {
            "input": input_,
            "amplitude": amplitude,
            "period": period,
            "duration": duration,
            "v0_kmh": v0_kmh,
            "noise": noise,
        }
    fits = fit_all(t, u, v)
    chosen = choose(fits)
    design = design_pid(fits[chosen].model, target_kmh / 3.6, rise_time=rise_time)
    check = check_on_simulator(veh, design, target_kmh) if veh is not None else None
    truth = linearised(veh, float(np.mean(v))) if (veh is not None and csv is None) else None
    res = Identification(
        source,
        fits,
        chosen,
        design,
        check,
        veh.name if (veh is not None and check is not None) else None,
        target_kmh,
        experiment,
        truth,
        str(csv) if csv is not None else None,
    )
    if out is None:
        return res
    dest = FsPath(out)
    dest.mkdir(parents=True, exist_ok=True)
    curves = {_fit_label(n, f, chosen): f.model.simulate(t, u, f.v0) for n, f in fits.items()}
    save(identification_fit(t, u, v, curves), dest / "fit.png")
    write_json(dest / "ident.json", res.to_dict())
    write_text(dest / "pid.yaml", res.snippet() + "\n")
    res.files = [dest / "fit.png", dest / "ident.json", dest / "pid.yaml"]
    return res
