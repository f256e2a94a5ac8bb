"""Which jobs of a campaign a run runs, and in which order: ``--only``, resume (a record made
by this code is kept), ``--rerun-failed``, a kept trace that is gone, longest first."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from typing import Any

from pathbench.campaign.job import Job
from pathbench.campaign.joblist import Subset, job_ids
from pathbench.campaign.schema import Campaign
from pathbench.core.errors import ConfigError
from pathbench.results.store import ResultsDir


def parse_only(items: Sequence[str] | None) -> dict[str, list[str]]:
    """``["tracker=stanley", "course=circle"]`` → ``{"tracker": ["stanley"], ...}``."""
    out: dict[str, list[str]] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"expected AXIS=VALUE, got {item!r}", key="--only")
        out.setdefault(key.strip(), []).append(value.strip())
    return out


def _value_matches(value: Any, want: str) -> bool:
    """An axis value matches ``--only`` text equal to it as text or as a number."""
    if value is None:
        return False
    if str(value) == want:
        return True
    try:
        return float(value) == float(want)
    except (TypeError, ValueError):
        return False


def matches(job: Job, only: dict[str, list[str]]) -> bool:
    return all(
        any(_value_matches(job.axes.get(key), want) for want in values)
        for key, values in only.items()
    )


def check_only(campaign: Campaign, only: dict[str, list[str]]) -> None:
    """Refuse an ``--only`` axis the campaign lacks, or a value no job has on that axis.

    Raises
    ------
    ConfigError
        Naming the axis or value, with a did-you-mean from the campaign's axes or values.
    """
    from pathbench.core.registry import suggest

    for key, wanted in only.items():
        if key not in campaign.axes:
            raise ConfigError(
                f"no axis '{key}' in this campaign",
                key="--only",
                hint=suggest(key, list(campaign.axes)),
            )
        values = campaign.axes[key]
        for want in wanted:
            if not any(_value_matches(v, want) for v in values):
                raise ConfigError(
                    f"no job has {key}={want}",
                    key="--only",
                    hint=suggest(
                        want, [f"{v:g}" if isinstance(v, float) else str(v) for v in values]
                    ),
                )


def lost_traces(
    res: ResultsDir, states: dict[str, dict[str, Any]], keep: dict[str, str]
) -> set[str]:
    """Jobs whose record says their trace is kept, and the policy keeps it, but whose
    trace file is gone (deleted, or set aside as damaged): they run again."""
    return {j for j in res.traces_gone(states) if keep.get(j) != "never"}


def stale_count(states: dict[str, dict[str, Any]], ids: set[str]) -> int:
    """Records of jobs no longer in the campaign (scored external drives are kept)."""
    return sum(1 for jid, st in states.items() if jid not in ids and st.get("source") != "external")


def to_run(
    states: dict[str, dict[str, Any]],
    selected: Sequence[Job],
    rerun_failed: bool,
    lost: set[str] = frozenset(),  # type: ignore[assignment]
    code: str | None = None,
) -> tuple[Subset, int]:
    """The selected jobs without a record, with one that other code made (counted: the
    second value), with a failed one if asked, or whose kept trace is ``lost``; longest
    first so that no long job is left for the end (a view of ``selected``: its jobs are
    built when they are sent); ``code``: the digest a kept record must carry (default:
    pathbench's, :func:`~pathbench.results.store.code_digest`)."""
    from pathbench.results.store import code_digest

    code = code or code_digest()
    todo: list[tuple[float, int]] = []
    outdated = 0
    for i, jid in enumerate(job_ids(selected)):
        st = states.get(jid)
        if st is not None:
            if st.get("code") != code:
                outdated += 1
            elif jid in lost:
                pass
            elif not rerun_failed or not is_failure(st["status"], st.get("error")):
                continue
        todo.append((-estimated_cost(selected[i]), i))
    todo.sort()  # stable on ties: campaign order
    return Subset(selected, [i for _, i in todo]), outdated


def status_counts_of(states: dict[str, dict[str, Any]], ids: Iterable[str]) -> Counter[str]:
    counts: Counter[str] = Counter()
    for jid in ids:
        st = states.get(jid)
        if st is not None:
            counts[st["status"]] += 1
    return counts


_LENGTHS: dict[str, float] = {}
_BY_ID: dict[int, tuple[Any, str]] = {}  # id of a course dict → (the dict, its JSON)


def estimated_cost(job: Job) -> float:
    """Rough wall time of a job (simulated time × tracker cost), for dispatch order only."""
    from pathbench.sim.runspec import canonical_json

    c = job.spec["course"]
    seen = _BY_ID.get(id(c))  # a course dict is shared by its jobs: no JSON for each
    if seen is not None and seen[0] is c:
        key = seen[1]
    else:
        key = canonical_json(c)
        if len(_BY_ID) >= 256:  # keeps no campaign's courses alive for long
            _BY_ID.clear()
        _BY_ID[id(c)] = (c, key)
    if key not in _LENGTHS:
        try:
            from pathbench.model.courses import build_course

            _LENGTHS[key] = build_course(c["kind"], c["params"]).length
        except Exception:  # a broken course fails in its job, not here
            _LENGTHS[key] = 100.0
    duration = job.spec["sim"].get("duration_s")
    t = duration if duration else _LENGTHS[key] / max(float(job.spec["speed_kmh"]) / 3.6, 0.5)
    from pathbench.control.trackers import TRACKERS

    name = job.spec["tracker"]["name"]
    cost = TRACKERS.get(name).relative_cost if name in TRACKERS else 1.0
    return t * cost


def is_failure(status: str, error: str | None) -> bool:
    """A job that failed, or timed out with an error (not a run that merely took long)."""
    return status == "failed" or (status == "timeout" and bool(error))
