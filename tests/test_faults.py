"""A results folder under real faults (issue 31): two writers, a torn part file, a folder
the user cannot write, a full disk, a machine error in a worker (the process pool's and a
Dask cluster's). Each case is run as a user runs it (the CLI, in a subprocess: its exit code
and every line it prints), then the fault is cleared, the run resumed, and its metrics
compared with an uninterrupted run of the same campaign; no case prints a traceback."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest

from pathbench.campaign.schema import load_campaign
from pathbench.core.errors import EXIT_BAD_INPUT, EXIT_MACHINE, MachineError, PathbenchWarning
from pathbench.execution.runner import run_campaign
from pathbench.results.health import inspect
from pathbench.results.lock import LOCK_NAME, FolderBusy, folder_lock, read_holder

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "campaigns" / "smoke.yaml"
PLUGIN = ROOT / "tests" / "plugins" / "disk_full.py"
#: metrics that are wall times (they differ between any two runs)
TIMING = ["wall_s", "ctrl_ms_mean", "ctrl_ms_p99", "ctrl_ms_first"]


def cli(*args: str | Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """``pathbench ARGS`` as a user runs it."""
    return subprocess.run(
        [sys.executable, "-m", "pathbench", *map(str, args)],
        capture_output=True,
        text=True,
        env={**os.environ, **(env or {})},
        timeout=300,
    )


def no_traceback(out: subprocess.CompletedProcess) -> None:
    assert "Traceback" not in out.stderr + out.stdout, out.stderr


def comparable(folder: Path) -> pd.DataFrame:
    df = pd.read_parquet(folder / "metrics.parquet")
    return df.drop(columns=[c for c in TIMING if c in df]).sort_values("id").reset_index(drop=True)


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The smoke campaign run once, no fault touching it, its records written in several
    parts (one every 0.05 s, so that one can be damaged and others not); tests that
    damage a finished folder damage a copy (:func:`copy_of`)."""
    out = tmp_path_factory.mktemp("clean") / "smoke"
    before = os.environ.get("PATHBENCH_RECORDS_FLUSH_S")
    os.environ["PATHBENCH_RECORDS_FLUSH_S"] = "0.05"
    try:
        s = run_campaign(load_campaign(SMOKE), out, workers=2)
    finally:
        os.environ.pop("PATHBENCH_RECORDS_FLUSH_S")
        if before is not None:
            os.environ["PATHBENCH_RECORDS_FLUSH_S"] = before
    assert s.exit_code == 0 and s.ran == 36
    assert len(list((out / "records").glob("part-*.parquet"))) >= 3
    return out


@pytest.fixture(scope="module")
def uninterrupted(finished: Path) -> pd.DataFrame:
    """The smoke campaign's metrics from a run no fault touched."""
    return comparable(finished)


def copy_of(folder: Path, tmp_path: Path) -> Path:
    dest = tmp_path / "smoke"
    shutil.copytree(folder, dest)
    return dest


def run_smoke(
    out: Path, *more: str, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess:
    return cli("run", SMOKE, "--out", out, "-j", "2", "--quiet", *more, env=env)


# --------------------------------------------------------------------------- two writers
def _hold_in_child(folder: Path, seconds: float) -> subprocess.Popen:
    """Another process that holds the folder's lock for ``seconds`` (as a run would)."""
    code = (
        "import sys, time; from pathbench.results.lock import folder_lock\n"
        f"with folder_lock({str(folder)!r}):\n"
        "    print('held', flush=True); time.sleep(float(sys.argv[1]))\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code, str(seconds)], stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == "held"
    return proc


def test_a_second_run_into_a_folder_another_run_writes_is_refused_in_one_line(tmp_path):
    out = tmp_path / "smoke"
    out.mkdir()
    holder = _hold_in_child(out, 60)
    try:
        res = run_smoke(out)
    finally:
        holder.kill()
        holder.wait()
    assert res.returncode == EXIT_BAD_INPUT, res.stderr
    no_traceback(res)
    line = res.stderr.strip()
    assert line.count("\n") == 0
    assert (
        f"pathbench: error: {out} is being written by another run: pid {holder.pid} on host" in line
    )
    assert " since 20" in line and "--wait" in line
    assert not (out / "records").exists() or not any((out / "records").iterdir())


def test_wait_starts_when_the_other_run_ends_and_a_stale_lock_is_taken_over(
    tmp_path, uninterrupted
):
    out = tmp_path / "smoke"
    out.mkdir()
    holder = _hold_in_child(out, 2.0)
    t0 = time.monotonic()
    res = run_smoke(out, "--wait")
    holder.wait()
    assert res.returncode == 0, res.stderr
    assert time.monotonic() - t0 > 1.5
    assert f"waiting for the run writing {out}: pid {holder.pid}" in res.stderr
    pd.testing.assert_frame_equal(comparable(out), uninterrupted)
    # a run killed with SIGKILL leaves its lock file; the kernel freed its lock: taken over
    dead = _hold_in_child(out, 60)
    dead.kill()
    dead.wait()
    assert json.loads((out / LOCK_NAME).read_text())["pid"] == dead.pid
    assert read_holder(out) is None
    again = run_smoke(out)
    assert again.returncode == 0, again.stderr
    assert (
        f"pathbench: warning: {out}: took over the lock of a run that is gone (pid {dead.pid}"
        in again.stderr
    )
    assert not (out / LOCK_NAME).exists()  # released at the end


SLOW = """
plugins: [{plugin}]
courses: [lane_change]
speeds_kmh: [20]
trackers: {{stanley: {{}}, hangs: {{}}}}
job_timeout_s: 6
"""


def test_two_real_runs_into_one_folder_the_second_is_refused(tmp_path):
    """The first writer a real ``pathbench run`` (one of its jobs hangs until its 6 s wall
    limit, so it is still writing when the second starts)."""
    f = tmp_path / "slow.yaml"
    f.write_text(SLOW.format(plugin=ROOT / "tests" / "plugins" / "faulty.py"))
    out = tmp_path / "slow"
    cmd = [sys.executable, "-m", "pathbench", "run", str(f), "--out", str(out), "-q"]
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while read_holder(out) is None:
            assert first.poll() is None and time.monotonic() < deadline, first.communicate()
            time.sleep(0.05)
        second = cli("run", f, "--out", out, "-q")
        assert first.poll() is None, "the first run ended before the second was refused"
    finally:
        _, first_err = first.communicate(timeout=120)
    assert second.returncode == EXIT_BAD_INPUT, second.stderr
    no_traceback(second)
    assert f"is being written by another run: pid {first.pid} on host" in second.stderr
    assert f"running `pathbench run {f} --out {out} -q`" in second.stderr
    assert first.returncode == 3, first_err  # its hanging job timed out: a job's failure
    df = pd.read_parquet(out / "metrics.parquet").set_index("tracker")
    assert df.loc["stanley", "status"] == "ok" and df.loc["hangs", "status"] == "timeout"
    assert len(df) == 2  # each job ran once, by the first run


def test_the_lock_is_reentrant_in_a_process_and_refuses_another(tmp_path):
    with folder_lock(tmp_path):
        with folder_lock(tmp_path):  # a study's evaluation, into the study's own folder
            assert read_holder(tmp_path)["pid"] == os.getpid()
        assert read_holder(tmp_path) is not None
        code = "from pathbench.results.lock import folder_lock\n"
        code += f"with folder_lock({str(tmp_path)!r}): pass"
        other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        assert other.returncode != 0 and "FolderBusy" in other.stderr
    assert read_holder(tmp_path) is None
    holder = _hold_in_child(tmp_path, 60)
    try:
        with pytest.raises(FolderBusy, match=f"pid {holder.pid} on host"), folder_lock(tmp_path):
            pass
    finally:
        holder.kill()
        holder.wait()


# --------------------------------------------------------------------------- torn files
def _parts(folder: Path) -> list[Path]:
    return sorted((folder / "records").glob("part-*.parquet"))


def test_a_torn_part_is_set_aside_its_jobs_run_again_and_the_report_works(
    tmp_path, finished, uninterrupted
):
    out = copy_of(finished, tmp_path)
    parts = _parts(out)
    assert len(parts) >= 2, parts  # written in several parts: the last one is torn
    last = parts[-1]
    held = int(last.stem.split("-")[3])
    os.truncate(last, last.stat().st_size // 2)

    rep = cli("report", out)
    assert rep.returncode == 0, rep.stderr
    no_traceback(rep)
    assert (
        f"pathbench: warning: {last} is damaged (Parquet magic bytes not found in footer)"
        in rep.stderr
    )
    assert f"its {held} records are missing until the next run" in rep.stderr
    assert last.exists()  # a reader does not move files

    st = cli("status", out)
    assert st.returncode == 1, st.stdout
    no_traceback(st)
    assert f"damaged: {last}: Parquet magic bytes not found in footer" in st.stdout
    assert f"{held} still to run" in st.stdout

    again = run_smoke(out)
    assert again.returncode == 0, again.stderr
    no_traceback(again)
    aside = out / "records" / "damaged" / last.name
    assert (
        f"set aside as {aside}; its {held} records are missing and those jobs run again"
        in again.stderr
    )
    assert aside.is_file() and not last.exists()  # renamed, not deleted
    assert f"{held} run, {36 - held} already done" in again.stdout
    pd.testing.assert_frame_equal(comparable(out), uninterrupted)
    st = inspect(out)
    assert st.healthy and [p.name for p in st.set_aside] == [last.name]


def test_a_part_damaged_inside_and_a_torn_trace_and_metrics_file(tmp_path, finished, uninterrupted):
    """Bytes overwritten inside a part (its footer intact), a trace cut short and a torn
    ``metrics.parquet``: each is found, said in one line, and mended by the next run."""
    out = copy_of(finished, tmp_path)
    part = _parts(out)[0]
    data = bytearray(part.read_bytes())
    mid = len(data) // 3
    data[mid : mid + 200] = b"\x00" * 200
    part.write_bytes(bytes(data))
    trace = sorted((out / "traces").glob("*.parquet"))[0]
    os.truncate(trace, 1000)
    os.truncate(out / "metrics.parquet", 500)

    rep = cli("report", out)
    assert rep.returncode == EXIT_BAD_INPUT
    no_traceback(rep)
    assert (
        f"pathbench: error: {out / 'metrics.parquet'}: damaged (Parquet magic bytes" in rep.stderr
    )
    assert f"pathbench run {SMOKE} --out {out}` rebuilds it" in rep.stderr

    st = cli("status", out)
    assert st.returncode == 1
    assert f"damaged: {trace}" in st.stdout and f"damaged: {out / 'metrics.parquet'}" in st.stdout

    again = run_smoke(out)
    assert again.returncode == 0, again.stderr
    no_traceback(again)
    assert f"{trace} is damaged (cut short): set aside" in again.stderr
    assert f"{part} is damaged" in again.stderr
    pd.testing.assert_frame_equal(comparable(out), uninterrupted)
    assert trace.is_file()  # its job ran again and wrote it anew
    assert inspect(out).healthy


# --------------------------------------------------------------------------- the machine
def _is_root() -> bool:
    return hasattr(os, "geteuid") and os.geteuid() == 0


@contextlib.contextmanager
def tmpfs(where: Path, size: str, *, read_only: bool = False) -> Iterator[Path]:
    """A small tmpfs mounted at ``where`` (root only; the test is skipped without it)."""
    if not _is_root() or shutil.which("mount") is None:
        pytest.skip("mounting a small tmpfs needs root (a full or read-only disk of its own)")
    where.mkdir(parents=True, exist_ok=True)
    opts = f"size={size}" + (",ro" if read_only else "")
    res = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(where)], capture_output=True
    )
    if res.returncode != 0:
        pytest.skip(f"this machine cannot mount a tmpfs: {res.stderr.decode().strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)


def remount(where: Path, opts: str) -> None:
    subprocess.run(["mount", "-o", f"remount,{opts}", str(where)], check=True)


def test_a_folder_the_user_cannot_write_is_one_line_before_any_job(tmp_path, uninterrupted):
    if _is_root():  # root writes through permissions: a read-only file system instead
        ctx = tmpfs(tmp_path / "ro", "4m", read_only=True)
    else:
        (tmp_path / "ro").mkdir()
        (tmp_path / "ro").chmod(0o555)
        ctx = contextlib.nullcontext(tmp_path / "ro")
    with ctx as ro:
        out = ro / "smoke"
        res = run_smoke(out)
        assert res.returncode == EXIT_BAD_INPUT
        no_traceback(res)
        line = res.stderr.strip()
        assert "\n" not in line
        assert line.startswith(f"pathbench: error: {out}: cannot write here (")
        assert "Read-only file system" in line or "Permission denied" in line
        assert "--out" in line
        if _is_root():
            remount(ro, "rw")
        else:
            ro.chmod(0o755)
        assert run_campaign(load_campaign(SMOKE), out, workers=2).ran == 36
        pd.testing.assert_frame_equal(comparable(out), uninterrupted)


@pytest.mark.parametrize(
    "size, flush_s",
    [("1500k", "0.05"), ("1500k", None), ("8k", None)],
    ids=["some parts written", "before the first part", "before the manifest"],
)
def test_a_full_disk_stops_the_run_in_one_line_blames_no_job_and_a_rerun_finishes(
    tmp_path, uninterrupted, size, flush_s
):
    """Full while traces and parts are written; full before the first part (a part is
    written every 2 s); full while the run writes its first files."""
    with tmpfs(tmp_path / "small", size) as disk:
        out = disk / "smoke"
        res = run_smoke(out, env={"PATHBENCH_RECORDS_FLUSH_S": flush_s} if flush_s else None)
        assert res.returncode == EXIT_MACHINE, res.stderr
        no_traceback(res)
        line = res.stderr.strip().splitlines()[-1]
        assert line.startswith(f"pathbench: error: {out}/"), line
        assert "No space left on device (" in line and " free now)" in line
        assert " of 36 jobs are saved; fix that, then run the same command to resume" in line
        saved = int(line.split(" of 36 jobs are saved")[0].rsplit("; ", 1)[-1].split()[-1])
        states = pd.concat(pd.read_parquet(p) for p in _parts(out)) if _parts(out) else None
        if states is None:  # the disk filled before the first part
            assert saved == 0
        else:  # no job is blamed for the machine's error
            assert set(states["status"]) == {"ok"} and len(states) == saved
        assert not list(out.rglob(".*.tmp"))  # no half-written file left
        if size == "1500k":  # a report into the full disk: one line too
            rep = cli("report", out)
            assert rep.returncode in (EXIT_MACHINE, EXIT_BAD_INPUT), rep.stderr
            no_traceback(rep)
        remount(disk, "size=64m")  # space freed
        again = run_campaign(load_campaign(SMOKE), out, workers=2)
        assert (again.ran, again.skipped, again.exit_code) == (36 - saved, saved, 0)
        pd.testing.assert_frame_equal(comparable(out), uninterrupted)


MACHINE_CAMPAIGN = """
plugins: [{plugin}]
courses: [lane_change]
speeds_kmh: [20]
trackers:
  stanley: {{k: [1.0, 2.0, 3.0]}}
  logs_to_full_disk: {{}}
"""


@pytest.mark.parametrize("executor", ["serial", "process", "dask"])
def test_a_machine_error_in_a_job_stops_the_run_not_the_job(tmp_path, executor):
    """A job whose worker meets a disk error (here a plugin that logs to the kernel's
    ``/dev/full``: ENOSPC on every write) is not recorded ``failed``: the run stops with a
    located error from the worker that met it; the jobs done are kept."""
    f = tmp_path / "c.yaml"
    f.write_text(MACHINE_CAMPAIGN.format(plugin=PLUGIN))
    camp = load_campaign(f)
    with pytest.raises(MachineError) as err:
        run_campaign(camp, tmp_path / "out", executor=executor, workers=2)
    text = str(err.value)
    assert "No space left on device" in text and "jobs are saved" in text
    assert "running job" in text
    where = {"serial": "in this process", "process": "in worker ", "dask": "in Dask worker tcp://"}
    assert where[executor] in text, text
    df = pd.read_parquet(tmp_path / "out" / "metrics.parquet")
    assert "failed" not in set(df["status"].dropna())  # nobody blamed
    assert err.value.exit_code == EXIT_MACHINE


def test_the_cli_says_a_workers_machine_error_in_one_line(tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text(MACHINE_CAMPAIGN.format(plugin=PLUGIN))
    res = cli("run", f, "--out", tmp_path / "out", "-j", "2", "--quiet")
    assert res.returncode == EXIT_MACHINE
    no_traceback(res)
    assert res.stderr.strip().count("\n") == 0
    assert "pathbench: error: No space left on device, in worker " in res.stderr


def test_machine_fault_threads_do_not_leak(tmp_path):
    """After a stopped run the pool is gone: no worker process or thread outlives it."""
    before = threading.active_count()
    f = tmp_path / "c.yaml"
    f.write_text(MACHINE_CAMPAIGN.format(plugin=PLUGIN))
    with pytest.raises(MachineError):
        run_campaign(load_campaign(f), tmp_path / "out", workers=2)
    import multiprocessing as mp

    assert not mp.active_children()
    assert threading.active_count() <= before
    assert read_holder(tmp_path / "out") is None  # the lock is released


def test_a_report_on_a_full_disk_is_one_line(tmp_path, finished):
    with tmpfs(tmp_path / "small", "64m") as disk:
        out = disk / "smoke"
        shutil.copytree(finished, out)
        free = shutil.disk_usage(disk).free
        with open(disk / "filler", "wb") as f:  # the disk full but for 40 kB
            f.write(b"\0" * (free - 40_000))
        rep = cli("report", out)
        assert rep.returncode == EXIT_MACHINE, rep.stderr
        no_traceback(rep)
        line = rep.stderr.strip().splitlines()[-1]
        assert line.startswith(f"pathbench: error: {out}/report/"), line
        assert "No space left on device" in line


def _flip(path: Path, needle: bytes, bit: int) -> None:
    """Flip one bit of the last occurrence of ``needle`` in a file (its footer's copy)."""
    data = bytearray(path.read_bytes())
    at = data.rfind(needle)
    assert at > 0, needle
    data[at + 1] ^= 1 << bit
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("needle, bit", [(b"m:rms_cte", 5), (b"source", 7)],
                         ids=["a metric's name changed", "a name no longer UTF-8"])  # fmt: skip
def test_a_bit_flipped_in_a_parts_footer_is_found_and_set_aside(
    tmp_path, finished, uninterrupted, needle, bit
):
    """Parquet's page checksums do not cover the footer; the hash in a part's name does."""
    out = copy_of(finished, tmp_path)
    part = _parts(out)[1]
    _flip(part, needle, bit)
    held = int(part.stem.split("-")[3])
    st = inspect(out)
    assert [(d.path, d.problem) for d in st.damaged] == [
        (part, "its bytes do not match its name's hash")
    ]
    assert st.missing == held and sum(st.counts.values()) == 36 - held
    with pytest.warns(PathbenchWarning, match="its bytes do not match its name's hash"):
        again = run_campaign(load_campaign(SMOKE), out, workers=2)
    assert again.ran == held
    pd.testing.assert_frame_equal(comparable(out), uninterrupted)


def test_a_manifest_that_is_no_manifest_is_damage_not_a_traceback(
    tmp_path, finished, uninterrupted
):
    """``null``, a list, a string, ``{}`` (no campaign named) and cut-off JSON: each is listed
    as damaged, and the next run writes it anew and runs nothing again."""
    for i, text in enumerate(["null", "[]", '"x"', "{}", '{"campaign": 3']):
        out = copy_of(finished, tmp_path / str(i))
        (out / "manifest.json").write_text(text)
        if i == 0:  # as a user sees it once
            st = cli("status", out)
            assert st.returncode == 1 and f"damaged: {out / 'manifest.json'}" in st.stdout
            no_traceback(st)
        else:
            assert [d.path.name for d in inspect(out).damaged] == ["manifest.json"], text
        assert run_campaign(load_campaign(SMOKE), out, workers=2).ran == 0, text
        assert inspect(out).healthy
        pd.testing.assert_frame_equal(comparable(out), uninterrupted)


def test_status_says_what_a_deleted_trace_and_an_unfinished_run_mean(tmp_path, finished):
    out = copy_of(finished, tmp_path)
    trace = sorted((out / "traces").glob("*.parquet"))[0]
    trace.unlink()
    (out / "metrics.parquet").unlink()
    st = cli("status", out)
    assert st.returncode == 0, st.stdout
    assert "1 jobs kept a trace that is gone: the next run runs them again" in st.stdout
    assert "no metrics.parquet yet" in st.stdout
    rep = cli("report", out)
    assert rep.returncode == EXIT_BAD_INPUT and "no metrics.parquet yet" in rep.stderr
    assert f"pathbench run {SMOKE} --out {out}` finishes it" in rep.stderr
    again = run_campaign(load_campaign(SMOKE), out, workers=2)
    assert again.ran == 1 and trace.is_file()


def test_score_into_a_folder_a_run_writes_is_refused_before_it_scores(tmp_path, finished):
    out = copy_of(finished, tmp_path)
    drive = tmp_path / "drive.csv"
    drive.write_text("t,x,y,yaw\n" + "".join(f"{i * 0.1},{i * 0.5},0,0\n" for i in range(200)))
    holder = _hold_in_child(out, 60)
    try:
        res = cli("score", drive, "--course", "straight", "--speed-kmh", "18", "--results", out)
    finally:
        holder.kill()
        holder.wait()
    assert res.returncode == EXIT_BAD_INPUT
    assert res.stdout == ""  # nothing scored, then refused
    assert f"{out} is being written by another run: pid {holder.pid}" in res.stderr
