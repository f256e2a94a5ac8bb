"""Running campaigns: isolation, resume after SIGKILL, executors agree, results layout."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from pathbench.campaign.schema import load_campaign
from pathbench.core.errors import ConfigError
from pathbench.execution.runner import run_campaign
from pathbench.results.store import ResultsDir

HERE = Path(__file__).parent
TIMING = ["wall_s", "ctrl_ms_mean", "ctrl_ms_p99", "ctrl_ms_first"]

GOOD = """
name: {name}
courses:
  - lane_change
  - {{kind: circle, name: arc, radius: 20, laps: 0.3}}
speeds_kmh: [15, 30]
trackers:
  pure_pursuit: {{k: [0.3, 0.6]}}
  stanley: {{k: [1.0, 2.0]}}
sim: {{initial_offset: 0.3}}
job_timeout_s: 60
"""


def write(tmp_path: Path, text: str, name: str = "c.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def comparable(path: Path) -> pd.DataFrame:
    df = pd.read_parquet(path)
    return df.drop(columns=TIMING).sort_values("id").reset_index(drop=True)


def test_faulty_jobs_are_isolated(tmp_path):
    plugin = HERE / "plugins" / "faulty.py"
    camp = write(
        tmp_path,
        f"""
name: faulty
plugins: [{plugin}]
courses: [lane_change]
speeds_kmh: [20]
trackers:
  stanley: {{k: [1.0, 2.0]}}
  raises: {{}}
  exits: {{}}
  hangs: {{}}
  pure_pursuit: {{k: [0.3, 0.5]}}
job_timeout_s: 3
""",
    )  # 3 s: 2 s was once too short for a Stanley job on a loaded 2-core machine
    c = load_campaign(camp)
    summary = run_campaign(c, tmp_path / "out", workers=2)
    df = pd.read_parquet(tmp_path / "out" / "metrics.parquet").set_index("tracker")
    assert (df.loc[["stanley", "pure_pursuit"], "status"] == "ok").all()
    assert df.loc["raises", "status"] == "failed"
    assert "RuntimeError: this tracker always fails" in df.loc["raises", "error"]
    assert df.loc["exits", "status"] == "failed"
    assert "exit code 13" in df.loc["exits", "reason"]
    assert df.loc["hangs", "status"] == "timeout"
    assert "wall-clock limit of 3 s" in df.loc["hangs", "reason"]
    assert summary.exit_code == 3 and len(summary.failures) == 3
    # nothing is lost: every good job has its trace
    for jid in df[df.status == "ok"]["id"]:
        assert (tmp_path / "out" / "traces" / f"{jid}.parquet").is_file()
    # a rerun has nothing to do; --rerun-failed retries only the three
    again = run_campaign(c, tmp_path / "out", workers=2)
    assert again.ran == 0
    retry = run_campaign(c, tmp_path / "out", workers=2, rerun_failed=True)
    assert retry.ran == 3


def test_serial_executor_timeout_and_failure(tmp_path):
    plugin = HERE / "plugins" / "faulty.py"
    camp = write(
        tmp_path,
        f"""
plugins: [{plugin}]
courses: [straight]
speeds_kmh: [20]
trackers: {{stanley: {{}}, raises: {{}}, hangs: {{}}}}
job_timeout_s: 2
""",
    )
    run_campaign(load_campaign(camp), tmp_path / "s", executor="serial")
    df = pd.read_parquet(tmp_path / "s" / "metrics.parquet").set_index("tracker")
    assert list(df["status"]) == ["ok", "failed", "timeout"]


def test_results_layout(tmp_path):
    camp = load_campaign(write(tmp_path, GOOD.format(name="layout")))
    out = tmp_path / "r"
    summary = run_campaign(camp, out, workers=2)
    assert summary.exit_code == 0 and summary.ran == len(camp) == 16
    assert (out / "campaign.yaml").is_file()
    man = json.loads((out / "manifest.json").read_text())
    assert man["campaign_hash"] == camp.campaign_hash and man["jobs"] == 16
    assert man["counts"]["ok"] == 16 and man["state"] == "finished"
    assert "numpy" in man["packages"] and man["python"]
    rec = ResultsDir(out).record(camp.jobs[0].job_id)
    assert rec.status == "ok" and rec.axes["course"] == "lane_change"
    assert rec.spec == camp.jobs[0].spec
    # the records are Parquet parts, readable by any Parquet reader
    parts = pq.read_table(out / "records").to_pandas()
    assert set(parts["id"]) == {j.job_id for j in camp.jobs} and parts["m:rms_cte"].notna().all()
    schema = pq.read_schema(out / "metrics.parquet")
    assert schema.field("rms_cte").metadata[b"unit"] == b"m"
    assert schema.field("speed_kmh").metadata[b"unit"] == b"km/h"
    assert schema.field("tracker.k").type == "double"
    tr = pq.read_table(out / "traces" / f"{camp.jobs[0].job_id}.parquet")
    assert tr.schema.field("cte").type == "float" and tr.schema.field("x").type == "double"
    assert tr.schema.field("cte").metadata[b"unit"] == b"m"
    df = pd.read_parquet(out / "metrics.parquet")
    assert list(df["id"]) == [j.job_id for j in camp.jobs]  # campaign order
    assert df["id"].is_unique


def test_only_and_changed_campaign(tmp_path):
    camp = load_campaign(write(tmp_path, GOOD.format(name="only")))
    out = tmp_path / "o"
    s = run_campaign(camp, out, workers=1, only={"tracker": ["stanley"], "course": ["arc"]})
    assert s.ran == 4
    assert len(pd.read_parquet(out / "metrics.parquet")) == 4
    changed = load_campaign(write(tmp_path, GOOD.format(name="only").replace("[15, 30]", "[15]")))
    with pytest.raises(ConfigError, match="different campaign"):
        run_campaign(changed, out, workers=1)
    s = run_campaign(changed, out, workers=2, force=True)
    assert s.skipped == 2 and s.ran == 6  # the two 15 km/h jobs already there are kept
    with pytest.raises(ConfigError, match="no axis 'trackr'"):
        run_campaign(camp, tmp_path / "x", only={"trackr": ["stanley"]})
    # results of another pathbench version: said so (ids include the version)
    import json

    man = json.loads((out / "manifest.json").read_text())
    man.update(pathbench="0.0.1", campaign_hash="x")
    (out / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(ConfigError, match=r"results of pathbench 0\.0\.1 \(this is"):
        run_campaign(camp, out, workers=1)


def test_sigkill_then_resume_equals_uninterrupted(tmp_path):
    text = GOOD.format(name="kill").replace("[15, 30]", "[10, 15, 20, 30]")
    camp_file = write(tmp_path, text)
    ref = tmp_path / "ref"
    run_campaign(load_campaign(camp_file), ref, workers=2)
    out = tmp_path / "killed"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "pathbench",
            "run",
            str(camp_file),
            "--out",
            str(out),
            "-j",
            "2",
            "--quiet",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "PATHBENCH_RECORDS_FLUSH_S": "0.1"},  # parts often, to kill between
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if len(ResultsDir(out).finished_ids()) >= 5:
            break
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    done = len(ResultsDir(out).finished_ids())
    assert 5 <= done < 32, done  # really interrupted in the middle
    resumed = run_campaign(load_campaign(camp_file), out, workers=2)
    assert resumed.skipped == done and resumed.ran == 32 - done
    pd.testing.assert_frame_equal(
        comparable(out / "metrics.parquet"), comparable(ref / "metrics.parquet")
    )
    assert not list(out.rglob(".*.tmp"))


def test_executors_agree(tmp_path):
    camp = load_campaign(write(tmp_path, GOOD.format(name="agree")))
    run_campaign(camp, tmp_path / "j1", workers=1)
    run_campaign(camp, tmp_path / "j2", workers=2)
    run_campaign(camp, tmp_path / "dask", executor="dask", workers=2)
    a = comparable(tmp_path / "j1" / "metrics.parquet")
    pd.testing.assert_frame_equal(a, comparable(tmp_path / "j2" / "metrics.parquet"))
    pd.testing.assert_frame_equal(a, comparable(tmp_path / "dask" / "metrics.parquet"))
    assert (a["status"] == "ok").all() and np.isfinite(a["rms_cte"]).all()
    man = json.loads((tmp_path / "dask" / "manifest.json").read_text())
    assert man["executor"] == "dask"


def test_workers_that_cannot_start_abort_the_run(tmp_path):
    from pathbench.core.errors import PathbenchError
    from pathbench.execution.runner import ProcessPool

    plugin = tmp_path / "dies_in_workers.py"
    plugin.write_text(
        "import multiprocessing, os\n"
        "if multiprocessing.current_process().name != 'MainProcess':\n"
        "    os._exit(3)\n"
    )
    camp = load_campaign(
        write(
            tmp_path,
            f"""
plugins: [{plugin}]
courses: [straight]
speeds_kmh: [10, 20]
trackers: {{stanley: {{}}}}
""",
        )
    )
    got = []
    with (
        ProcessPool(2, camp.plugins, start_method="spawn") as pool,
        pytest.raises(PathbenchError, match=r"cannot start \(exit code 3\)"),
    ):
        pool.run(list(camp.jobs), lambda job, out: got.append(out), timeout=30)
    assert got == []  # no job was blamed for it


@pytest.mark.slow
def test_faulty_jobs_are_isolated_on_dask(tmp_path):
    """The same isolation on a real dask.distributed LocalCluster: an exception fails its
    job, a job that kills its worker fails (KilledWorker, after one more try on another
    worker: a job that was only beside it when it died runs again), a hang times out and
    its worker is restarted; the good jobs finish."""
    plugin = HERE / "plugins" / "faulty.py"
    camp = write(
        tmp_path,
        f"""
name: faulty-dask
plugins: [{plugin}]
courses: [lane_change]
speeds_kmh: [20]
trackers: {{stanley: {{k: [1.0, 2.0]}}, raises: {{}}, exits: {{}}, hangs: {{}}}}
job_timeout_s: 5
""",
    )
    # 5 s: a task's clock starts on the worker, which imports pathbench with its first task
    summary = run_campaign(load_campaign(camp), tmp_path / "out", executor="dask", workers=2)
    df = pd.read_parquet(tmp_path / "out" / "metrics.parquet").set_index("tracker")
    assert (df.loc[["stanley"], "status"] == "ok").all(), df.loc[["stanley"], "reason"].tolist()
    assert df.loc["raises", "status"] == "failed"
    assert (
        df.loc["exits", "status"] == "failed" and "worker process died" in df.loc["exits", "reason"]
    )
    assert df.loc["hangs", "status"] == "timeout"
    assert summary.exit_code == 3


def test_a_record_made_by_other_code_is_run_again(tmp_path):
    """A job's id names what was run, not the code that ran it: a record whose code digest
    is not this source's is run again on resume (and said so), the others are kept."""
    from pathbench.results.store import code_digest

    camp = load_campaign(write(tmp_path, GOOD.format(name="code")))
    out = tmp_path / "o"
    only = {"tracker": ["stanley"], "course": ["arc"]}
    first = run_campaign(camp, out, workers=1, only=only)
    assert first.ran == 4 and first.outdated == 0
    res = ResultsDir(out)
    ids = sorted(res.finished_ids())
    assert all(res.record(j).code == code_digest() for j in ids)
    rec = res.record(ids[0])
    # what older code might have said
    old = dataclasses.replace(rec, code="0123456789ab", metrics={**rec.metrics, "rms_cte": 99.0})
    res.records.add_many([old])  # a later part: its record wins
    again = run_campaign(camp, out, workers=1, only=only)
    assert again.outdated == 1 and again.ran == 1 and again.skipped == 3
    fresh = ResultsDir(out).record(ids[0])
    assert fresh.code == code_digest() and fresh.metrics["rms_cte"] < 1.0


def test_chunked_dispatch_isolates_the_job_that_kills_or_hangs_its_worker(tmp_path):
    """Short jobs go out in chunks; a job that kills its worker fails alone and one that
    hangs times out alone, each in the middle of a chunk: the rest of both chunks is
    re-queued and runs ok; every job comes back exactly once."""
    from pathbench.execution.pool import ProcessPool

    plugin = HERE / "plugins" / "faulty.py"
    camp = load_campaign(write(tmp_path, f"""
name: chunks
plugins: [{plugin}]
courses: [{{kind: straight, name: short, length: 20}}]
speeds_kmh: [35]
trackers:
  stanley: {{k: {{linspace: [1, 3, 60]}}}}
  exits: {{}}
  hangs: {{}}
  pure_pursuit: {{k: {{linspace: [0.3, 1, 60]}}}}
job_timeout_s: 2
"""))  # fmt: skip
    jobs = list(camp.jobs)
    got: dict[str, dict] = {}

    def on_result(job, out):
        assert job.job_id not in got  # exactly once
        got[job.job_id] = out

    with ProcessPool(2, camp.plugins) as pool:
        pool.run(jobs, on_result, timeout=2.0)
    assert pool.largest_chunk > 4  # short jobs did go out in chunks
    assert set(got) == {j.job_id for j in jobs}
    status = {j.axes["tracker"]: [] for j in jobs}
    for j in jobs:
        status[j.axes["tracker"]].append(got[j.job_id].status)
    assert status["exits"] == ["failed"] and status["hangs"] == ["timeout"]
    assert status["stanley"] == ["ok"] * 60 and status["pure_pursuit"] == ["ok"] * 60
    exits = next(got[j.job_id] for j in jobs if j.axes["tracker"] == "exits")
    assert "exit code 13" in exits.reason


TRACES = """
name: traces
courses: [{{kind: straight, name: s30, length: 30}}]
speeds_kmh: [20]
trackers: {{stanley: {{k: [1.0, 2.0, 3.0, 4.0]}}}}
sim: {{initial_offset: [0.0, 6.0]}}      # 6 m off: diverged at once (beyond 5 m)
{extra}
"""


@pytest.mark.parametrize(
    ("policy", "expect"),
    [("all", "every"), ("none", "none"), ("failed", "diverged"), ("sample:2", "sample")],
)
def test_the_trace_policy_keeps_what_it_says_and_metrics_do_not_depend_on_it(
    tmp_path, policy, expect
):
    """traces: all | none | failed | {sample: N} (here from --traces' form), on the process
    pool: the kept traces are exactly the policy's, the records say which have one, and
    metrics.parquet is the same whatever the policy."""
    from pathbench.campaign.trace_policy import parse

    camp = load_campaign(write(tmp_path, TRACES.format(extra="")))
    ref = tmp_path / "all"
    run_campaign(camp, ref, workers=2)
    out = tmp_path / "p"
    s = run_campaign(camp, out, workers=2, traces=parse(policy, "--traces"))
    df = pd.read_parquet(out / "metrics.parquet")
    assert sorted(df["status"]) == ["diverged"] * 4 + ["ok"] * 4
    kept = {p.stem for p in (out / "traces").glob("*.parquet")}
    ids = [j.job_id for j in camp.jobs]
    want = {
        "every": set(ids),
        "none": set(),
        "diverged": set(df[df["status"] != "ok"]["id"]),
        "sample": {ids[0], ids[4]} | set(df[df["status"] != "ok"]["id"]),  # 8 jobs, N = 2
    }[expect]
    assert kept == want, s.traces
    res = ResultsDir(out)
    for jid in ids:
        assert res.record(jid).has_trace == (jid in want)
    pd.testing.assert_frame_equal(comparable(out / "metrics.parquet"),
                                  comparable(ref / "metrics.parquet"))  # fmt: skip


def test_a_campaign_trace_policy_and_its_bad_forms(tmp_path):
    camp = load_campaign(write(tmp_path, TRACES.format(extra="traces: {sample: 1}")))
    assert camp.traces.mode == "sample" and camp.traces.sample == 1
    run_campaign(camp, tmp_path / "o", executor="serial")
    assert len(list((tmp_path / "o" / "traces").glob("*.parquet"))) == 1 + 4
    for bad, needle in [("traces: fail", "traces: unknown trace policy 'fail'"),
                        ("traces: {sample: 0}", "traces.sample: expected a whole number"),
                        ("traces: [all]", "traces: expected all, failed, none")]:  # fmt: skip
        with pytest.raises(ConfigError, match=needle):
            load_campaign(write(tmp_path, TRACES.format(extra=bad), name="bad.yaml"))
    from pathbench.campaign.trace_policy import TracePolicy

    assert TracePolicy().resolved(1000).mode == "all"
    big = TracePolicy().resolved(1001)
    assert big.mode == "sample" and big.sample == 100


def test_a_folder_of_the_earlier_layout_loads_and_is_moved_into_parts(tmp_path):
    """One JSON file per job (the earlier layout): its records read as they are; the next
    run moves them into a Parquet part, runs nothing again, and leaves no JSON behind."""
    import shutil

    from pathbench.results.files import write_json

    camp = load_campaign(write(tmp_path, GOOD.format(name="legacy")))
    out = tmp_path / "o"
    run_campaign(camp, out, workers=2)
    ref = comparable(out / "metrics.parquet")
    res = ResultsDir(out)
    for jid in res.finished_ids():  # rewrite the folder as the earlier layout had it
        write_json(out / "jobs" / f"{jid}.json", res.record(jid).to_dict())
    shutil.rmtree(out / "records")
    old = ResultsDir(out)
    assert len(old.finished_ids()) == 16
    assert old.record(camp.jobs[3].job_id).spec == camp.jobs[3].spec
    s = run_campaign(camp, out, workers=2)
    assert s.moved == 16 and s.ran == 0 and s.skipped == 16
    assert not (out / "jobs").exists() and list((out / "records").glob("part-*.parquet"))
    pd.testing.assert_frame_equal(comparable(out / "metrics.parquet"), ref)


def test_chunks_on_dask_isolate_the_job_that_kills_or_hangs_its_worker(tmp_path):
    """On a real LocalCluster, jobs sent 8 to a task: the chunk holding a job that kills its
    worker, and the one holding a hang, have their jobs run again one by one, so the two
    faulty jobs alone fail (after their own retry) or time out, every other job finishes
    once; the outcomes of the other chunks come back a chunk at a time."""
    from pathbench.campaign.job import prepare
    from pathbench.execution.dask import dask_client, run_dask

    plugin = HERE / "plugins" / "faulty.py"
    camp = load_campaign(write(tmp_path, f"""
name: chunks-dask
plugins: [{plugin}]
courses: [{{kind: straight, name: short, length: 20}}]
speeds_kmh: [35]
trackers:
  stanley: {{k: {{linspace: [1, 3, 12]}}}}
  exits: {{}}
  hangs: {{}}
  pure_pursuit: {{k: {{linspace: [0.3, 1, 12]}}}}
"""))  # fmt: skip
    jobs = list(camp.jobs)
    prepare(jobs)
    got: dict[str, dict] = {}

    def on_result(job, out):
        assert job.job_id not in got  # exactly once
        got[job.job_id] = out

    with dask_client(None, 2) as client:
        chunks = run_dask(jobs, on_result, timeout=5.0, client=client, plugins=camp.plugins,
                          chunk=8)  # fmt: skip
    assert chunks == 4  # 26 jobs: 8 + 8 + 8 + 2
    assert set(got) == {j.job_id for j in jobs}
    status = {}
    for j in jobs:
        status.setdefault(j.axes["tracker"], []).append(got[j.job_id].status)
    assert status["exits"] == ["failed"] and status["hangs"] == ["timeout"]
    assert status["stanley"] == ["ok"] * 12 and status["pure_pursuit"] == ["ok"] * 12


def test_dask_sends_chunks_as_others_finish(tmp_path, monkeypatch):
    """On a real LocalCluster with 2 single-thread workers and chunks of 2: at most
    max(2 per thread, IN_FLIGHT / chunk) chunks are out at once (the client never holds a
    whole campaign), and every job still comes back once."""
    import threading

    from pathbench.execution import dask as dask_executor
    from pathbench.execution.dask import dask_client, run_dask

    camp = load_campaign(write(tmp_path, """
name: flight
courses: [{kind: straight, name: short, length: 10}]
speeds_kmh: [35]
trackers: {stanley: {k: {linspace: [1, 3, 20]}}}
"""))  # fmt: skip
    monkeypatch.setattr(dask_executor, "IN_FLIGHT", 2)
    got: list[str] = []
    out, most, lock = [0], [0], threading.Lock()

    def done(_fut):
        with lock:
            out[0] -= 1

    with dask_client(None, 2) as client:
        submit = client.submit

        def counted(*args, **kwargs):
            fut = submit(*args, **kwargs)
            with lock:
                out[0] += 1
                most[0] = max(most[0], out[0])
            fut.add_done_callback(done)
            return fut

        monkeypatch.setattr(client, "submit", counted)
        chunks = run_dask(camp.jobs, lambda j, o: got.append(j.job_id), timeout=30.0,
                          client=client, chunk=2)  # fmt: skip
    assert chunks == 10 and sorted(got) == sorted(camp.jobs.ids)
    assert most[0] <= 4  # 2 workers × 1 thread × 2


def test_a_campaign_on_a_scheduler_address_as_the_readme_says(tmp_path):
    """The README's cluster commands, on this machine: `dask scheduler`, `dask worker ADDRESS
    --nworkers 2 --nthreads 1`, then `pathbench run --executor dask --address ADDRESS`; the
    metrics equal the process pool's bit for bit (timing aside)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    dask = str(Path(sys.executable).parent / "dask")
    camp_file = write(tmp_path, GOOD.format(name="cluster"))
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, cwd=tmp_path)]  # fmt: skip
    try:
        time.sleep(2.0)
        # `env $(pathbench numerics) dask worker …`, from a shell without the pins
        cmd = [sys.executable, "-m", "pathbench", "numerics"]
        pins = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.split()
        pinned = ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES")
        env = {k: v for k, v in os.environ.items() if k not in pinned}
        env.update(p.split("=", 1) for p in pins)
        worker = [dask, "worker", address, "--nworkers", "2", "--nthreads", "1", "--no-dashboard"]
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
        procs.append(subprocess.Popen(worker, cwd=tmp_path, env=env, **quiet))
        time.sleep(3.0)
        proc = subprocess.run([sys.executable, "-m", "pathbench", "run", str(camp_file), "--out",
                               str(tmp_path / "cl"), "--executor", "dask", "--address", address,
                               "--quiet"], capture_output=True, text=True, timeout=180)  # fmt: skip
        assert proc.returncode == 0, proc.stdout + proc.stderr
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    run_campaign(load_campaign(camp_file), tmp_path / "pool", workers=2)
    pd.testing.assert_frame_equal(comparable(tmp_path / "cl" / "metrics.parquet"),
                                  comparable(tmp_path / "pool" / "metrics.parquet"))  # fmt: skip
