"""Check a results folder: every job has a record, a trace and a metrics row (CI smoke)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pyarrow.parquet as pq


def main(root: str) -> int:
    r = Path(root)
    man = json.loads((r / "manifest.json").read_text())
    metrics = pq.read_table(r / "metrics.parquet").to_pandas()
    problems = []
    if man.get("state") != "finished":
        problems.append(f"manifest state is {man.get('state')!r}")
    if len(metrics) != man["jobs"]:
        problems.append(f"{len(metrics)} metric rows for {man['jobs']} jobs")
    bad = metrics[metrics["status"] != "ok"]
    for _, row in bad.iterrows():
        problems.append(f"job {row['id']} ({row['tracker']} on {row['course']}): {row['status']}")
    from pathbench.results.store import ResultsDir

    have = ResultsDir(r).finished_ids()
    for jid in metrics["id"]:
        if jid not in have:
            problems.append(f"job {jid}: no record")
        trace = r / "traces" / f"{jid}.parquet"
        if not trace.is_file() or pq.read_metadata(trace).num_rows < 10:
            problems.append(f"job {jid}: no trace")
    if pq.read_schema(r / "metrics.parquet").field("rms_cte").metadata[b"unit"] != b"m":
        problems.append("metrics.parquet lacks units")
    trackers = sorted(set(metrics["tracker"]))
    if problems:
        print(f"{root}: {len(problems)} problem(s)")
        for p in problems:
            print(f"  {p}")
        return 1
    print(f"{root}: {len(metrics)} jobs ok, trackers {', '.join(trackers)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "results/smoke"))
