"""Equal-budget tuning: one optimiser, one budget, one objective for every tracker.

Each tracker declares its tunable gains and their search ranges once, in its ``Params``
field metadata (:func:`pathbench.core.config.tunable`), so the tuner holds no tracker-specific
code and a plugin tracker is tuned like a built-in one. The optimiser is SciPy's
``differential_evolution`` (DE/rand/1/bin, ``updating="deferred"``), chosen because it is
well kept, needs no extra dependency, is reproducible from one seed, and evaluates a whole
generation at once: its ``workers=`` map is the campaign engine, so every evaluation is a
batch of ordinary jobs with ids (run on the process pool or Dask, written atomically,
resumed after a kill without running a finished job twice).

The search ranges follow one rule for every built-in tracker: a factor 10 either side of the
default on a log scale (a gain whose default is 0 starts at 0 on a linear scale, or at 1e-3
on a log one), MPC's weights included (w_cte, w_psi 1–100, w_ddelta 5–500). Beyond that
box MPC's full-step Gauss–Newton SQP stops converging and most steps fall back to IPOPT
(measured at w_cte 476, w_psi 183, w_ddelta 0.18 on the 20 m circle at 35 km/h: 684
fall-backs in one run, 10× the run time, for an RMS cte within 0.2 % of a converged
neighbour's), so wider MPC ranges would cost time, not change the verdicts. A tuned gain at
an end of its range is flagged (:attr:`TuneResult.at_bound`).

The budget is exact and the same for every tracker: a population of ``population``
points (the tracker's own default gains and a seeded Latin hypercube of the search box,
so that no tracker ends worse than its default whatever the budget) and ``budget / population − 1``
generations, no early stop and no polishing, so each tracker gets exactly ``budget``
closed-loop evaluations of the training set whatever its number of gains.

Objective (:class:`Objective`, configurable in YAML), the same for every tracker::

    J = mean over scenarios s of  mean over the training runs r of s of
          ln max(accuracy_r, accuracy_floor) + comfort_weight · ln max(comfort_r, comfort_floor)

i.e. the log of the geometric mean of the RMS cross-track error, times the geometric
mean of the RMS steering rate to the power ``comfort_weight``. Logarithms make every run
count by its *relative* improvement, so a 35 km/h circle does not outweigh a 10 km/h
straight because its errors are larger; the floors (1 mm, 1 mrad/s) stop a run that is
already perfect from dominating. Tracking and recovery runs weigh the same whatever
their numbers. Any run that does not finish (diverged, failed, timed out) makes
``J = ∞``; the optimiser then sees :func:`penalty`, ``1000 + runs that did not finish −
the mean fraction of the course they covered``, so that an infeasible point still says
which way is better (fewer failures, then failures further along the course): with a
flat ``1000`` the trackers whose search boxes hold many diverging gains spent their equal
budget learning nothing (issue 29: 10 of 15 of PID's evaluations).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np

from pathbench.campaign.job import Job
from pathbench.campaign.schema import Campaign, axis_values, contestant
from pathbench.core.config import Bound, ParamError, build, tunable
from pathbench.core.errors import ConfigError
from pathbench.results.records import Record

#: what the optimiser sees for a point at which some run did not finish (plus :func:`penalty`)
PENALTY = 1000.0


def penalty(records: Sequence[Record | None]) -> float:
    """What the optimiser sees for a point some of whose runs did not finish: ``PENALTY``
    plus the number of those runs, less the mean fraction of the course they covered (in
    [0, 1], 0 for a run with no record), so fewer failures rank first and, among as many,
    the point whose failures got further.

    >>> from pathbench.results.records import Record
    >>> far = [Record("a", "ok"), Record("b", "diverged", metrics={"completion": 0.9})]
    >>> near = [Record("a", "ok"), Record("b", "diverged", metrics={"completion": 0.1})]
    >>> round(penalty(far), 3), round(penalty(near), 3), penalty([None, None])
    (1000.1, 1000.9, 1002.0)
    """
    bad = [r for r in records if r is None or r.status != "ok"]
    got = [
        min(max(float(r.metrics.get("completion", 0.0)), 0.0), 1.0)
        if r is not None and math.isfinite(float(r.metrics.get("completion", 0.0)))
        else 0.0
        for r in bad
    ]
    return PENALTY + len(bad) - (float(np.mean(got)) if got else 0.0)


@dataclass(frozen=True)
class Objective:
    """The tuning objective (see the module docstring)."""

    accuracy: str = field(
        default="rms_cte", metadata={"doc": "accuracy metric (lower is better)", "unit": ""}
    )
    comfort: str = field(
        default="rms_steer_rate", metadata={"doc": "comfort metric (lower is better)", "unit": ""}
    )
    comfort_weight: float = field(
        default=0.5, metadata={"doc": "exponent of the comfort term", "unit": "-"}
    )
    accuracy_floor: float = field(
        default=1e-3, metadata={"doc": "floor of the accuracy metric (in its unit)", "unit": "-"}
    )
    comfort_floor: float = field(
        default=1e-3, metadata={"doc": "floor of the comfort metric (in its unit)", "unit": "-"}
    )

    def __post_init__(self) -> None:
        from pathbench.sim.metrics import METRICS

        for name in ("accuracy", "comfort"):
            m = getattr(self, name)
            if m not in METRICS:
                from pathbench.core.registry import suggest

                hint = suggest(m, METRICS.names())
                raise ParamError(name, f"unknown metric '{m}'" + (f" ({hint})" if hint else ""))
        if not self.comfort_weight >= 0:
            raise ParamError("comfort_weight", f"must be >= 0, got {self.comfort_weight}")
        for name in ("accuracy_floor", "comfort_floor"):
            if not getattr(self, name) > 0:
                raise ParamError(name, f"must be > 0, got {getattr(self, name)}")

    def run_term(self, metrics: dict[str, float]) -> float:
        """One finished run's term of J."""
        a = max(float(metrics.get(self.accuracy, math.nan)), self.accuracy_floor)
        c = max(float(metrics.get(self.comfort, math.nan)), self.comfort_floor)
        if math.isnan(a) or math.isnan(c):
            return math.inf
        return math.log(a) + self.comfort_weight * math.log(c)

    def value(self, records: Sequence[Record | None]) -> tuple[float, int]:
        """(J, runs that did not finish) of one point's training runs (their records;
        None: a run with no record)."""
        bad = sum(1 for r in records if r is None or r.status != "ok")
        if bad or not records:
            return math.inf, bad or 1
        per: dict[str, list[float]] = {}
        for r in records:
            assert r is not None
            per.setdefault(r.axes.get("scenario", "tracking"), []).append(self.run_term(r.metrics))
        return float(np.mean([np.mean(v) for v in per.values()])), 0


@dataclass(frozen=True)
class TuneSettings:
    """How every tracker is tuned: the same optimiser, budget, seed and objective."""

    budget: int = field(
        default=40, metadata={"doc": "closed-loop evaluations per tracker", "unit": "-"}
    )
    population: int = field(default=8, metadata={"doc": "points per generation", "unit": "-"})
    seed: int = field(default=0, metadata={"doc": "seed of the optimiser", "unit": "-"})
    replicates: int = field(
        default=3,
        metadata={
            "doc": "tunings per tracker, with seeds seed, seed + 1, …: the tuned gains are "
            "the one with the lowest J, and a held-out winner must win with every one's",
            "unit": "-",
        },
    )
    mutation: tuple[float, ...] = field(
        default=(0.5, 1.0), metadata={"doc": "DE mutation (dither)", "unit": "-"}
    )
    recombination: float = field(
        default=0.7, metadata={"doc": "DE crossover probability", "unit": "-"}
    )

    def __post_init__(self) -> None:
        if self.replicates < 1:
            raise ParamError("replicates", f"must be >= 1, got {self.replicates}")
        if self.population < 5:
            raise ParamError("population", f"must be >= 5, got {self.population}")
        if self.budget < self.population or self.budget % self.population:
            raise ParamError(
                "budget",
                f"must be a whole number of generations of "
                f"{self.population} points, got {self.budget}",
            )

    @property
    def generations(self) -> int:
        """Generations after the initial population."""
        return self.budget // self.population - 1


@dataclass
class Evaluation:
    """One evaluated point: its gains, J, and the runs that did not finish."""

    index: int
    generation: int
    gains: dict[str, float]
    objective: float
    failed: int
    runs: int


@dataclass(frozen=True)
class Generation:
    """What a tuning reports after each generation (``on_generation``)."""

    tracker: str
    #: 0 for the initial population
    index: int
    #: generations after the initial one (:attr:`TuneSettings.generations`)
    generations: int
    #: evaluations done so far, of ``budget``
    evaluations: int
    budget: int
    #: wall time since this tracker's tuning started [s]
    elapsed_s: float
    #: the lowest J so far
    best: float


@dataclass
class TuneResult:
    """The outcome of tuning one tracker."""

    tracker: str
    bounds: list[Bound]
    evaluations: list[Evaluation]
    wall_s: float = 0.0
    #: the optimiser's seed
    seed: int = 0

    @property
    def best(self) -> Evaluation:
        """The evaluation with the lowest J (the first of equals)."""
        return min(self.evaluations, key=lambda e: (e.objective, e.index))

    @property
    def at_bound(self) -> dict[str, str]:
        """Tuned gains lying at an end of their search range (``{gain: low|high}``)."""
        out = {}
        for b in self.bounds:
            side = b.at_bound(self.best.gains[b.name])
            if side:
                out[b.name] = side
        return out


def bounds_of(tracker: str) -> list[Bound]:
    """The declared search ranges of a registered tracker's gains.

    Raises
    ------
    ConfigError
        The tracker declares none (name it in a ``tune`` field metadata).
    """
    from pathbench.control.trackers import TRACKERS

    cls = TRACKERS.get(tracker)
    bounds = tunable(cls.Params)
    if not bounds:
        raise ConfigError(
            f"tracker '{tracker}' declares no tunable gains",
            hint='give a Params field metadata={"tune": (low, high, "log")}',
        )
    return bounds


def with_params(jobs: Sequence[Job], tracker: str, values: dict[str, Any]) -> list[Job]:
    """``jobs`` (of ``tracker``, a registered name or a campaign's variant label) with the
    tracker parameters replaced by ``values`` on top of each job's own (validated by the
    tracker's ``Params``): each job's run with new parameters, written by
    :meth:`~pathbench.sim.runspec.RunSpec.to_job_spec` like every run."""
    out: dict[str, Job] = {}  # jobs that differed only in the replaced values collapse
    for j in jobs:
        run = j.run_spec()
        base = dataclasses.asdict(run.tracker_params)
        params = build(type(run.tracker_params), {**base, **values}, prefix=tracker)
        spec = dataclasses.replace(run, tracker_params=params).to_job_spec()
        full = spec["tracker"]["params"]
        axes = {**j.axes, **{f"tracker.{k}": v for k, v in full.items()}}
        job = Job(spec=spec, axes=axes)
        out.setdefault(job.job_id, job)
    return list(out.values())


def as_campaign(base: Campaign, name: str, jobs: Sequence[Job]) -> Campaign:
    """A campaign of exactly ``jobs`` (duplicates dropped), with ``base``'s settings."""
    seen: dict[str, Job] = {}
    for j in jobs:
        seen.setdefault(j.job_id, j)
    uniq = tuple(seen.values())
    return dataclasses.replace(base, name=name, jobs=uniq, axes=axis_values(uniq), duplicates=0)


def _defaults(job: Job, bounds: list[Bound]) -> dict[str, float]:
    """The tracker's own parameters in a training job (its defaults, or the campaign's)."""
    return {b.name: float(job.spec["tracker"]["params"][b.name]) for b in bounds}


def initial_population(
    bounds: list[Bound], settings: TuneSettings, start: dict[str, float]
) -> np.ndarray:
    """The first generation, in search coordinates: the tracker's starting gains ``start``
    (its defaults) and a seeded Latin hypercube of ``population − 1`` points. Every tracker
    starts from its own documented gains, so tuning never ends worse than the default;
    where a default lies outside the declared range it is clipped to it."""
    from scipy.stats import qmc

    lo = np.array([b.unit_bounds[0] for b in bounds])
    hi = np.array([b.unit_bounds[1] for b in bounds])
    first = np.array(
        [
            min(max(b.to_unit(max(start[b.name], b.low)), a), z)
            for b, a, z in zip(bounds, lo, hi, strict=True)
        ]
    )
    rest = qmc.LatinHypercube(d=len(bounds), rng=settings.seed).random(settings.population - 1)
    return np.vstack([first, lo + rest * (hi - lo)])


@contextlib.contextmanager
def one_pool(run_kwargs: dict[str, Any], plugins: Any) -> Iterator[dict[str, Any]]:
    """The run arguments with one process pool for every generation (``executor: process``
    and no pool given: forked once, after this process has compiled the kernels)."""
    if run_kwargs.get("executor", "process") != "process" or run_kwargs.get("pool") is not None:
        yield run_kwargs
        return
    import os

    from pathbench.execution.pool import ProcessPool
    from pathbench.sim.loop import compile_kernels

    compile_kernels(laws=True)  # the workers fork with them
    with ProcessPool(run_kwargs.get("workers") or os.cpu_count() or 1, plugins) as pool:
        yield {**run_kwargs, "pool": pool}


def tune_tracker(
    base: Campaign,
    tracker: str,
    settings: TuneSettings,
    objective: Objective,
    out: FsPath,
    run_kwargs: dict[str, Any],
    on_generation: Callable[[Generation], None] | None = None,
) -> TuneResult:
    """Tune ``tracker`` on the jobs of ``base`` that use it (the training set).

    Every point is evaluated on all of them; the runs are written to ``out`` (a results
    folder, records without traces) and reused on a rerun. ``on_generation`` is told
    after each generation (a :class:`Generation`).
    """
    from scipy.optimize import differential_evolution

    from pathbench.execution.runner import run_campaign

    train = [j for j in base.jobs if contestant(j) == tracker]
    if not train:
        raise ConfigError(f"no training job uses tracker '{tracker}'")
    bounds = bounds_of(train[0].spec["tracker"]["name"])
    result = TuneResult(tracker, bounds, [], seed=settings.seed)
    t0 = time.perf_counter()
    lo = np.array([b.unit_bounds[0] for b in bounds])
    hi = np.array([b.unit_bounds[1] for b in bounds])
    init = initial_population(bounds, settings, _defaults(train[0], bounds))
    shared = dict(run_kwargs)

    def batch(_func: Any, xs: Any) -> list[float]:
        points = [{b.name: b.from_unit(u) for b, u in zip(bounds, x, strict=True)} for x in xs]
        per_point = [with_params(train, tracker, p) for p in points]
        gen = len(result.evaluations) // settings.population
        camp = as_campaign(
            base, f"{base.name}-{tracker}-g{gen}", [j for js in per_point for j in js]
        )
        run_campaign(camp, out, force=True, keep_traces=False, **shared)
        from pathbench.results.store import ResultsDir

        res = ResultsDir(out)
        energies = []
        for p, js in zip(points, per_point, strict=True):
            recs = [res.record(j.job_id) for j in js]
            j_val, bad = objective.value(recs)
            result.evaluations.append(
                Evaluation(len(result.evaluations), gen, p, j_val, bad, len(js))
            )
            energies.append(j_val if math.isfinite(j_val) else penalty(recs))
        if on_generation:
            on_generation(
                Generation(
                    tracker,
                    gen,
                    settings.generations,
                    len(result.evaluations),
                    settings.budget,
                    time.perf_counter() - t0,
                    result.best.objective,
                )
            )
        return energies

    with one_pool(run_kwargs, base.plugins) as kw:
        shared.update(kw)  # what batch runs with: the pool of every generation
        differential_evolution(
            lambda x: math.nan,  # never called: the batch map evaluates every point
            list(zip(lo, hi, strict=True)),
            init=init,
            maxiter=settings.generations,
            tol=0.0,
            atol=-1.0,  # never "converged": the whole budget is spent
            polish=False,
            updating="deferred",
            workers=batch,
            mutation=settings.mutation,
            recombination=settings.recombination,
            rng=settings.seed,
        )
    result.wall_s = time.perf_counter() - t0
    return result


def write_tuning(dest: FsPath, tuned: dict[str, list[TuneResult]]) -> None:
    """``tune.parquet``: every evaluation of every tracker's every replicate (column
    ``seed``: the optimiser's)."""
    import json

    import pyarrow as pa

    from pathbench.core import jsonio
    from pathbench.results.files import table, write_parquet

    names = ("tracker", "seed", "evaluation", "generation", "objective", "failed", "runs", "gains")
    rows: dict[str, list[Any]] = {k: [] for k in names}
    for trk, r in ((t, r) for t, reps in tuned.items() for r in reps):
        for e in r.evaluations:
            rows["tracker"].append(trk)
            rows["seed"].append(r.seed)
            rows["evaluation"].append(e.index)
            rows["generation"].append(e.generation)
            rows["objective"].append(e.objective)
            rows["failed"].append(e.failed)
            rows["runs"].append(e.runs)
            rows["gains"].append(jsonio.dumps(e.gains))
    gain_cols = sorted({b.name for reps in tuned.values() for r in reps for b in r.bounds})
    arrays = {k: pa.array(v) for k, v in rows.items()}
    for g in gain_cols:
        arrays[f"tracker.{g}"] = pa.array(
            [json.loads(s).get(g, math.nan) for s in rows["gains"]], pa.float64()
        )
    write_parquet(
        dest / "tune.parquet",
        table(
            arrays,
            {"objective": "ln(m (rad/s)^w)"},
            {
                "objective": "J: mean over scenarios of the mean log score of the training runs "
                "(inf if any did not finish)",
                "failed": "training runs of the point that did not finish",
                "gains": "the point, as JSON",
            },
        ),
    )


def tune_budget(
    base: Campaign,
    tracker: str,
    settings: TuneSettings,
    objective: Objective | None = None,
    out: str | FsPath | None = None,
    on_generation: Callable[[Generation], None] | None = None,
    **run_kwargs: Any,
) -> tuple[TuneResult, FsPath]:
    """``pathbench tune --budget``: tune ``tracker`` on the courses, speeds and settings of
    ``base`` (its runs of that tracker; swept gains collapse) with the equal-budget
    optimiser; writes ``tune.parquet`` and the evaluation records into ``out`` (default
    ``results/<name>-tune-<tracker>``); ``on_generation`` as in :func:`tune_tracker`."""
    dest = FsPath(out) if out else FsPath("results") / f"{base.name}-tune-{tracker}"
    res = tune_tracker(
        base,
        tracker,
        settings,
        objective or Objective(),
        dest,
        {**run_kwargs, "progress": None},
        on_generation,
    )
    write_tuning(dest, {tracker: [res]})
    return res, dest
