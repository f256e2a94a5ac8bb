"""pathbench speed benchmark (``make bench``).

Reports, on one core:

* the cost of one bare RK4 step of the dynamic bicycle (Fiala tyres);
* closed-loop simulation steps per second of one job — dynamic bicycle +
  steering/powertrain actuators + path projection + tracker + PID speed control,
  recording the trace — for each tracker, on a 1 km sinusoid at 35 km/h;
* peak resident memory of the process.

A "step" is one integration step (dt = 0.01 s); control and recording run at
50 Hz, i.e. every second step. Figures are medians of several repeats.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import sys
import time

import pathbench as pb
from pathbench.courses import build_course
from pathbench.speed import SPEED_CONTROLLERS
from pathbench.trackers import TRACKERS
from pathbench.vehicle.models import BicycleModel


def bare_rk4(veh: pb.VehicleParams, n: int = 200_000) -> float:
    """Microseconds per bare RK4 step."""
    step = BicycleModel(veh).step
    st = (0.0, 0.0, 0.0, 10.0, 0.0, 0.0)
    t0 = time.perf_counter()
    for _ in range(n):
        st = step(*st, 0.02, 0.0, 300.0, 0.01)
    return (time.perf_counter() - t0) / n * 1e6


def closed_loop(veh: pb.VehicleParams, tracker: str, repeats: int) -> tuple[float, int, str]:
    """Median closed-loop steps/s of one job."""
    course = build_course("sinusoid", {"periods": 20.0})  # 1 km
    rates = []
    res = None
    for _ in range(repeats):
        trk = TRACKERS.get(tracker)({}, veh)
        spd = SPEED_CONTROLLERS.get("pid")({}, veh)
        res = pb.simulate(course, veh, trk, spd, 35 / 3.6)
        rates.append(res.steps / res.wall_s)
    assert res is not None
    return statistics.median(rates), res.steps, res.status


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", help="also write the figures to this JSON file")
    args = ap.parse_args(argv)
    veh = pb.load_vehicle("e2o")
    out: dict[str, float] = {}
    us = bare_rk4(veh)
    out["rk4_step_us"] = us
    print(f"bare RK4 step (dynamic bicycle, Fiala): {us:6.2f} us  ({1e6 / us:,.0f} steps/s)")
    print("closed loop, one job, one core (1 km sinusoid at 35 km/h, e2o, PID speed):")
    for name in TRACKERS.names():
        rate, steps, status = closed_loop(veh, name, args.repeats)
        out[f"closed_loop_steps_per_s.{name}"] = rate
        print(f"  {name:14s} {rate:10,.0f} steps/s   ({steps} steps per job, status {status})")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    out["peak_rss_mb"] = rss
    print(f"peak resident memory: {rss:.0f} MB")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
