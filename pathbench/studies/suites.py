"""Suites: the versioned, named studies a tracker is scored on (``pathbench evaluate``).

A suite is a study file (:mod:`pathbench.studies.study`) frozen under a version: which
courses, speeds and starts it trains and tests on, the plant variants and conditions of its
held-out test, the tuning budget, replicates and objective, the tie rule's margin, and the
built-in trackers a plugin is ranked against. The shipped ones live in
``campaigns/suites/<name>-v<n>.yaml`` (package data); :data:`PINNED` holds the digest of
each, and ``tests/test_suites.py`` fails when a shipped file's digest is not its pinned
one: a change to a suite is a new version, never the same name with other content.

``standard`` names the newest ``standard-v<n>``; a path to a study file is a suite too
(its version: ``<stem>-<digest>``). ``--budget N`` makes a derived suite (its version says
so, its digest differs, its built-ins are tuned again with that budget: the budget is
equal for every tracker or the card would not be fair).

The built-ins' results are a study folder in the user's cache
(:func:`cache_folder`: ``<cache>/suites/<version>/<suite digest>-<jobs digest>-<code
digest>``), computed on first use and reused while the suite, its jobs and pathbench's code
are the same. The suite digest is of the file's settings; the **jobs digest** is of the
job ids of every built-in's train and test runs, which hash each run's whole spec — the
courses' and the vehicle's contents, not their file names — so an edited course file is a
new folder as much as new code is: a cached result is never stale.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Any

from pathbench.campaign.files import PACKAGE_CAMPAIGNS, load_with_includes, located
from pathbench.core.errors import ConfigError
from pathbench.core.registry import suggest
from pathbench.core.yamlio import LocatedDict
from pathbench.studies.study import Study, study_from

#: the folder of the shipped suites
SUITES = PACKAGE_CAMPAIGNS / "suites"
#: the digest (:func:`digest_of`) of every shipped suite version
PINNED = {
    "quick-v1": "63d86a39763fd6ac",
    "standard-v1": "216b4724b2b67172",
}
#: the suite ``pathbench evaluate`` scores on by default
DEFAULT = "standard"
_VERSION = re.compile(r"^(?P<name>.+)-v(?P<n>\d+)$")


@dataclass(frozen=True)
class Suite:
    """A loaded suite.

    Attributes
    ----------
    version : str
        ``standard-v1`` (a shipped suite), ``my_suite-1a2b3c4d`` (a file), with
        ``+budget<N>`` when ``--budget`` changed it.
    digest : str
        Of the resolved study (every setting, includes merged): what :data:`PINNED` pins.
    study : Study
        The suite's study, with its built-in trackers.
    raw : LocatedDict
        The study file's mapping (what a plugin's study is made from).
    shipped : bool
        One of pathbench's suites, unchanged.
    jobs_digest : str
        Of the job ids of every train and test run of the built-ins at their defaults (16
        hex), taken when the suite loads: the ids hash each run's spec, so a course or
        vehicle file whose content changed under the same name changes it.
    """

    version: str
    digest: str
    study: Study
    raw: LocatedDict
    shipped: bool
    jobs_digest: str

    @property
    def file(self) -> FsPath:
        return FsPath(self.study.file)

    def describe(self) -> dict[str, Any]:
        """What a score card names of its suite."""
        st = self.study
        return {
            "version": self.version,
            "digest": self.digest,
            "jobs_digest": self.jobs_digest,
            "shipped": self.shipped,
            "file": str(self.file),
            "trackers": list(st.trackers),
            "budget": st.tuning.budget,
            "replicates": st.tuning.replicates,
            "objective": dataclasses.asdict(st.objective),
            "margin": st.margin,
            "rank_by": st.rank_by,
            "variants": [n for n, _ in st.variants],
            "conditions": [{"name": c.name, "kind": c.kind} for c in st.conditions],
        }


def digest_of(resolved: dict[str, Any]) -> str:
    """The digest of a resolved study mapping (canonical JSON, keys sorted; 16 hex)."""
    text = json.dumps(resolved, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def shipped_versions() -> list[str]:
    """Every shipped suite version (``quick-v1``, ``standard-v1``, …), sorted."""
    return sorted(p.stem for p in SUITES.glob("*.yaml") if _VERSION.match(p.stem))


def newest(name: str) -> str | None:
    """The newest shipped version of ``name`` (``standard`` → ``standard-v1``)."""
    found = [
        (int(m["n"]), v)
        for v in shipped_versions()
        if (m := _VERSION.match(v)) and m["name"] == name
    ]
    return max(found)[1] if found else None


def load_suite(spec: str | FsPath = DEFAULT, budget: int | None = None) -> Suite:
    """A suite by name (``standard``), by version (``standard-v1``) or as a study file.

    Raises
    ------
    ConfigError
        An unknown name (with the shipped ones), a file that is no study, or a budget the
        tuning refuses.
    """
    path, version = _locate(str(spec))
    raw = load_with_includes(path)
    if budget is not None:
        raw = _with_budget(raw, budget)
    study = study_from(raw, path)
    digest = digest_of(study.resolved)
    shipped = version is not None and budget is None and PINNED.get(version) == digest
    if version is None:
        version = f"{path.stem}-{digest[:8]}"
    if budget is not None:
        version += f"+budget{budget}"
    return Suite(version, digest, study, raw, shipped, _jobs_digest(study))


def _jobs_digest(study: Study) -> str:
    """The digest of the job ids of every train and test run of ``study`` (16 hex)."""
    ids = sorted(j.job_id for j in study.campaign(list(study.blocks)).jobs)
    return hashlib.sha256("\n".join(ids).encode()).hexdigest()[:16]


def _locate(spec: str) -> tuple[FsPath, str | None]:
    """The file of a suite spec and its shipped version (None: a user's file)."""
    p = FsPath(spec)
    if p.suffix in (".yaml", ".yml") or p.is_file() or "/" in spec:
        if not p.is_file():
            raise ConfigError(f"suite file not found: {spec}", key="--suite")
        return p, None
    version = spec if _VERSION.match(spec) else newest(spec)
    if version is None or not (SUITES / f"{version}.yaml").is_file():
        names = sorted({str(m["name"]) for v in shipped_versions() if (m := _VERSION.match(v))})
        raise ConfigError(
            f"unknown suite '{spec}'",
            key="--suite",
            hint=suggest(spec, [*names, *shipped_versions()])
            or f"the suites: {', '.join(names + shipped_versions())}, or a study file",
        )
    return SUITES / f"{version}.yaml", version


def _with_budget(raw: LocatedDict, budget: int) -> LocatedDict:
    """The suite's mapping with the tuning budget replaced (every tracker tuned with it)."""
    study = raw.get("study")
    if not isinstance(study, dict):
        return raw  # study_from says what is wrong
    tuning = study.get("tuning") if isinstance(study.get("tuning"), dict) else {}
    new_tuning = located(tuning or study, {**tuning, "budget": budget})
    new_study = located(study, {**study, "tuning": new_tuning})
    out = located(raw, {**raw, "study": new_study})
    try:
        study_from(out, FsPath(raw.file or "suite.yaml"))
    except ConfigError as exc:
        if exc.key and exc.key.endswith("budget"):
            raise ConfigError(exc.message, key="--budget", hint=exc.hint) from None
        raise
    return out


def cache_root() -> FsPath:
    """Where the built-ins' results of every suite are kept (the user's pathbench cache,
    :func:`pathbench.core.codegen.cache_dir`; ``$PATHBENCH_CACHE`` moves it)."""
    from pathbench.core.codegen import cache_dir

    return cache_dir() / "suites"


def cache_folder(suite: Suite, root: FsPath | None = None) -> FsPath:
    """The study folder of ``suite``'s built-ins for this code:
    ``<root>/<version>/<suite digest>-<jobs digest>-<code digest>``."""
    from pathbench.results.store import code_digest

    name = f"{suite.digest[:12]}-{suite.jobs_digest[:8]}-{code_digest()}"
    return (root or cache_root()) / suite.version / name


def plugin_study(suite: Suite, plugin: FsPath, tracker: str) -> Study:
    """The suite's study with ``tracker`` (registered by the ``plugin`` file) as its only
    contestant, at its defaults: the same blocks, starts, variants, conditions, budget,
    replicates and objective as the built-ins had."""
    raw = suite.raw
    trackers = located(raw.get("trackers", raw), {tracker: located(raw, {})})
    out = located(raw, {**raw, "trackers": trackers, "plugins": [str(plugin.resolve())]})
    return study_from(out, suite.file)
