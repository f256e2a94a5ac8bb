"""pathbench's trackers in someone else's loop: CommonRoad's multi-body model driven by a
loop of its own, a :class:`pathbench.Controller` asked for the commands.

The plant is CommonRoad's multi-body model of vehicle 2 (BMW 320i; 29 states: roll and
pitch of the sprung mass, suspension, four wheels with Pacejka tyres), integrated here with
the package's own Python functions (``vehiclemodels``) and classic RK4 in 1 ms sub-steps —
nothing of pathbench's simulator. The loop is the user's:

* every control period (``ctrl.dt``, 20 ms) it reads the state the way a car's
  localisation would give it (CG position, yaw, body-frame velocities, yaw rate, the
  measured road-wheel angle) and calls ``ctrl.step(observation) -> (steer, throttle)``;
* its own actuators turn the commands into the model's inputs: a constant steering velocity
  over the period that reaches the commanded angle at its end (the model's own rate limits
  apply), and a
  longitudinal acceleration of ``throttle`` times the car's full drive or brake force over
  its mass (:class:`pathbench.VehicleParams`: ``max_drive_force``, ``max_brake_force``);
* it records the drive as a CSV of ``t, x, y, yaw, v, steer`` that ``pathbench score``
  reads back::

      python drive_mb.py --tracker stanley --course lane_change --speed-kmh 30 --out drive.csv
      pathbench score drive.csv --course lane_change --speed-kmh 30

Units and frames are those of ``pathbench.sim.controller`` (SI, the course's frame, yaw
counter-clockwise from +x, left positive), which are CommonRoad's too.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np
from vehiclemodels.init_mb import init_mb
from vehiclemodels.parameters_vehicle2 import parameters_vehicle2
from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb

import pathbench as pb

#: RK4 sub-step [s] (the model's wheel and suspension modes are stiff)
SUB_DT = 0.001
#: positions in CommonRoad's MB state: x, y, steering angle, vx, yaw, yaw rate, vy
X, Y, DELTA, VX, YAW, YAW_RATE, VY = 0, 1, 2, 3, 4, 5, 10


def rk4(f, x: np.ndarray, u: list[float], p, h: float) -> np.ndarray:
    k1 = np.asarray(f(x, u, p))
    k2 = np.asarray(f(x + 0.5 * h * k1, u, p))
    k3 = np.asarray(f(x + 0.5 * h * k2, u, p))
    k4 = np.asarray(f(x + h * k3, u, p))
    return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def drive(
    tracker: str = "stanley",
    course: str = "lane_change",
    speed_kmh: float = 30.0,
    max_time_s: float = 120.0,
) -> list[dict[str, float]]:
    """One drive of ``course`` at ``speed_kmh`` with pathbench's ``tracker``; the samples
    at the control rate (``t, x, y, yaw, v, steer``: SI units)."""
    p = parameters_vehicle2()
    ctrl = pb.Controller(tracker=tracker, vehicle="bmw320i", course=course, speed_kmh=speed_kmh)
    car = ctrl.vehicle
    (x0, y0), yaw0 = ctrl.path.position(0.0), ctrl.path.heading(0.0)
    v0 = ctrl.reference_speed(0.0)  # a rolling start at the reference speed
    state = np.array(init_mb([x0, y0, 0.0, v0, yaw0, 0.0, 0.0], p), dtype=float)
    ctrl.reset(speed=v0)
    n_sub = round(ctrl.dt / SUB_DT)
    rows, t = [], 0.0
    while t < max_time_s:
        obs = {
            "t": t,
            "x": state[X],
            "y": state[Y],
            "yaw": state[YAW],
            "vx": state[VX],
            "vy": state[VY],
            "yaw_rate": state[YAW_RATE],
            "steer": state[DELTA],
        }
        steer, throttle = ctrl.step(obs)
        if ctrl.done:
            break
        rows.append(
            {
                "t": t,
                "x": obs["x"],
                "y": obs["y"],
                "yaw": obs["yaw"],
                "v": math.hypot(obs["vx"], obs["vy"]),
                "steer": obs["steer"],
            }
        )
        force = car.max_drive_force if throttle >= 0 else car.max_brake_force
        accel = throttle * force / car.mass
        steer_rate = (steer - state[DELTA]) / ctrl.dt  # the commanded angle in one period
        for _ in range(n_sub):
            state = rk4(vehicle_dynamics_mb, state, [steer_rate, accel], p, SUB_DT)
        t = round(t + ctrl.dt, 9)
    return rows


def write_csv(rows: list[dict[str, float]], out: str | Path) -> None:
    with open(out, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracker", default="stanley")
    ap.add_argument("--course", default="lane_change")
    ap.add_argument("--speed-kmh", type=float, default=30.0)
    ap.add_argument("--out", default="drive.csv")
    args = ap.parse_args()
    samples = drive(args.tracker, args.course, args.speed_kmh)
    write_csv(samples, args.out)
    print(f"wrote {args.out}: {len(samples)} samples, {samples[-1]['t']:.1f} s")
