"""Which runs keep their trace: the ``traces:`` key of a campaign and ``run --traces``.

``all``
    every run keeps its trace;
``failed``
    only runs that did not end ``ok`` (diverged, timed out, failed) keep theirs;
``none``
    no trace is kept;
``{sample: N}`` (``sample:N`` on the command line)
    N runs spread evenly over the campaign's job order keep theirs, and so does every run
    that did not end ``ok``.

The default is ``all`` for a campaign of up to :data:`AUTO_ALL` jobs and ``{sample:
AUTO_SAMPLE}`` beyond (a trace is ~30 kB: a 10⁵-job campaign would write 3 GB of them).
Metrics never depend on the policy: they are computed in the worker from the whole run; a
trace not kept is simply not sent back or written. What is kept decides only which runs
the report can draw.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

from pathbench.core.errors import ConfigError
from pathbench.core.registry import suggest

#: a campaign of up to this many jobs keeps every trace by default
AUTO_ALL = 1000
#: beyond it, the default keeps this many (and every run that did not end ok)
AUTO_SAMPLE = 100
MODES = ("all", "failed", "none", "sample")

#: what a worker does with one job's trace
Keep = Literal["always", "failed", "never"]


@dataclass(frozen=True)
class TracePolicy:
    """A trace policy; ``mode`` ``auto`` is the default (see the module docstring)."""

    mode: Literal["all", "failed", "none", "sample", "auto"] = "auto"
    sample: int = 0

    def resolved(self, n_jobs: int) -> TracePolicy:
        """The policy for a campaign of ``n_jobs`` (``auto`` made concrete)."""
        if self.mode != "auto":
            return self
        return TracePolicy("all") if n_jobs <= AUTO_ALL else TracePolicy("sample", AUTO_SAMPLE)

    def keep(self, job_ids: Sequence[str]) -> dict[str, Keep]:
        """What each job (in campaign order) does with its trace."""
        pol = self.resolved(len(job_ids))
        if pol.mode == "all":
            return dict.fromkeys(job_ids, "always")
        if pol.mode == "none":
            return dict.fromkeys(job_ids, "never")
        out: dict[str, Keep] = dict.fromkeys(job_ids, "failed")
        if pol.mode == "sample" and job_ids:
            n = len(job_ids)
            k = min(pol.sample, n)
            for i in range(k):  # evenly spread, the first job included
                out[job_ids[(i * n) // k]] = "always"
        return out

    def describe(self, n_jobs: int) -> str:
        """One line for the run's summary."""
        pol = self.resolved(n_jobs)
        text = {
            "all": "every trace",
            "failed": "the traces of runs that did not end ok",
            "none": "no traces",
            "sample": f"the traces of {min(pol.sample, n_jobs)} runs spread over the "
            "campaign and of every run that did not end ok",
        }[pol.mode]
        return text + (" (the default for this size)" if self.mode == "auto" else "")

    def to_plain(self) -> Any:
        """The YAML form (``all``, ``{sample: N}``; ``None`` for the default)."""
        if self.mode == "auto":
            return None
        return {"sample": self.sample} if self.mode == "sample" else self.mode


def parse(value: Any, where: str = "traces") -> TracePolicy:
    """A policy from YAML (``all``, ``{sample: 100}``) or the command line (``sample:100``).

    Raises
    ------
    ConfigError
        Anything else, naming ``where`` (located by the caller).
    """
    if value is None:
        return TracePolicy()
    if isinstance(value, str) and value.startswith("sample:"):
        value = {"sample": value.partition(":")[2]}
    if isinstance(value, str):
        if value in MODES and value != "sample":
            return TracePolicy(value)  # type: ignore[arg-type]
        raise ConfigError(
            f"unknown trace policy '{value}' (all, failed, none, {{sample: N}})",
            key=where,
            hint=suggest(value, list(MODES)),
        )
    if isinstance(value, dict) and list(value) == ["sample"]:
        n = value["sample"]
        try:
            n = int(n) if not isinstance(n, bool) and float(n) == int(float(n)) else None
        except (TypeError, ValueError):
            n = None
        if n is None or n < 1:
            raise ConfigError(
                f"expected a whole number ≥ 1, got {value['sample']!r}", key=f"{where}.sample"
            )
        return TracePolicy("sample", n)
    raise ConfigError(f"expected all, failed, none or {{sample: N}}, got {value!r}", key=where)
