"""Campaigns of many short jobs: throughput, per-job overhead, memory, disk, report cost
(run by ``make bench``; ``--jobs 100000 --traces none`` for the large one).

The campaign is the issue's: Stanley on the 100 m straight at 35 km/h, its gain swept over
N values (~1,030 steps, ~10 ms of simulation each). Each part runs in a fresh interpreter so
that its peak memory is its own:

* the run (process pool, ``-j 2``): jobs/s; per-job overhead beyond the job itself (wall ×
  workers / jobs − the mean wall time a job measures in its worker: simulation, metrics,
  building its controllers; it includes the run's fixed costs, start-up and the final
  ``metrics.parquet``, spread over the jobs); the parent's peak resident memory; the
  largest worker's resident memory and PSS, sampled from outside (a forked worker's resident
  memory counts the pages it shares with the parent; PSS splits them); the folder's size
  on disk and its file count;
* ``pathbench report`` of the folder: wall time and peak memory.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from speed_table import past_startup  # benchmarks/ is on sys.path: run as a script

RUN = """
import json, resource, sys, time
import pandas as pd
from pathbench.campaign.schema import loads_campaign
from pathbench.execution.runner import run_campaign
from pathbench.campaign.trace_policy import parse
n, out, traces, executor = int(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4]
c = loads_campaign('''
name: scale
courses: [straight]
speeds_kmh: [35]
trackers: {stanley: {k: {linspace: [0.5, 5.0, %d]}}}
''' % n)
t0 = time.perf_counter()
s = run_campaign(c, out, workers=2, traces=None if traces == "default" else parse(traces),
                 executor=executor)
wall = time.perf_counter() - t0
startup = None
if executor == "process":  # the workers' start-up, again: fork, imports, compiled model
    from multiprocessing.connection import wait
    from pathbench.execution.pool import ProcessPool
    t1 = time.perf_counter()
    with ProcessPool(2) as pool:
        while not all(w.ready for w in pool.workers):
            got = set(wait([w.conn for w in pool.workers if not w.ready], timeout=10))
            for w in pool.workers:
                if not w.ready:
                    pool._starting(w, got)
    startup = time.perf_counter() - t1
df = pd.read_parquet(out + "/metrics.parquet", columns=["wall_s", "status"])
print(json.dumps({"jobs": n, "ran": s.ran, "wall_s": wall, "job_s": float(df["wall_s"].mean()),
                  "write_ms": s.write_s / max(s.ran, 1) * 1e3,
                  "ok": int((df["status"] == "ok").sum()), "traces": s.traces, "startup_s": startup,
                  "parent_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
                  "worker_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0}))
"""

REPORT = """
import json, resource, sys, time
from pathbench.report.build import build_report
t0 = time.perf_counter()
build_report(sys.argv[1])
print(json.dumps({"report_s": time.perf_counter() - t0,
                  "report_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}))
"""


def _disk(folder: Path) -> tuple[float, int]:
    files = [p for p in folder.rglob("*") if p.is_file()]
    return sum(p.stat().st_size for p in files) / 1e6, len(files)


def _kb(pid: int, name: str, field: str) -> int:
    try:
        text = Path(f"/proc/{pid}/{name}").read_text()
    except OSError:
        return 0
    for line in text.splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    return 0


class WorkerMemory:
    """Samples, from outside the run's process, the resident memory of its children (the
    pool's workers) every 0.2 s: their largest RSS, which for a forked worker counts the
    pages it shares with the parent, and their largest PSS (shared pages split between the
    processes that share them: what a worker adds)."""

    def __init__(self, pid: int) -> None:
        self.pid, self.rss_kb, self.pss_kb = pid, 0, 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _children(self, pid: int | None = None) -> list[int]:
        """Every descendant (a Dask worker is its nanny's child)."""
        pid = self.pid if pid is None else pid
        kids = []
        for task in Path(f"/proc/{pid}/task").glob("*"):  # children of every thread
            try:
                kids += [int(c) for c in (task / "children").read_text().split()]
            except OSError:
                continue
        return kids + [g for k in kids for g in self._children(k)]

    def _run(self) -> None:
        while not self._stop.wait(0.2):
            for c in self._children():
                self.rss_kb = max(self.rss_kb, _kb(c, "status", "VmRSS"))
                self.pss_kb = max(self.pss_kb, _kb(c, "smaps_rollup", "Pss"))

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()


def measure(n: int, traces: str, executor: str = "process",
            keep: str | None = None) -> dict[str, float]:  # fmt: skip
    """Run the n-job campaign and report it; the figures as a dict (the folder is kept in
    ``keep`` if given)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(keep) if keep else Path(tmp) / "scale"
        env = {**os.environ, "PYTHONHASHSEED": "0"}
        proc = subprocess.Popen([sys.executable, "-c", RUN, str(n), str(out), traces, executor],
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)  # fmt: skip
        workers = WorkerMemory(proc.pid)
        stdout, stderr = proc.communicate()
        workers.stop()
        if proc.returncode:
            raise SystemExit(f"the scale run failed:\n{stderr}")
        fig = json.loads(stdout.strip().splitlines()[-1])
        fig["worker_rss_mb"], fig["worker_pss_mb"] = workers.rss_kb / 1024, workers.pss_kb / 1024
        fig["disk_mb"], fig["files"] = _disk(out)
        t0 = time.perf_counter()
        rep = subprocess.run([sys.executable, "-c", REPORT, str(out)], env=env,
                             capture_output=True, text=True, check=True)  # fmt: skip
        fig.update(json.loads(rep.stdout.strip().splitlines()[-1]))
        fig["report_process_s"] = time.perf_counter() - t0
    fig["jobs_per_s"] = n / fig["wall_s"]
    fig["overhead_ms"] = (fig["wall_s"] * 2 / n - fig["job_s"]) * 1e3
    if fig.get("startup_s") is not None:  # the same, past the workers' one-off start-up
        fig["overhead_past_startup_ms"] = (
            (fig["wall_s"] - fig["startup_s"]) * 2 / n - fig["job_s"]
        ) * 1e3
    return fig


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--jobs", type=int, default=1000)
    ap.add_argument("--traces", default="default", help="default, all, failed, none, sample:N")
    ap.add_argument("--executor", default="process", help="process or dask (a local cluster)")
    ap.add_argument("--json", help="merge the figures into this JSON file (scale_<jobs>_<traces>)")
    ap.add_argument("--keep", help="keep the results folder here (a new folder)")
    args = ap.parse_args(argv)
    fig = measure(args.jobs, args.traces, args.executor, args.keep)
    print(f"{args.jobs:,} short jobs (traces {args.traces}: {fig['traces']}), {args.executor} "
          f"-j 2: the parent writes {fig['write_ms']:.2f} ms per job; "
          f"{fig['wall_s']:.2f} s, {fig['jobs_per_s']:.0f} jobs/s; "
          f"a job {fig['job_s'] * 1e3:.2f} ms in its worker, "
          f"overhead beyond it {fig['overhead_ms']:.2f} ms per job{past_startup(fig)}; peak memory "
          f"parent {fig['parent_mb']:.0f} MB, a worker {fig['worker_rss_mb']:.0f} MB resident "
          f"(PSS {fig['worker_pss_mb']:.0f} MB); disk "
          f"{fig['disk_mb']:.1f} MB in {fig['files']:,} files; report {fig['report_s']:.1f} s, "
          f"{fig['report_mb']:.0f} MB")  # fmt: skip
    if args.json:
        p = Path(args.json)
        data = json.loads(p.read_text()) if p.is_file() else {}
        key = f"scale_{args.jobs}_{args.traces}" + ("_dask" if args.executor == "dask" else "")
        data[key] = {k: v for k, v in fig.items() if k != "traces"}
        p.write_text(json.dumps(data, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
