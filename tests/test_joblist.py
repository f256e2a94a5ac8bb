"""A campaign's jobs built on demand (joblist.py) and metrics.parquet written in slices
(metrics_file.py): the same jobs, ids, order and table as building everything at once."""

from __future__ import annotations

import itertools
import tracemalloc

import pandas as pd
import pyarrow.parquet as pq
import pytest

from pathbench.campaign.job import Job
from pathbench.campaign.joblist import JobList, JobQueue, Subset, build_job, job_ids
from pathbench.campaign.schema import loads_campaign
from pathbench.execution.runner import run_campaign
from pathbench.results import metrics_file
from pathbench.results.store import ResultsDir
from pathbench.sim.runspec import spec_id

SWEEP = """
name: lazy
courses: [straight, circle]
speeds_kmh: [10, 20]
trackers:
  stanley: {k: [1.0, 2.0, 3.0], k_yaw: [0.0, 0.1]}
  pure_pursuit: {}
seeds: 3
"""


def _eager(camp) -> list[Job]:
    """The jobs as the product of the groups, built at once (the reference)."""
    groups, sizes = camp.jobs._groups, camp.jobs._sizes
    out, seen = [], set()
    for picks in itertools.product(*[range(n) for n in sizes]):
        fields, axes = {}, {}
        for g, i in zip(groups, picks, strict=True):
            ax, part = g[i]
            axes.update(ax)
            fields.update(part)
        job = build_job(fields, axes)
        if spec_id(job.spec) not in seen:
            seen.add(spec_id(job.spec))
            out.append(job)
    return out


def test_a_job_list_is_the_product_of_its_groups_built_on_demand():
    camp = loads_campaign(SWEEP)
    jobs = camp.jobs
    assert isinstance(jobs, JobList)
    # 2 courses × 2 speeds × (6 Stanley + 1 pure pursuit); 3 seeds collapse (no noise)
    assert len(jobs) == 28 and camp.duplicates == 56
    ref = _eager(camp)
    assert [j.job_id for j in ref] == list(jobs.ids) == [j.job_id for j in jobs]
    assert [j.spec for j in ref] == [j.spec for j in jobs]
    assert [j.axes for j in ref] == [j.axes for j in jobs]
    # each job's id is the digest of its spec (the cached id is the right one)
    assert all(j.job_id == spec_id(j.spec) for j in jobs)
    assert jobs[-1].spec == ref[-1].spec and jobs[5].axes == ref[5].axes
    assert [j.job_id for j in jobs[3:9:2]] == [j.job_id for j in ref[3:9:2]]
    with pytest.raises(IndexError):
        jobs[28]
    # the axes come out in order of appearance, as from the built jobs
    assert camp.axes["tracker.k"] == (1.0, 2.0, 3.0, 0.3)  # pure pursuit's default k [s]
    assert camp.axes["course"] == ("straight", "circle")


def test_a_sweep_of_many_gains_holds_no_built_job():
    text = """
name: big
courses: [straight]
speeds_kmh: [35]
trackers: {stanley: {k: {linspace: [0.5, 5.0, 5000]}}}
"""
    loads_campaign(text.replace("5000", "10"))  # imports and caches first
    tracemalloc.start()
    camp = loads_campaign(text)
    held, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert len(camp.jobs) == 5000
    # id (61 B), its tuple slot, product index, the axis value: ~150 B a job, where a
    # built job (spec and coordinates as dicts) holds ~1.4 kB
    assert held / 5000 < 300, held / 5000
    assert camp.jobs[4321].axes["tracker.k"] == pytest.approx(0.5 + 4321 * 4.5 / 4999)


def test_subsets_and_the_queue_keep_their_order_and_ids():
    jobs = loads_campaign(SWEEP).jobs
    view = Subset(jobs, [5, 0, 27])
    assert list(view.ids) == [jobs.ids[5], jobs.ids[0], jobs.ids[27]]
    assert [j.job_id for j in view] == list(view.ids)
    assert list(job_ids(view)) == list(view.ids)
    q = JobQueue(view)
    first = q.popleft()
    assert len(q) == 2 and first.job_id == jobs.ids[5]
    q.extendleft([first])  # a dead worker's chunk goes back to the front
    assert [q.popleft().job_id for _ in range(3)] == list(view.ids)
    assert len(q) == 0


def test_metrics_written_in_slices_equal_one_table(tmp_path, monkeypatch):
    camp = loads_campaign(SWEEP.replace("speeds_kmh: [10, 20]", "speeds_kmh: [20]"))
    out = tmp_path / "r"
    run_campaign(camp, out, executor="serial", traces=None)
    whole = pd.read_parquet(out / "metrics.parquet")
    monkeypatch.setattr(metrics_file, "BATCH", 3)
    res = ResultsDir(out)
    assert res.write_metrics(camp.jobs, camp.units, axes=camp.axes) == len(camp.jobs)
    sliced = pd.read_parquet(out / "metrics.parquet")
    assert pq.ParquetFile(out / "metrics.parquet").num_row_groups == 5  # 14 jobs, 3 a slice
    pd.testing.assert_frame_equal(whole, sliced)
    assert list(sliced["id"]) == list(camp.jobs.ids)
    # the axes read from the jobs when not given: the same table
    res.write_metrics(camp.jobs, camp.units)
    pd.testing.assert_frame_equal(whole, pd.read_parquet(out / "metrics.parquet"))
    assert pq.read_schema(out / "metrics.parquet").field("rms_cte").metadata[b"unit"] == b"m"
    assert dict(res.status_counts(camp.jobs.ids)) == {"ok": 14}
    assert dict(res.status_counts(camp.jobs.ids[:4])) == {"ok": 4}
