"""Running a study (:mod:`pathbench.studies.study`): tune every tracker with every
replicate's seed, run the tuned gains on every block, start and plant variant, then the
held-out test with every replicate's gains and under every condition
(:mod:`pathbench.studies.conditions`). Every stage resumes."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any, Protocol

from pathbench.campaign.job import Job
from pathbench.campaign.schema import Campaign, contestant
from pathbench.execution.runner import Progress, run_campaign
from pathbench.studies.conditions import run_extra_stages
from pathbench.studies.optimiser import (
    Generation,
    TuneResult,
    as_campaign,
    tune_tracker,
    write_tuning,
)
from pathbench.studies.study import Study


@dataclass
class StudyResult:
    """What a study did: the tuning of each tracker (``tuned``: the replicate with the
    lowest J; ``replicates``: every one, by seed) and the evaluation folder."""

    out: FsPath
    tuned: dict[str, TuneResult]
    replicates: dict[str, list[TuneResult]] = field(default_factory=dict)
    evaluation: Any = None
    wall_s: float = 0.0
    stages: dict[str, float] = field(default_factory=dict)


class StudyProgress(Progress, Protocol):
    """What :func:`run_study` reports its evaluation stage to: a campaign's progress, told
    first how many of the jobs already done it took from the study's own tuning."""

    def reused(self, n: int, source: str) -> None: ...


def run_study(
    study: Study,
    out: str | FsPath | None = None,
    *,
    progress: StudyProgress | None = None,
    on_stage: Callable[[str], None] | None = None,
    on_generation: Callable[[Generation], None] | None = None,
    **run_kwargs: Any,
) -> StudyResult:
    """Tune every tracker on the training set (equal budgets), then run the tuned gains on
    train and test, nominal and perturbed (see the module docstring).

    ``on_stage`` is told each stage in words, ``on_generation`` each generation of a
    tuning (:class:`~pathbench.studies.optimiser.Generation`), ``progress`` the evaluation stage's
    jobs (after :meth:`StudyProgress.reused`: the records copied from the tuning)."""
    from pathbench.results.store import ResultsDir

    dest = FsPath(out) if out else FsPath("results") / study.name
    wait, on_wait = run_kwargs.pop("wait", False), run_kwargs.pop("on_wait", None)
    with ResultsDir(dest).writing(wait=wait, on_wait=on_wait):  # one study at a time
        return _run_study(study, dest, progress, on_stage, on_generation, run_kwargs)


def _run_study(
    study: Study,
    dest: FsPath,
    progress: StudyProgress | None,
    on_stage: Callable[[str], None] | None,
    on_generation: Callable[[Generation], None] | None,
    run_kwargs: dict[str, Any],
) -> StudyResult:
    """:func:`run_study` in its locked folder."""
    t0 = time.perf_counter()
    result = StudyResult(dest, {})
    train = study.campaign(study.train)
    with _shared_cluster(run_kwargs, train.plugins) as kwargs:
        for trk in study.trackers:
            reps = result.replicates.setdefault(trk, [])
            for k in range(study.tuning.replicates):
                settings = dataclasses.replace(study.tuning, seed=study.tuning.seed + k)
                if on_stage:
                    n = study.tuning.replicates
                    rep = f" (replicate {k + 1} of {n}, seed {settings.seed})" if n > 1 else ""
                    on_stage(
                        f"tuning {trk}{rep}: {study.tuning.budget} evaluations of "
                        f"{sum(1 for j in train.jobs if contestant(j) == trk)} training runs"
                    )
                t1 = time.perf_counter()
                reps.append(
                    tune_tracker(
                        train,
                        trk,
                        settings,
                        study.objective,
                        dest / "tune" / (trk if k == 0 else f"{trk}.seed{settings.seed}"),
                        {**kwargs, "progress": None},
                        on_generation,
                    )
                )
                result.stages[f"tune {trk}" + (f" seed {settings.seed}" if k else "")] = (
                    time.perf_counter() - t1
                )
            result.tuned[trk] = min(reps, key=lambda r: (r.best.objective, r.seed))
        write_tuning(dest, result.replicates)
        evaluation = evaluation_campaign(study, {t: r.best.gains for t, r in result.tuned.items()})
        reused = _reuse_tuning_runs(dest, evaluation)
        if on_stage:
            on_stage(
                f"evaluating the tuned gains: {len(evaluation)} runs (train and test, "
                f"{len(study.variants)} plant variants; {reused} nominal training runs "
                "taken from the tuning)"
            )
        if progress is not None and reused:
            progress.reused(reused, "this study's tuning")
        t1 = time.perf_counter()
        result.evaluation = run_campaign(evaluation, dest, force=True, progress=progress, **kwargs)
        result.stages["evaluate"] = time.perf_counter() - t1
        result.stages.update(
            run_extra_stages(
                study,
                dest,
                {t: r.best.gains for t, r in result.tuned.items()},
                {t: [r.best.gains for r in reps] for t, reps in result.replicates.items()},
                lambda camp, folder: run_campaign(camp, folder, force=True, **kwargs),
                on_stage,
            )
        )
    result.wall_s = time.perf_counter() - t0
    from pathbench.studies.summary import write_summary

    write_summary(dest, study, result)
    return result


def _reuse_tuning_runs(dest: FsPath, evaluation: Campaign) -> int:
    """Copy into ``dest`` the records of evaluation jobs the tuning already ran (the tuned
    point on the nominal training set: same job ids), so no job runs twice. They have no
    trace (tuning keeps none); the report's figures use the other runs."""
    from pathbench.results.store import ResultsDir

    res = ResultsDir(dest)
    ids = [j.job_id for j in evaluation.jobs]
    return sum(
        res.adopt(ResultsDir(p), ids) for p in sorted((dest / "tune").glob("*")) if p.is_dir()
    )


def evaluation_campaign(study: Study, gains: dict[str, dict[str, float]]) -> Campaign:
    """Every tracker at its tuned ``gains`` on every block, start and plant variant."""
    from pathbench.studies.optimiser import with_params

    jobs: list[Job] = []
    first = None
    for variant in study.variants:
        camp = study.campaign(list(study.blocks), variant)
        first = first or camp
        for trk, g in gains.items():
            jobs += with_params([j for j in camp.jobs if contestant(j) == trk], trk, g)
    assert first is not None
    return as_campaign(first, study.name, jobs)


class _shared_cluster:
    """One set of workers for every stage and generation of a study (instead of one per
    generation): with ``executor: process`` (the default) a process pool, forked once after
    this process has compiled the simulator's kernels; with ``dask`` and no address a local
    cluster; otherwise the run arguments as they are."""

    def __init__(self, kwargs: dict[str, Any], plugins: Any = ()) -> None:
        self.kwargs = dict(kwargs)
        self.plugins = plugins
        self._ctx: Any = None

    def __enter__(self) -> dict[str, Any]:
        if self.kwargs.get("executor", "process") == "process" and "pool" not in self.kwargs:
            import os

            from pathbench.execution.pool import ProcessPool
            from pathbench.sim.loop import compile_kernels

            compile_kernels(laws=True)  # the workers fork with them
            self._ctx = ProcessPool(self.kwargs.get("workers") or os.cpu_count() or 1, self.plugins)
            self.kwargs["pool"] = self._ctx.__enter__()
        elif self.kwargs.get("executor") == "dask" and not self.kwargs.get("address"):
            import os

            from pathbench.execution.dask import dask_client

            self._ctx = dask_client(None, self.kwargs.get("workers") or os.cpu_count() or 1)
            client = self._ctx.__enter__()
            self.kwargs["address"] = client.scheduler.address
        return self.kwargs

    def __exit__(self, *exc: object) -> None:
        if self._ctx is not None:
            self._ctx.__exit__(*exc)
