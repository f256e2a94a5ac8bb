"""The jobs of a campaign, expanded on demand.

A campaign is the product of its groups (courses × speeds × each component's variants ×
vehicles × settings × estimators × road × seeds); a group is a sequence of entries
``(axes, fragment)``: a fragment is some typed fields of a
:class:`~pathbench.sim.runspec.RunSpec` (``{"course": Course}``,
``{"tracker": "stanley", "tracker_params": Stanley.Params(…)}``, ``{"sim": SimSettings}``,
…). A job's fragments merge into its RunSpec, which checks the rules between the parts,
and :meth:`~pathbench.sim.runspec.RunSpec.to_job_spec` writes its spec: the one
serializer of a run, so a campaign's job and the same run built by hand agree.
:class:`JobList` keeps the groups, the product index of every job
it keeps (duplicates collapsed) and the job's id — under 300 bytes a job
(tests/test_joblist.py), where the built job (its spec and coordinates as dicts) holds
~1.4 kB — and builds a job again when it is asked for (tens of µs). A component's gain
sweep is itself a lazy group (:class:`Variants`), so a sweep of 10⁵ gains holds no 10⁵
parameter sets either. The jobs come out in the order of :func:`itertools.product` over
the groups (the first group outermost).

:func:`expand` makes the list; every job is built (and checked) once on the way, so a bad
combination is refused when the campaign is loaded, not when it runs.
"""

from __future__ import annotations

import math
from array import array
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any, TypeVar, overload

from pathbench.campaign.job import Job
from pathbench.core.errors import ConfigError
from pathbench.sim.runspec import RunSpec, spec_id
from pathbench.sim.settings import scenario_of

Entry = tuple[dict[str, Any], dict[str, Any]]  # (axes, RunSpec fields) of a group's entry
T = TypeVar("T")


class _Built(Sequence[T]):
    """A sequence whose items are built when asked for (:meth:`_at`), slices as lists."""

    def _at(self, i: int) -> T:
        raise NotImplementedError

    @overload
    def __getitem__(self, i: int) -> T: ...
    @overload
    def __getitem__(self, i: slice) -> list[T]: ...
    def __getitem__(self, i: int | slice) -> T | list[T]:
        if isinstance(i, slice):
            return [self._at(j) for j in range(*i.indices(len(self)))]
        return self._at(_position(i, len(self)))


class Variants(_Built[Entry]):
    """Every combination of a component entry's swept parameters, built on demand.

    Parameters
    ----------
    make
        ``make(combo)``: the entry of one combination ``{parameter: value}``.
    axes
        ``[(parameter, values), …]``, the first outermost.
    """

    def __init__(
        self, make: Callable[[dict[str, Any]], Entry], axes: list[tuple[str, list[Any]]]
    ) -> None:
        self._make = make
        self._axes = axes
        self._n = math.prod(len(v) for _, v in axes)
        self._last: tuple[int, Entry] | None = None  # the jobs next to each other share it

    def __len__(self) -> int:
        return self._n

    def _at(self, i: int) -> Entry:
        if self._last is not None and self._last[0] == i:
            return self._last[1]
        combo: dict[str, Any] = {}
        rest = i
        for key, values in reversed(self._axes):
            rest, r = divmod(rest, len(values))
            combo[key] = values[r]
        entry = self._make({k: combo[k] for k, _ in self._axes})
        self._last = (i, entry)
        return entry


class Chain(_Built[Entry]):
    """Groups one after the other, as one group (a section's entries)."""

    def __init__(self, parts: list[Sequence[Entry]]) -> None:
        self._parts = parts
        self._starts = [0]
        for p in parts:
            self._starts.append(self._starts[-1] + len(p))

    def __len__(self) -> int:
        return self._starts[-1]

    def _at(self, i: int) -> Entry:
        for part, start, end in zip(self._parts, self._starts, self._starts[1:], strict=False):
            if i < end:
                return part[i - start]
        raise IndexError(i)  # pragma: no cover (i < len is checked)


def build_job(fields: dict[str, Any], axes: dict[str, Any]) -> Job:
    """The job of merged fragments: their :class:`~pathbench.sim.runspec.RunSpec` (which
    raises :class:`~pathbench.core.errors.ConfigError` on a rule between the parts) and its
    spec. The axes follow the spec: the seed a run without random numbers collapses onto
    (0), and the scenario its start makes."""
    spec = RunSpec(**fields).to_job_spec()
    sim = spec["sim"]
    axes["seed"] = spec["seed"]
    axes["scenario"] = scenario_of(sim["initial_offset"], sim["initial_heading"])
    return Job(spec=spec, axes=axes)


class JobList(_Built[Job]):
    """The jobs of a campaign (see the module docstring); made by :func:`expand`.

    Attributes
    ----------
    ids : tuple of str
        Every job's id, in order (no job is built to read them).
    """

    def __init__(self, groups: list[Sequence[Entry]], index: array, ids: tuple[str, ...]) -> None:
        self._groups = groups
        self._sizes = [len(g) for g in groups]
        self._index = index
        self.ids = ids

    def __len__(self) -> int:
        return len(self.ids)

    def _at(self, i: int) -> Job:
        job = build_job(*_merge(self._groups, self._sizes, self._index[i]))
        object.__setattr__(job, "_id", self.ids[i])  # known: no digest again
        return job

    def __iter__(self) -> Iterator[Job]:
        for i in range(len(self)):
            yield self._at(i)

    def __repr__(self) -> str:
        return f"JobList({len(self)} jobs)"


class Subset(_Built[Job]):
    """Some jobs of a sequence, in a given order (the jobs left to run), built on demand."""

    def __init__(self, jobs: Sequence[Job], positions: Sequence[int]) -> None:
        self._jobs = jobs
        self._pos = positions
        every = job_ids(jobs)
        self.ids = tuple(every[p] for p in positions)

    def __len__(self) -> int:
        return len(self._pos)

    def _at(self, i: int) -> Job:
        return self._jobs[self._pos[i]]


class JobQueue:
    """Jobs to send: those put back (a dead or hung worker's chunk) first, then the rest of
    ``jobs`` in order, taken one at a time (a lazy sequence is never built whole)."""

    def __init__(self, jobs: Sequence[Job]) -> None:
        self._back: deque[Job] = deque()
        self._jobs = jobs
        self._next = 0

    def __len__(self) -> int:
        return len(self._back) + len(self._jobs) - self._next

    def popleft(self) -> Job:
        if self._back:
            return self._back.popleft()
        job = self._jobs[self._next]
        self._next += 1
        return job

    def extendleft(self, jobs: Iterable[Job]) -> None:
        self._back.extendleft(jobs)


def job_ids(jobs: Sequence[Job]) -> Sequence[str]:
    """The ids of ``jobs`` in order (without building the jobs of a lazy sequence)."""
    ids = getattr(jobs, "ids", None)
    return ids if ids is not None else [j.job_id for j in jobs]


def expand(
    groups: list[Sequence[Entry]],
    locate: Callable[[ConfigError, dict[str, Any]], ConfigError] = lambda exc, _: exc,
) -> tuple[JobList, int, dict[str, tuple[Any, ...]]]:
    """The product of ``groups`` as a :class:`JobList`, each job built once (so a bad
    combination is refused here: ``locate(error, fields)`` gives the error raised, placed
    in the campaign's file) and duplicates collapsed.

    Returns
    -------
    jobs, duplicates, axes
        The list, the number of jobs collapsed onto an earlier one, and the distinct values
        of every axis in order of appearance (:attr:`Campaign.axes`).
    """
    sizes = [len(g) for g in groups]
    index = array("q")
    ids: list[str] = []
    seen: set[str] = set()
    values = AxisValues()
    dup = 0
    for k in range(math.prod(sizes)):
        fields, axes = _merge(groups, sizes, k)
        try:
            job = build_job(fields, axes)
        except ConfigError as exc:
            raise locate(exc, fields) from None
        jid = spec_id(job.spec)
        if jid in seen:
            dup += 1
            continue
        seen.add(jid)
        index.append(k)
        ids.append(jid)
        values.add(job.axes)
    return JobList(groups, index, tuple(ids)), dup, values.result()


class AxisValues:
    """The distinct values of every axis, in order of appearance (hashable values in a
    dict, the few unhashable ones — a list of points — by comparison)."""

    def __init__(self) -> None:
        self._seen: dict[str, dict[Any, None]] = {}
        self._odd: dict[str, list[Any]] = {}

    def add(self, axes: dict[str, Any]) -> None:
        for k, v in axes.items():
            vals = self._seen.setdefault(k, {})
            try:
                vals[v] = None
            except TypeError:
                more = self._odd.setdefault(k, [])
                if v not in more:
                    more.append(v)

    def result(self) -> dict[str, tuple[Any, ...]]:
        return {k: (*vals, *self._odd.get(k, ())) for k, vals in self._seen.items()}


def _merge(groups: list[Sequence[Entry]], sizes: list[int], k: int) -> tuple[dict, dict]:
    """RunSpec fields and axes of product index ``k`` (the last group varies fastest)."""
    picks = []
    for g, n in zip(reversed(groups), reversed(sizes), strict=True):
        k, r = divmod(k, n)
        picks.append(g[r])
    fields: dict[str, Any] = {}
    axes: dict[str, Any] = {}
    for ax, part in reversed(picks):
        axes.update(ax)
        fields.update(part)
    return fields, axes


def _position(i: int, n: int) -> int:
    if i < 0:
        i += n
    if not 0 <= i < n:
        raise IndexError(i)
    return i
