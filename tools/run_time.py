"""Record how long ``make run`` or ``make test`` took, for the README's generated figures.

Usage: ``python tools/run_time.py STARTED_FILE OUT.json STUDY…`` (make run:
results/run.json; make study-full: results/study_full.json; each named study's own wall
time is read from results/STUDY/study.json) or ``python tools/run_time.py --suite
STARTED_FILE OUT.json`` (make test: results/test.json).
STARTED_FILE holds the start time in seconds since the epoch (``date +%s``).
"""

import json
import os
import sys
import time
from datetime import date
from pathlib import Path

suite = sys.argv[1] == "--suite"
args = sys.argv[2 if suite else 1 :]
started, out = (Path(a) for a in args[:2])
wall = time.time() - float(started.read_text())
record = {"wall_s": round(wall, 1), "cores": os.cpu_count(), "date": date.today().isoformat()}
if not suite:
    studies = {
        n: round(json.loads((out.parent / n / "study.json").read_text()).get("wall_s") or 0.0, 1)
        for n in args[2:]
    }
    record["studies"] = studies
    record["study_s"] = round(sum(studies.values()), 1)
out.parent.mkdir(parents=True, exist_ok=True)
out.write_text(json.dumps(record, indent=2) + "\n")
started.unlink()
what = "make test" if suite else f"{out.stem} (the studies {record['study_s']:.0f} s)"
print(f"{what} took {wall:.0f} s: {out}")
