"""PID speed gains designed on an identified plant model, and their check on the simulator.

Design: Skogestad's SIMC rule (``τ_c = t_rise / 2.2``) gives the start — for an integrator
``Kp = 1 / (k (τ_c + θ))``, for a FOPDT ``Kp = τ / (K (τ_c + θ))``, for the second-order
model the FOPDT rule after the half rule (``τ1 + τ2/2``, ``θ + τ2/2``), and
``Ki = Kp / min(τ, 4 (τ_c + θ))`` — then Nelder–Mead minimises the integrated squared
error of the model's closed-loop step response (the ``pid`` speed controller's law,
:func:`pathbench.control.speed.pid.pid_output`: saturation at ±1 and anti-windup) with penalties
that enforce overshoot < 10 %, steady-state error < 2 % and the chosen rise time.

A rise time faster than full throttle gives cannot be designed: :func:`min_rise_time` is the
rise time of the model at full throttle from rest, and a target below it is reported as
unreachable (the paper's 100 ms on a car whose full drive force gives ~2 m/s² is such a
target: 0 → 20 km/h takes at least ~2.3 s from 10 % to 90 %).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.optimize import minimize

from pathbench.control.speed.pid import pid_output
from pathbench.longitudinal.plant_models import FOPDT, IPDT, SOPDT, PlantModel
from pathbench.model.vehicle.params import VehicleParams
from pathbench.sim.metrics import overshoot_of, rise_time_of, settled_after


def closed_loop(
    model: PlantModel,
    kp: float,
    ki: float,
    kd: float,
    v_target: float,
    duration: float = 40.0,
    dt: float = 0.02,
) -> tuple[np.ndarray, np.ndarray]:
    """Step 0 → ``v_target`` [m/s] of ``model`` under the ``pid`` speed law; (t [s], v [m/s])."""
    n = int(round(duration / dt)) + 1
    t = np.arange(n) * dt
    nd = int(round(model.theta / dt))
    step, s = model.stepper(dt)
    integ = 0.0
    v_prev = 0.0
    buf = [0.0] * (nd + 1)
    out = np.empty(n)
    for k in range(n):
        v = s[-1]
        out[k] = v
        dv = (v - v_prev) / dt
        v_prev = v
        u, integ = pid_output(0.0, kp, ki, v_target - v, integ, dt, -kd * dv)
        buf.append(u)
        s = step(s, buf.pop(0))
    return t, out


def open_loop(model: PlantModel, u: float, duration: float, dt: float = 0.02) -> np.ndarray:
    """Speed [m/s] of ``model`` from rest under a constant throttle ``u``."""
    n = int(round(duration / dt)) + 1
    nd = int(round(model.theta / dt))
    step, s = model.stepper(dt)
    out = np.empty(n)
    for k in range(n):
        out[k] = s[-1]
        s = step(s, u if k >= nd else 0.0)
    return out


def step_figures(t: np.ndarray, v: np.ndarray, target: float) -> dict[str, float]:
    """Rise time (10–90 %) [s], overshoot [%], 2 % settling time [s], steady-state error [%]
    (NaN where the response never gets there), as in :mod:`pathbench.sim.metrics`."""
    frac = v / target
    ss = abs(float(np.mean(frac[t >= t[-1] - 2.0])) - 1.0) * 100.0
    return {
        "rise_time": rise_time_of(t, frac),
        "overshoot": overshoot_of(frac),
        "settling_time": settled_after(t, np.abs(frac - 1.0) > 0.02),
        "ss_error_pct": ss,
    }


def min_rise_time(model: PlantModel, v_target: float, dt: float = 0.02) -> float:
    """The fastest 10–90 % rise [s] to ``v_target`` [m/s] the model allows: full throttle
    from rest (NaN if full throttle never reaches 90 % of the target)."""
    duration = 120.0
    v = open_loop(model, 1.0, duration, dt)
    t = np.arange(len(v)) * dt
    return rise_time_of(t, v / v_target)


def simc_start(model: PlantModel, rise_time: float) -> tuple[float, float]:
    """SIMC PI gains (kp [1/(m/s)], ki [1/m]) for ``model`` and the closed-loop time
    constant ``rise_time / 2.2``."""
    tau_c = max(rise_time / 2.2, 1e-3)
    if isinstance(model, IPDT):
        kp = 1.0 / (max(model.k, 1e-9) * (tau_c + model.theta))
        return kp, kp / (4.0 * (tau_c + model.theta))
    if isinstance(model, SOPDT):
        tau, theta, gain = model.tau1 + model.tau2 / 2, model.theta + model.tau2 / 2, model.K
    else:
        assert isinstance(model, FOPDT)
        tau, theta, gain = model.tau, model.theta, model.K
    kp = tau / (gain * (tau_c + theta))
    return kp, kp / min(tau, 4.0 * (tau_c + theta))


def design_pid(
    model: PlantModel,
    v_target: float,
    rise_time: float = 4.0,
    overshoot_max: float = 10.0,
    ss_max: float = 2.0,
) -> dict[str, Any]:
    """PI gains (kd = 0: a PI is enough for these plants) meeting the specs on ``model``.

    Returns ``kp``, ``ki``, ``kd``, the SIMC ``start``, the model's closed-loop
    ``model_step`` figures, ``min_rise_time`` [s] (full throttle) and ``reachable``
    (whether the rise-time target is at least that).
    """
    kp0, ki0 = simc_start(model, rise_time)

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
    fastest = min_rise_time(model, v_target)
    return {
        "kp": kp,
        "ki": ki,
        "kd": 0.0,
        "start": {"kp": kp0, "ki": ki0},
        "model_step": step_figures(t, v, v_target),
        "target": {"rise_time": rise_time, "overshoot_max": overshoot_max, "ss_max": ss_max},
        "min_rise_time": fastest,
        "reachable": bool(math.isfinite(fastest) and rise_time >= fastest),
    }


def check_on_simulator(
    vehicle: VehicleParams,
    gains: dict[str, float],
    v_target_kmh: float = 20.0,
    duration: float = 40.0,
) -> dict[str, Any]:
    """Step 0 → target on the full simulator (long straight, Stanley); step-response
    metrics and the throttle activity."""
    from pathbench.model.courses import build_course
    from pathbench.sim.loop import simulate
    from pathbench.sim.runspec import RunSpec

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
        "throttle_activity": m["throttle_activity"],
        "status": res.status,
    }
