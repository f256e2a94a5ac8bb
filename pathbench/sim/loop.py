"""Closed-loop simulation of one run.

The loop, per simulation step ``dt`` (default 0.01 s)::

    sensors   — (estimator ekf) sensors due at this step measure the true state,
                the EKF predicts to this instant and fuses them
    every control period (default 1/50 s):
        sense   — the Observation: the true state (estimator truth, plus white
                  ``noise`` if given) or the EKF's estimate
        project — the CG on the path (for the record and for termination)
        control — tracker.steer(obs, path) → δ_cmd (saturated at ±max_steer),
                  speed.command(v_ref, obs) → throttle
        record  — one trace sample
    actuate   — steering actuator and powertrain advance one step
    disturb   — road forces (bank, wind, bumps) for the coming step
    integrate — one RK4 step of the vehicle model

A run ends with status

* ``ok`` — the CG's projection reached the end of the course (or ``duration_s`` passed);
* ``diverged`` — |cte| exceeded ``divergence_cte`` or the state became non-finite;
* ``timeout`` — simulated time reached ``max_time_s``.

The hot loop uses scalar ``math`` on Python floats and appends to lists; the
trace arrays are built once at the end.
"""

from __future__ import annotations

import math
import random
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any, Literal

import numpy as np

from pathbench.control.estimation import SensorSpec, SensorSuite, estimator_rule
from pathbench.control.observation import Observation
from pathbench.control.speed.base import SpeedController
from pathbench.control.trackers.base import Tracker
from pathbench.core.config import ParamError
from pathbench.model.courses import Course
from pathbench.model.disturbances import RoadDisturbance, RoadSpec
from pathbench.model.noise import NoiseSpec
from pathbench.model.path import Path, wrap_angle
from pathbench.model.vehicle.actuators import Powertrain, SteeringActuator, resistance_force
from pathbench.model.vehicle.models import BicycleModel
from pathbench.model.vehicle.params import VehicleParams
from pathbench.sim import loop_kernel
from pathbench.sim import metrics as _metrics
from pathbench.sim.runspec import RunSpec
from pathbench.sim.settings import SimSettings
from pathbench.sim.trace import COLUMNS, END_OF_COURSE, Trace

Status = Literal["ok", "diverged", "timeout"]


@dataclass
class SimResult:
    """Outcome of one run.

    Attributes
    ----------
    trace : Trace
        Samples at the control rate.
    status : str
        ``ok``, ``diverged`` or ``timeout``.
    reason : str
        Why the run ended, in words.
    metrics : dict
        Every declared metric (see :mod:`pathbench.sim.metrics`) plus tracker stats.
    steps : int
        Simulation steps integrated.
    wall_s : float
        Wall time of the loop [s].
    """

    trace: Trace
    status: Status
    reason: str
    metrics: dict[str, float]
    steps: int
    wall_s: float

    def to_pandas(self) -> Any:
        """The trace as a DataFrame."""
        return self.trace.to_pandas()


def compile_kernels(*, laws: bool = False) -> None:
    """Compile (or load from the cache) the numba kernels a run may use — the vehicle model,
    the path, the actuators, the MPC's step, and with ``laws`` each built-in law tracker's
    law and compiled loop — in this process: worker processes forked after it inherit them
    (:mod:`pathbench.core.jit`). A pool worker loads the first set before its first job (a
    law's loop, about 0.1 s from the cache, on its first run, before the run's clock
    starts); a study loads everything before it forks its one pool."""
    from pathbench.control.speed.pid import PIDSpeed
    from pathbench.control.trackers import TRACKERS, mpc_kernel
    from pathbench.control.trackers.base import LawTracker
    from pathbench.model import path_kernels
    from pathbench.model.vehicle.models import compiled

    compiled()
    path_kernels.compiled()
    mpc_kernel.compiled()
    _actuators()
    if laws and path_kernels.is_compiled():
        for name in TRACKERS.names():
            cls = TRACKERS.get(name)
            if issubclass(cls, LawTracker) and cls.__module__.startswith("pathbench."):
                loop_kernel.compiled(cls, PIDSpeed)


def simulate(spec: RunSpec) -> SimResult:
    """Run one closed loop described by a :class:`~pathbench.sim.runspec.RunSpec` — the way
    every run is made (campaign jobs, ``pathbench simulate``, the demo, identification).

    The controllers are built on the nominal vehicle; the random streams (sensor
    noise, gusts, bumps) are seeded by :attr:`RunSpec.rng_seed`.

    Returns
    -------
    SimResult
        ``status`` (ok | diverged | timeout), ``metrics`` (SI units, see
        :mod:`pathbench.sim.metrics`) and the trace (``to_pandas()``: one row per control
        step).

    Examples
    --------
    Stanley recovers from a 0.5 m offset on the straight at 20 km/h, within 10 % of the
    offset after about 5 m:

    >>> from pathbench.sim.loop import simulate
    >>> from pathbench.sim.runspec import RunSpec
    >>> res = simulate(RunSpec.create(course="straight", speed_kmh=20, tracker="stanley",
    ...                               sim={"initial_offset": 0.5}))
    >>> res.status, res.metrics["completion"]
    ('ok', 1.0)
    >>> round(res.metrics["recovery_distance"], 1)  # [m]
    4.8
    >>> bool(abs(res.to_pandas()["cte"].iloc[-1]) < 1e-3)  # [m], at the end of the straight
    True
    """
    tracker, speed = spec.controllers()
    drawn = spec.draws_random_numbers  # the one rule, as the campaign's seeds use it
    return closed_loop(
        spec.course,
        spec.vehicle,
        tracker,
        speed,
        spec.reference(),
        spec.sim,
        plant=spec.plant,
        noise=spec.noise,
        seed=spec.rng_seed if drawn else 0,  # the digest only when it is used
        sensors=spec.sensors,
        road=spec.road,
    )


# closed_loop is long on purpose: the hot loop is one flat loop of scalar math on local
# names; splitting it into functions would add Python calls to every step.
def closed_loop(
    path: Path | Course,
    vehicle: VehicleParams,
    tracker: Tracker,
    speed: SpeedController,
    v_ref: float | Callable[[float], float],
    settings: SimSettings | None = None,
    *,
    plant: VehicleParams | None = None,
    noise: NoiseSpec | None = None,
    seed: int = 0,
    sensors: SensorSpec | None = None,
    road: RoadSpec | None = None,
    loop: Literal["auto", "python"] = "auto",
) -> SimResult:
    """Run one closed loop of already-built controllers (for test doubles and tools that
    are not registered components; :func:`simulate` is the way to run a spec).

    Parameters
    ----------
    path
        The course (or its path).
    vehicle
        Nominal vehicle (trackers were designed on it).
    tracker, speed
        Lateral and longitudinal controllers (already constructed).
    v_ref
        Reference speed [m/s], constant or a function of time [s]; a function with the
        attribute ``by_distance`` set is one of the arc length reached along the path [m]
        (a profile may also carry its ``duration`` [s], which sets the default time limit).
    settings
        :class:`SimSettings`; defaults if ``None``.
    plant
        Parameters the simulated car actually has (default: ``vehicle``).
    noise
        White observation noise on the true state (default: none).
    seed
        Seed of the noise, sensor and road generators (independent streams).
    sensors
        If given, the controllers see the EKF estimate from these sensors
        (``estimator: ekf``); ``None`` = the true state.
    road
        Road disturbances (default: none).
    loop
        ``auto`` runs the compiled loop (:mod:`pathbench.sim.loop_kernel`) where it covers
        the run, else this Python loop; ``python`` always this loop (the reference: the two
        give the same trace bit for bit).

    Returns
    -------
    SimResult
    """
    if isinstance(path, Course):
        path = path.path
    cfg = settings or SimSettings()
    car = plant or vehicle
    vref_fn: Callable[[float], float] = (
        v_ref if callable(v_ref) else (lambda _t, _v=float(v_ref): _v)
    )
    by_s = bool(getattr(vref_fn, "by_distance", False))  # v_ref(s) instead of v_ref(t)
    dt = cfg.dt
    n_ctrl = cfg.steps_per_control
    dt_ctrl = n_ctrl * dt
    if cfg.commonroad:  # CommonRoad's model behind pathbench's actuators
        from pathbench.model.vehicle.commonroad import CommonRoadPlant

        model: Any = CommonRoadPlant(cfg.model, cfg.commonroad_vehicle, max_steer=car.max_steer)
    else:
        model = BicycleModel(car, cfg.model)
    step = model.step
    lat_accel = model.lateral_accel
    steer_act = SteeringActuator(car, dt, ideal=cfg.ideal_steer)
    pt = Powertrain(car, dt)
    max_steer = vehicle.max_steer

    # initial state
    x0, y0 = path.position(0.0, cfg.initial_offset)
    yaw = path.heading(0.0) + cfg.initial_heading
    x, y = x0, y0
    v0 = vref_fn(0.0) if cfg.start == "rolling" else 0.0
    vx, vy, r = float(v0), 0.0, 0.0
    if cfg.commonroad:
        model.reset(x, y, yaw, vx)
    f0 = resistance_force(car, vx) if vx > 0 else 0.0
    pt.reset(f0)
    steer_act.reset(0.0)
    tracker.reset()
    speed.reset(pt.throttle_for(f0, vx) if vx > 0 else 0.0)
    duration = cfg.duration_s if cfg.duration_s is not None else math.inf
    if cfg.max_time_s is not None:
        t_max = cfg.max_time_s
    elif cfg.duration_s is not None:
        t_max = cfg.duration_s + 1.0
    else:
        v_nom = max(vref_fn(0.0), 1.0)
        t_nom = getattr(vref_fn, "duration", path.length / v_nom)
        t_max = 2.0 * t_nom + 20.0
    max_steps = int(math.ceil(t_max / dt))
    length = path.length
    div = cfg.divergence_cte
    project = path.project
    perf = time.perf_counter
    isfinite = math.isfinite
    obs = Observation()
    noisy = noise is not None and noise.active
    if noisy:
        assert noise is not None
        gauss = random.Random(seed).gauss
        n_pos, n_yaw, n_v, n_r = (
            noise.position_std,
            noise.heading_std,
            noise.speed_std,
            noise.yaw_rate_std,
        )
    suite = None
    if sensors is not None:
        broken = estimator_rule(["ekf"], True, noisy)
        if broken is not None:
            raise ParamError(broken[0], broken[1])
        suite = SensorSuite(sensors, vehicle, dt, seed ^ 0x5E45, (x, y, yaw, vx, r))
        suite_step = suite.step
        n_imu = suite.n_imu
        need_ay = suite.use_ay  # the accelerometer's reading is only needed when fused
    dist_gen = None
    if road is not None and road.active:
        dist_gen = RoadDisturbance(road, car.mass, seed ^ 0x20AD, car.c_rr)
        set_external = model.set_external
        set_external(*dist_gen.forces(0.0, 0.0))
    status: Status = "timeout"
    reason = f"simulated time limit {t_max:.1f} s reached"
    plain = suite is None and not noisy and dist_gen is None and not cfg.commonroad
    if loop == "auto" and loop_kernel.supported(tracker, speed, v_ref, plain=plain):
        _, _, vh, by_dist, v_const = loop_kernel.speed_table(v_ref)
        cfg_v = np.array(
            [dt, n_ctrl, dt_ctrl, max_steer, length, div, duration, max_steps, v_const, by_dist, vh]
        )
        st = np.zeros(loop_kernel.N_STATE + tracker.ts.shape[0])  # type: ignore[attr-defined]
        st[1:7] = (x, y, yaw, vx, vy, r)
        st[10] = pt.force
        wall0 = perf()
        data, code = loop_kernel.run_loop(
            model, steer_act, pt, tracker, speed, path, cfg_v, v_ref, st
        )
        wall = perf() - wall0
        k = int(st[0])
        status, reason = _outcome(code, st, t_max, div, duration) or (status, reason)
        return _result(data, status, reason, path, tracker, speed, k, wall)
    tracker_steer = tracker.steer
    speed_cmd = speed.command
    act = _actuators()
    steer_cmd_fn = partial(act["steer_command"], steer_act.state)
    steer_adv = partial(act["steer_advance"], steer_act.state)
    pt_adv = partial(act["pt_advance"], pt.state)
    steer_state = steer_act.state

    rows: list[tuple[float, ...]] = []  # one tuple per sample, in COLUMNS order
    record = rows.append

    s_hint = 0.0
    dist = 0.0
    u = 0.0
    fx = pt.force
    wall0 = perf()
    k = 0
    while k <= max_steps:
        if suite is not None:
            ay = 0.0
            if need_ay and k % n_imu == 0:
                ay = lat_accel(vx, vy, r, steer_state[7], 0.0, fx)
            suite_step(k, x, y, vx, r, ay)
        if k % n_ctrl == 0:
            t = k * dt
            if not (isfinite(x) and isfinite(y) and isfinite(yaw) and isfinite(vy)):
                status, reason = "diverged", f"non-finite state at t = {t:.2f} s"
                break
            ref = project(x, y, s_hint)
            s_hint = ref.s
            cte = ref.cte
            if abs(cte) > div:
                status = "diverged"
                reason = f"cross-track error {abs(cte):.2f} m > {div:g} m at s = {ref.s:.1f} m"
                break
            if ref.s >= length:
                status, reason = "ok", END_OF_COURSE
                break
            if t >= duration:
                status, reason = "ok", f"duration {duration:g} s reached"
                break
            vr = vref_fn(ref.s) if by_s else vref_fn(t)
            obs.t = t
            if suite is not None:
                obs.x, obs.y, obs.yaw, obs.vx, obs.vy, obs.yaw_rate = suite.estimate()
            else:
                obs.x = x
                obs.y = y
                obs.yaw = yaw
                obs.vx = vx
                obs.vy = vy
                obs.yaw_rate = r
            obs.steer = steer_state[7]  # the measured angle, before this period's command
            obs.v_ref = vr
            if noisy:
                obs.x += gauss(0.0, n_pos)
                obs.y += gauss(0.0, n_pos)
                obs.yaw += gauss(0.0, n_yaw)
                obs.vx += gauss(0.0, n_v)
                obs.yaw_rate += gauss(0.0, n_r)
            c0 = perf()
            d_cmd = tracker_steer(obs, path)
            c1 = perf()
            if d_cmd > max_steer:
                d_cmd = max_steer
            elif d_cmd < -max_steer:
                d_cmd = -max_steer
            elif d_cmd != d_cmd:
                status = "diverged"
                reason = f"tracker returned a non-finite steering command at t = {t:.2f} s"
                break
            u = speed_cmd(vr, obs, dt_ctrl)
            steer_cmd_fn(d_cmd)
            # the row records the angle applied over this step (after the command has
            # reached the actuator: at once with ideal steering, after the delay otherwise)
            delta, ddelta = steer_adv()
            record(
                (
                    t,
                    ref.s,
                    dist,
                    x,
                    y,
                    yaw,
                    math.hypot(vx, vy),
                    vx,
                    vy,
                    r,
                    vr,
                    cte,
                    wrap_angle(yaw - ref.heading),
                    ref.curvature,
                    d_cmd,
                    delta,
                    u,
                    lat_accel(vx, vy, r, delta, 0.0, fx),
                    (c1 - c0) * 1e3,
                    math.hypot(obs.x - x, obs.y - y),
                    wrap_angle(obs.yaw - yaw),
                )
            )
        else:
            delta, ddelta = steer_adv()
        fx = pt_adv(u, vx)
        xn, yn, yaw, vx, vy, r = step(x, y, yaw, vx, vy, r, delta, ddelta, fx, dt)
        ds = math.hypot(xn - x, yn - y)
        dist += ds
        x, y = xn, yn
        if dist_gen is not None:
            set_external(*dist_gen.forces(dt, ds))
        k += 1
    wall = perf() - wall0
    data = np.array(rows, dtype=float).reshape(-1, len(COLUMNS))
    return _result(data, status, reason, path, tracker, speed, k, wall)


def _result(
    data: np.ndarray,
    status: Status,
    reason: str,
    path: Path,
    tracker: Tracker,
    speed: SpeedController,
    steps: int,
    wall: float,
) -> SimResult:
    """The :class:`SimResult` of a finished loop: its trace, metrics and tracker stats."""
    trace = Trace(
        dict(zip(COLUMNS, data.T, strict=True)), meta={"status": status, "reason": reason}
    )
    if len(trace):
        m = _metrics.compute(trace, path)
    else:
        m = {name: math.nan for name in _metrics.METRICS.names()}
    extra = speed.trace_columns()
    if extra and all(len(v) == len(trace) for v in extra.values()):
        trace.columns.update({k: np.asarray(v, dtype=float) for k, v in extra.items()})
    m.update(tracker.stats())
    m.update(speed.stats())
    return SimResult(trace, status, reason, m, steps, wall)


def _outcome(
    code: int, st: np.ndarray, t_max: float, div: float, duration: float
) -> tuple[Status, str] | None:
    """The status and reason of a compiled run's return code (None: the time limit)."""
    if code == loop_kernel.END:
        return "ok", END_OF_COURSE
    if code == loop_kernel.DURATION:
        return "ok", f"duration {duration:g} s reached"
    if code == loop_kernel.DIVERGED:
        cte, s = float(st[13]), float(st[14])
        return "diverged", f"cross-track error {abs(cte):.2f} m > {div:g} m at s = {s:.1f} m"
    if code == loop_kernel.NONFINITE:
        return "diverged", f"non-finite state at t = {float(st[13]):.2f} s"
    if code == loop_kernel.BAD_STEER:
        t = float(st[13])
        return "diverged", f"tracker returned a non-finite steering command at t = {t:.2f} s"
    return None


def _actuators() -> dict[str, Callable[..., Any]]:
    """The actuators' step functions, compiled once this process has compiled the path's
    kernels (the Python functions otherwise: the same results)."""
    from pathbench.model import path_kernels
    from pathbench.model.vehicle import actuators

    if not path_kernels.is_compiled():
        return {k: getattr(actuators, k) for k in actuators.SIGNATURES}
    if not _ACTUATORS:
        from pathbench.core.jit import kernels

        names = list(actuators.SIGNATURES)
        fns = kernels(*((getattr(actuators, k), actuators.SIGNATURES[k]) for k in names))
        _ACTUATORS.update(zip(names, fns, strict=True))
    return _ACTUATORS


_ACTUATORS: dict[str, Callable[..., Any]] = {}
