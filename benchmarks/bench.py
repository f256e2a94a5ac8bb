"""pathbench speed benchmark (``make bench``).

Reports, on one core:

* the cost of one bare RK4 step of the dynamic bicycle (Fiala tyres);
* closed-loop simulation steps per second of one job — dynamic bicycle +
  steering/powertrain actuators + path projection + tracker + PID speed control,
  recording the trace — for each tracker, on a 1 km sinusoid at 35 km/h;
* the paper campaign (``campaigns/paper.yaml``) end to end — load, expand, run,
  write every trace and record, rebuild metrics.parquet — with the process pool
  at ``-j 1`` and ``-j 2`` and with the Dask executor on a local cluster of 2
  workers (cluster start-up reported separately);
* the same with the EKF on simulated sensors, and with road disturbances;
* ``pathbench score`` throughput on a recorded 1 km drive;
* the compiled closed loop against the Python loop on the same job, alternating pairs;
* the MPC's solve time in closed loop (sinusoid, 35 km/h, N = 20): kinematic and dynamic
  prediction model, the compiled dense-QP SQP (one iteration per step, and converged),
  CasADi's qrqp SQP (the solver before it, compiled and interpreted; alternating, with the
  ratios), and IPOPT; the time to compile each solver into an empty cache;
* the EKF's cost per simulation step, fused (compiled) and as the NumPy reference;
* the robustness campaign (``campaigns/robustness.yaml``) at ``-j 2``;
* peak resident memory of this (parent) process.

A "step" is one integration step (dt = 0.01 s); control and recording run at
50 Hz, i.e. every second step. Figures are medians of several repeats.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import pathbench as pb
from pathbench.control.speed import SPEED_CONTROLLERS
from pathbench.control.trackers import TRACKERS
from pathbench.model.courses import build_course
from pathbench.model.vehicle.models import BicycleModel


def bare_rk4(veh: pb.VehicleParams, n: int = 200_000, *, python: bool = False) -> float:
    """Microseconds per bare RK4 step: compiled, or (``python``) what ``PATHBENCH_JIT=0``
    runs, the Python source."""
    import functools

    from pathbench.model.vehicle import models

    model = BicycleModel(veh)
    step = model.step
    if python:
        step = functools.partial(models._step, models._constants(veh, "dynamic", False))
    step(0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.02, 0.0, 300.0, 0.01)  # compiled before timing
    st = (0.0, 0.0, 0.0, 10.0, 0.0, 0.0)
    t0 = time.perf_counter()
    for _ in range(n):
        st = step(*st, 0.02, 0.0, 300.0, 0.01)
    return (time.perf_counter() - t0) / n * 1e6


JIT_LOAD = """
import json, time
t0 = time.perf_counter()
import pathbench.sim.loop
t1 = time.perf_counter()
rss0 = int(open("/proc/self/statm").read().split()[1]) * 4096 / 1e6
from pathbench.model.vehicle.models import compiled
compiled()
t2 = time.perf_counter()
rss1 = int(open("/proc/self/statm").read().split()[1]) * 4096 / 1e6
print(json.dumps({"s": t2 - t1, "mb": rss1 - rss0}))
"""


def jit_costs() -> dict[str, float]:
    """What a process that simulates pays for the compiled vehicle model, in a fresh
    process: seconds to import numba and compile into an empty cache, then to load from
    the cache, and the resident memory it adds [MB]."""
    import os
    import subprocess

    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "PATHBENCH_CACHE": tmp}
        env.pop("NUMBA_CACHE_DIR", None)
        for key in ("compile_s", "load_s"):
            run = subprocess.run([sys.executable, "-c", JIT_LOAD], env=env, check=True,
                                 capture_output=True, text=True)  # fmt: skip
            fig = json.loads(run.stdout)
            out[key] = fig["s"]
            out["memory_mb"] = fig["mb"]
    return out


def closed_loop(
    veh: pb.VehicleParams, tracker: str, repeats: int, *, loop: str = "auto", **kw: object
) -> tuple[float, int, str]:
    """Median closed-loop steps/s of one job (``loop``: ``auto`` runs the compiled loop where
    it covers the run, ``python`` the Python loop; ``kw``: sensors, road for closed_loop)."""
    course = build_course("sinusoid", {"periods": 20.0})  # 1 km
    rates = []
    res = None
    for _ in range(repeats):
        trk = TRACKERS.get(tracker)({}, veh)
        spd = SPEED_CONTROLLERS.get("pid")({}, veh)
        res = pb.closed_loop(course, veh, trk, spd, 35 / 3.6, loop=loop, **kw)
        rates.append(res.steps / res.wall_s)
    assert res is not None
    return statistics.median(rates), res.steps, res.status


def loop_pairs(veh: pb.VehicleParams, tracker: str, repeats: int) -> dict[str, float]:
    """The compiled loop against the Python loop (the reference, which the compiled one
    replaces for built-in trackers) on the same job, alternating: each one's median
    steps/s and the median of the pairs' ratios."""
    fast, slow, ratios = [], [], []
    for _ in range(repeats):
        a = closed_loop(veh, tracker, 1)[0]
        b = closed_loop(veh, tracker, 1, loop="python")[0]
        fast.append(a)
        slow.append(b)
        ratios.append(a / b)
    return {"compiled": statistics.median(fast), "python": statistics.median(slow),
            "ratio": statistics.median(ratios)}  # fmt: skip


def score_rate(veh: pb.VehicleParams) -> float:
    """Samples per second of ``pathbench score`` on a 1 km drive (read, project, metrics)."""
    from pathbench.results.files import write_trace
    from pathbench.studies.score import score_drive

    course = build_course("sinusoid", {"periods": 20.0})
    trk = TRACKERS.get("stanley")({}, veh)
    spd = SPEED_CONTROLLERS.get("pid")({}, veh)
    res = pb.closed_loop(course, veh, trk, spd, 35 / 3.6)
    with tempfile.TemporaryDirectory() as tmp:
        f = f"{tmp}/drive.parquet"
        write_trace(f, res.trace)
        t0 = time.perf_counter()
        score_drive(f, course)
        return len(res.trace) / (time.perf_counter() - t0)


def mpc_solve_times(repeats: int = 3) -> dict[str, float]:
    """Median and p99 MPC solve time [ms] in closed loop, sinusoid at 35 km/h, N = 20, per
    prediction model and solver — ``sqp`` (the default: the compiled dense QP, one
    Gauss–Newton iteration per step), ``sqp_converged`` (iterated to convergence),
    ``qrqp`` (CasADi's qrqp SQP compiled to C, the solver before issue 30),
    ``qrqp_interpreted`` (the same on CasADi's virtual machine: no C compiler) and
    ``ipopt`` — the runs of one repeat alternating: the median over ``repeats`` closed
    loops of each run's median and p99, the range of the run medians, and the median over
    the repeats of sqp's (and sqp_converged's) median against qrqp's in the same repeat."""
    import os

    import numpy as np

    from pathbench.control.trackers import mpc_problem

    veh = pb.load_vehicle("e2o")
    course = build_course("sinusoid")
    out: dict[str, float] = {}
    cases = [("kinematic", "sqp"), ("kinematic", "sqp_converged"), ("kinematic", "qrqp"),
             ("kinematic", "qrqp_interpreted"), ("kinematic", "ipopt"), ("dynamic", "sqp"),
             ("dynamic", "qrqp")]  # fmt: skip
    trackers = {}
    for model, how in cases:
        params = {"model": model, "solver": how.removesuffix("_interpreted")}
        if how == "qrqp_interpreted":  # build this shape again with compilation off
            os.environ["PATHBENCH_COMPILE"] = "0"
            saved = mpc_problem._BUILT.pop((model, 20), None)
            trackers[model, how] = TRACKERS.get("mpc")(params, veh)
            del os.environ["PATHBENCH_COMPILE"]
            if saved is not None:
                mpc_problem._BUILT[(model, 20)] = saved
        else:
            trackers[model, how] = TRACKERS.get("mpc")(params, veh)
    runs: dict[tuple[str, str], list[tuple[float, float]]] = {c: [] for c in cases}
    last = {}
    for rep in range(repeats):
        for case in cases:
            trk = trackers[case]
            if case[1] == "qrqp" and not trk.compiled:
                continue
            if case[1] == "ipopt" and rep:
                continue
            spd = SPEED_CONTROLLERS.get("pid")({}, veh)
            res = pb.closed_loop(course, veh, trk, spd, 35 / 3.6)
            ms = res.trace["ctrl_ms"]
            runs[case].append((float(np.median(ms)), float(np.percentile(ms, 99))))
            last[case] = res
    for (model, how), got in runs.items():
        key = f"{model}.{how}"
        if not got:
            out[f"{key}.median_ms"] = math.nan
            continue
        meds = [g[0] for g in got]
        out[f"{key}.median_ms"] = float(np.median(meds))
        out[f"{key}.median_ms_min"], out[f"{key}.median_ms_max"] = min(meds), max(meds)
        out[f"{key}.p99_ms"] = float(np.median([g[1] for g in got]))
        out[f"{key}.runs"] = float(len(meds))
        out[f"{key}.rms_cte"] = last[model, how].metrics["rms_cte"]
        out[f"{key}.fallbacks"] = last[model, how].metrics["solver_fallbacks"]
    for model, how in (("kinematic", "sqp"), ("kinematic", "sqp_converged"), ("dynamic", "sqp")):
        new, ref = runs[model, how], runs[model, "qrqp"]
        if new and len(ref) == len(new):
            out[f"{model}.{how}.vs_qrqp"] = float(
                np.median([a[0] / b[0] for a, b in zip(new, ref, strict=True)])
            )
    return out


def compile_times() -> dict[str, float]:
    """Seconds to build and compile each MPC qrqp solver (C), the EKF step (C) and every
    numba kernel (the model, the path, the MPC step, the compiled loop of each built-in law
    tracker) into an empty cache (a fresh process each, so nothing is loaded already)."""
    import os
    import subprocess

    code = {
        "mpc kinematic": "from pathbench.control.trackers import mpc; mpc.built('kinematic', 20)",
        "mpc dynamic": "from pathbench.control.trackers import mpc; mpc.built('dynamic', 20)",
        "ekf step": "from pathbench.control.ekf_fused import filter_step; filter_step()",
        "numba kernels": "from pathbench.sim.loop import compile_kernels; compile_kernels(); "
        "from pathbench.sim import loop_kernel as k; from pathbench.control.trackers import "
        "TRACKERS; from pathbench.control.speed.pid import PIDSpeed; "
        "[k.compiled(TRACKERS.get(n), PIDSpeed) for n in ('stanley', 'pure_pursuit', 'pid', "
        "'rear_wheel_feedback', 'lqr')]",
    }
    out: dict[str, float] = {}
    for label, c in code.items():
        with tempfile.TemporaryDirectory() as tmp:
            env = {**os.environ, "PATHBENCH_CACHE": tmp}
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", c], env=env, check=True)
            cold = time.perf_counter() - t0
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", c], env=env, check=True)
            out[label] = cold
            out[label + " (cached)"] = time.perf_counter() - t0
    return out


def ekf_step_us(veh: pb.VehicleParams) -> dict[str, float]:
    """Microseconds per simulation step of sensors + EKF + estimate (IMU 100 Hz, encoder
    50 Hz, 1 Hz GNSS), fused and NumPy reference, replaying a recorded 20 km/h circle."""
    from pathbench.control.estimation import SensorSpec, SensorSuite

    course = build_course("circle")
    trk = TRACKERS.get("stanley")({}, veh, 0.01)
    spd = SPEED_CONTROLLERS.get("pid")({}, veh)
    tr = pb.closed_loop(course, veh, trk, spd, 20 / 3.6, pb.SimSettings(control_hz=100.0)).trace
    cols = [tr[c].tolist() for c in ("x", "y", "yaw", "v", "yaw_rate", "vx", "lat_accel")]
    x, y, yaw, v, r, vx, ay = cols
    out = {}
    for label, fast in (("fused", True), ("numpy", False)):
        best = math.inf
        for _ in range(3):
            s = SensorSuite(SensorSpec(gnss_hz=1.0), veh, 0.01, 1, (x[0], y[0], yaw[0], v[0],
                                                                      r[0]), fast=fast)  # fmt: skip
            t0 = time.perf_counter()
            for k in range(len(x)):
                s.step(k, x[k], y[k], vx[k], r[k], ay[k])
                if k % 2 == 0:
                    s.estimate()
            best = min(best, (time.perf_counter() - t0) / len(x) * 1e6)
        out[label] = best
    return out


def campaign_runs(repeats: int) -> dict[str, float]:
    """Wall times [s] of the paper campaign per executor (best of ``repeats``)."""
    from pathlib import Path

    from pathbench.campaign.schema import load_campaign
    from pathbench.execution.runner import dask_client, run_campaign, run_dask

    root = Path(__file__).resolve().parent.parent
    path = root / "campaigns" / "paper.yaml"
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, kwargs in (("process -j 1", {"workers": 1}), ("process -j 2", {"workers": 2})):
            best = math.inf
            for r in range(repeats):
                t0 = time.perf_counter()
                camp = load_campaign(path)
                run_campaign(camp, Path(tmp) / f"{label}-{r}".replace(" ", ""), **kwargs)
                best = min(best, time.perf_counter() - t0)
            out[label] = best
        out["jobs"] = float(len(load_campaign(path)))
        # the tracking half (the 180 jobs on the path: the campaign before recovery starts)
        t0 = time.perf_counter()
        run_campaign(load_campaign(path), Path(tmp) / "tracking", workers=2,
                     only={"scenario": ["tracking"]})  # fmt: skip
        out["tracking half -j 2"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        rob = load_campaign(root / "campaigns" / "robustness.yaml")
        run_campaign(rob, Path(tmp) / "robustness", workers=2)
        out["robustness -j 2"] = time.perf_counter() - t0
        out["robustness jobs"] = float(len(rob))
        # dask: one local cluster, started once (reported apart), reused per repeat
        t0 = time.perf_counter()
        with dask_client(None, 2) as client:
            out["dask cluster start"] = time.perf_counter() - t0
            best = math.inf
            for r in range(repeats):
                t0 = time.perf_counter()
                camp = load_campaign(path)
                dest = Path(tmp) / f"dask-{r}"
                _run_on_client(camp, dest, client, run_dask)
                best = min(best, time.perf_counter() - t0)
            out["dask -j 2"] = best
    return out


def study_run() -> dict[str, float]:
    """Wall time [s] of the compare study's tuning and evaluation (one tuning replicate, no
    conditions: the study as it was before issue 29, the speed issue's baseline), from
    scratch, -j 2. The full study's stages are timed by make study-full (study.json)."""
    import dataclasses
    from pathlib import Path

    from pathbench.studies.study import load_study
    from pathbench.studies.study_run import run_study

    root = Path(__file__).resolve().parent.parent
    st = load_study(root / "campaigns" / "compare.yaml")
    st = dataclasses.replace(st, tuning=dataclasses.replace(st.tuning, replicates=1), conditions=())
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = run_study(st, Path(tmp) / "c", workers=2)
        out = {"total": time.perf_counter() - t0}
        out.update(res.stages)
        out["evaluations"] = float(sum(len(r.evaluations) for r in res.tuned.values()))
        out["jobs"] = float(res.evaluation.total)
    return out


def _run_on_client(camp, dest, client, run_dask) -> None:
    """The run_campaign loop on an existing Dask client (so start-up is not counted)."""
    from pathbench.results.store import ResultsDir

    res = ResultsDir(dest)
    res.prepare()
    run_dask(
        camp.jobs,
        lambda job, outcome: res.write_outcome(job, outcome),
        timeout=camp.job_timeout_s,
        client=client,
    )
    res.write_metrics(camp.jobs, camp.units)


def analysis_grid() -> dict[str, float]:
    """``pathbench analyze`` of each tracker over 41 speeds × 21 gains (one core, best of
    two): the issue's target is under 5 s for one tracker."""
    from pathbench.analysis.stability import analyze

    veh = pb.load_vehicle("e2o")
    speeds = list(np.linspace(10, 50, 41))
    sweeps = {"pure_pursuit": ("k", np.linspace(0.05, 1.05, 21)),
              "stanley": ("k", np.linspace(0.5, 10.5, 21)),
              "pid": ("kp", np.linspace(0.05, 1.05, 21)),
              "lqr": ("r", np.geomspace(0.5, 50, 21)),
              "mpc": ("w_cte", np.geomspace(1, 100, 21))}  # fmt: skip
    out = {}
    for name, (gain, vals) in sweeps.items():
        best = math.inf
        for _ in range(2):
            t0 = time.perf_counter()
            analyze(name, vehicle=veh, speeds_kmh=speeds, sweep=(gain, [float(v) for v in vals]))
            best = min(best, time.perf_counter() - t0)
        out[name] = best
    return out


def commonroad_real_time() -> dict[str, float]:
    """CommonRoad's models as plants (issue 29's target: MB >= 20x real time on one core):
    simulated seconds per wall second of the plant's 10 ms step (10 RK4 sub-steps, in one
    compiled call), best of 3 x 1,000 steps, after a warm-up that compiles or loads it."""
    import numpy as np

    from pathbench.model.vehicle import commonroad as cr

    if not cr.available():
        return {}
    p, compiled_p = cr.parameters(2)
    out = {}
    for model in ("st", "std", "mb"):
        step = cr.stepper(model)
        u = np.array([0.0, 0.2])
        best = math.inf
        for _ in range(3):
            x = cr.initial_state(model, p, 0.0, 0.0, 0.0, 15.0)
            step(x, u, compiled_p, 0.01, cr.SUBSTEPS)
            t0 = time.perf_counter()
            for _ in range(1000):
                step(x, u, compiled_p, 0.01, cr.SUBSTEPS)
            best = min(best, time.perf_counter() - t0)
        out[model] = 10.0 / best
    return out


def long_drive_run() -> float:
    """``campaigns/long_drive.yaml`` from scratch at ``-j 2`` [s] (target < 2 min)."""
    from pathbench.campaign.schema import load_campaign
    from pathbench.execution.runner import run_campaign

    camp = load_campaign(Path(__file__).resolve().parent.parent / "campaigns/long_drive.yaml")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_campaign(camp, tmp, workers=2)
        return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", help="also write the figures to this JSON file")
    ap.add_argument("--no-campaign", action="store_true", help="skip the campaign timing")
    ap.add_argument("--no-study", action="store_true", help="skip the compare study timing")
    args = ap.parse_args(argv)
    veh = pb.load_vehicle("e2o")
    out: dict[str, float] = {}
    us = bare_rk4(veh)
    out["rk4_step_us"] = us
    out["rk4_step_us.python"] = py_us = bare_rk4(veh, python=True)
    print(
        f"bare RK4 step (dynamic bicycle, Fiala): {us:6.2f} us  ({1e6 / us:,.0f} steps/s); "
        f"Python source (PATHBENCH_JIT=0): {py_us:6.2f} us"
    )
    jc = jit_costs()
    out.update({f"jit.{k}": v for k, v in jc.items()})
    print(
        f"compiled model per process: compile {jc['compile_s']:.2f} s into an empty cache, "
        f"load {jc['load_s']:.2f} s from it, {jc['memory_mb']:.0f} MB"
    )
    print("closed loop, one job, one core (1 km sinusoid at 35 km/h, e2o, PID speed):")
    for name in TRACKERS.names():
        rate, steps, status = closed_loop(veh, name, args.repeats)
        out[f"closed_loop_steps_per_s.{name}"] = rate
        print(f"  {name:14s} {rate:10,.0f} steps/s   ({steps} steps per job, status {status})")
    print("compiled loop against the Python loop, same job, alternating pairs:")
    for name in ("stanley", "pure_pursuit", "lqr"):
        pair = loop_pairs(veh, name, args.repeats)
        out.update({f"loop_pairs.{name}.{k}": v for k, v in pair.items()})
        print(f"  {name:14s} compiled {pair['compiled']:10,.0f}  Python {pair['python']:10,.0f}"
              f" steps/s   ratio {pair['ratio']:.1f}")  # fmt: skip
    per_ctrl = 1e6 / out["closed_loop_steps_per_s.stanley"] * 2  # two steps per control step
    out["stanley_control_step_us"] = per_ctrl
    print(f"  a Stanley control step (two simulation steps): {per_ctrl:.2f} us, "
          f"{per_ctrl / (2 * us):.1f}x two bare model steps called from Python")  # fmt: skip
    from pathbench.control.estimation import SensorSpec
    from pathbench.model.disturbances import RoadSpec

    for label, kw in (
        ("stanley + EKF (encoder 50 Hz, IMU 100 Hz)", {"sensors": SensorSpec()}),
        ("stanley + EKF + 1 Hz GNSS", {"sensors": SensorSpec(gnss_hz=1.0)}),
        ("stanley + road (bank, gusts, bumps)",
         {"road": RoadSpec(bank=0.03, gust_std_n=200.0, bump_force_std_n=200.0)}),
    ):  # fmt: skip
        rate, steps, status = closed_loop(veh, "stanley", args.repeats, **kw)
        key = label.split("(")[0].strip().replace(" ", "")
        out[f"closed_loop_steps_per_s.{key}"] = rate
        print(f"  {label:42s} {rate:10,.0f} steps/s   (status {status})")
    out["score_samples_per_s"] = score_rate(veh)
    print(f"score a recorded drive (1 km, 50 Hz samples): {out['score_samples_per_s']:,.0f} "
          "samples/s")  # fmt: skip
    e = ekf_step_us(veh)
    print(f"EKF + sensors per simulation step (IMU 100 Hz, encoder 50 Hz, GNSS 1 Hz): fused "
          f"{e['fused']:.2f} us, NumPy reference {e['numpy']:.2f} us")  # fmt: skip
    out.update({f"ekf_step_us.{k}": v for k, v in e.items()})
    m = mpc_solve_times()
    print("MPC in closed loop (sinusoid, 35 km/h, N = 20; tracker call incl. Python work):")
    for key in ("kinematic.sqp", "kinematic.sqp_converged", "kinematic.qrqp",
                "kinematic.qrqp_interpreted",
                "kinematic.ipopt", "dynamic.sqp", "dynamic.qrqp"):  # fmt: skip
        if not math.isfinite(m.get(key + ".median_ms", math.nan)):
            print(f"  {key:26s} not compiled (no C compiler?)")
            continue
        vs = m.get(key + ".vs_qrqp")
        print(
            f"  {key:26s} median {m[key + '.median_ms']:.3f} ms "
            f"({m[key + '.median_ms_min']:.3f}–{m[key + '.median_ms_max']:.3f} over "
            f"{m[key + '.runs']:.0f} runs)   p99 {m[key + '.p99_ms']:.3f} ms"
            f"   RMS cte {m[key + '.rms_cte']:.5f} m   fall-backs {m[key + '.fallbacks']:.0f}"
            + (f"   {vs:.2f}x qrqp's median" if vs else "")
        )
    out.update({f"mpc.{k}": v for k, v in m.items()})
    ct = compile_times()
    print("build + compile into an empty cache (fresh process; then from the cache): "
          + ", ".join(f"{k} {ct[k]:.1f} s / {ct[k + ' (cached)']:.1f} s"
                      for k in ct if not k.endswith("(cached)")))  # fmt: skip
    out.update({f"compile_s.{k}": v for k, v in ct.items()})
    ag = analysis_grid()
    print("linear analysis, 41 speeds x 21 gains, one core (target < 5 s): "
          + ", ".join(f"{k} {v:.1f} s" for k, v in ag.items()))  # fmt: skip
    out.update({f"analysis_grid_s.{k}": v for k, v in ag.items()})
    crt = commonroad_real_time()
    if crt:
        print("CommonRoad plants, real-time factor on one core (target MB >= 20x): "
              + ", ".join(f"{k} {v:.0f}x" for k, v in crt.items()))  # fmt: skip
        out.update({f"commonroad_real_time.{k}": v for k, v in crt.items()})
    out["long_drive_s"] = long_drive_run()
    print(f"long-drive campaign (campaigns/long_drive.yaml, 54 jobs, -j 2, target < 2 min): "
          f"{out['long_drive_s']:.1f} s")  # fmt: skip
    if not args.no_campaign:
        c = campaign_runs(max(1, args.repeats // 2))
        j1, j2, dk = c["process -j 1"], c["process -j 2"], c["dask -j 2"]
        print(f"paper campaign ({c['jobs']:.0f} jobs), end to end, best of repeats:")
        print(f"  process pool -j 1   {j1:6.2f} s")
        print(f"  process pool -j 2   {j2:6.2f} s   speedup {j1 / j2:.2f}")
        print(
            f"  dask local -j 2     {dk:6.2f} s   ({100 * (dk / j2 - 1):+.0f} % vs process -j 2;"
            f" cluster start-up {c['dask cluster start']:.2f} s not included)"
        )
        print(f"  tracking half (180 jobs on the path) -j 2   {c['tracking half -j 2']:6.2f} s")
        print(f"robustness campaign ({c['robustness jobs']:.0f} jobs) -j 2   "
              f"{c['robustness -j 2']:6.2f} s")  # fmt: skip
        out.update({f"campaign.{k}": v for k, v in c.items()})
    if not args.no_study:
        s = study_run()
        tune = sum(v for k, v in s.items() if k.startswith("tune "))
        print(f"compare study (campaigns/compare.yaml, from scratch, -j 2): {s['total']:6.1f} s")
        print(f"  tuning {tune:6.1f} s ({s['evaluations']:.0f} evaluations: "
              + ", ".join(f"{k[5:]} {v:.1f} s" for k, v in s.items() if k.startswith("tune "))
              + f"); evaluation {s['evaluate']:6.1f} s ({s['jobs']:.0f} runs)")  # fmt: skip
        out.update({f"study.{k}": v for k, v in s.items()})
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    out["peak_rss_mb"] = rss
    print(f"peak resident memory: {rss:.0f} MB")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
