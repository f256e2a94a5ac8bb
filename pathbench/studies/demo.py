"""The demonstration run: every tracker on every course, default gains.

``pathbench demo`` (and ``make run`` until the campaign engine lands) writes

* ``cte_grid.png`` — courses × speeds, cross-track error vs distance, one line
  per tracker (dotted if the run did not finish);
* ``metrics.csv`` — one row per run with every metric.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path as FsPath

from pathbench.control.trackers import TRACKERS
from pathbench.model.courses import course_names, load_course
from pathbench.model.vehicle_files import load_vehicle
from pathbench.plots.runs import cte_grid, save
from pathbench.results.files import write_text
from pathbench.sim.loop import simulate
from pathbench.sim.metrics import METRICS
from pathbench.sim.runspec import RunSpec


def run_demo(
    out: str | FsPath,
    vehicle: str = "e2o",
    speeds_kmh: list[float] | None = None,
    initial_offset: float = 0.5,
    courses: list[str] | None = None,
) -> str:
    """Run the demonstration (each run starts ``initial_offset`` m left of the path).

    ``courses`` are course names or files (default: every built-in course); speeds
    are in km/h. Returns a one-paragraph summary.
    """
    out = FsPath(out)
    speeds = speeds_kmh or [10.0, 20.0, 35.0]
    veh = load_vehicle(vehicle)
    courses = courses or course_names()
    runs: dict = {}
    rows = []
    steps = 0
    wall = 0.0
    for cname in courses:
        course = load_course(cname)
        for kmh in speeds:
            for tname in TRACKERS.names():
                spec = RunSpec.create(
                    course=course,
                    speed_kmh=kmh,
                    tracker=tname,
                    vehicle=veh,
                    sim={"initial_offset": initial_offset},
                )
                res = simulate(spec)
                runs.setdefault((cname, kmh), {})[tname] = res.trace
                rows.append(
                    {
                        "course": cname,
                        "speed_kmh": kmh,
                        "tracker": tname,
                        "status": res.status,
                        **res.metrics,
                    }
                )
                steps += res.steps
                wall += res.wall_s
    fig = cte_grid(
        runs,
        courses,
        speeds,
        title=f"default gains, vehicle {veh.name}, start {initial_offset:g} m left of the path",
    )
    out.mkdir(parents=True, exist_ok=True)
    save(fig, out / "cte_grid.png")
    # the registry's metrics and whatever statistics each tracker or speed controller adds
    fields = list(dict.fromkeys(["course", "speed_kmh", "tracker", "status", *METRICS.names()]))
    fields += sorted({k for row in rows for k in row} - set(fields))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=fields, restval="")
    writer.writeheader()
    writer.writerows(rows)
    write_text(out / "metrics.csv", buf.getvalue())
    n_ok = sum(r["status"] == "ok" for r in rows)
    return (
        f"{len(rows)} runs ({n_ok} ok) of {len(TRACKERS)} trackers on {len(courses)} courses at "
        f"{', '.join(f'{s:g}' for s in speeds)} km/h: {steps:,} steps in {wall:.2f} s "
        f"({steps / wall:,.0f} steps/s); wrote {out / 'cte_grid.png'} and {out / 'metrics.csv'}"
    )
