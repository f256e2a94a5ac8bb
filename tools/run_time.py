"""Record how long ``make run`` took (results/run.json), for the README's generated figure.

Usage: ``python tools/run_time.py STARTED_FILE OUT.json`` — STARTED_FILE holds the start
time in seconds since the epoch (``date +%s``); the comparison study's own wall time is
read from results/compare/study.json.
"""

import json
import sys
import time
from datetime import date
from pathlib import Path

started, out = Path(sys.argv[1]), Path(sys.argv[2])
wall = time.time() - float(started.read_text())
study = json.loads((out.parent / "compare" / "study.json").read_text()).get("wall_s")
out.write_text(json.dumps({"wall_s": round(wall, 1), "study_s": round(study or 0.0, 1),
                           "date": date.today().isoformat()}, indent=2) + "\n")  # fmt: skip
started.unlink()
print(f"make run took {wall:.0f} s (the comparison study {study:.0f} s): {out}")
