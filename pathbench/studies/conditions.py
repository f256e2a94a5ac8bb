"""The held-out test under other conditions, and again with every tuning replicate's gains.

A study's verdicts are measured on the car the trackers were designed for, with the true
state, and with one optimiser run's gains. Two more stages of :func:`run_study` take each
of those away, each into a results folder of its own inside the study's (so the main
folder, its report sections and its job ids stay as they were):

* ``conditions/<slug>/``: the test blocks × starts with the tuned gains under each entry of
  ``study.conditions`` — a mapping of campaign keys that replaces the campaign's (``sim``,
  ``plant``, ``estimator``, ``sensors``, ``noise``, ``road``, ``seeds``)::

      conditions:
        - {name: "EKF, no GNSS", estimator: ekf, sensors: {gnss_hz: 0}, seeds: 5}
        - {name: "CommonRoad MB", sim: {model: commonroad_mb, commonroad_vehicle: 2}}

  Its *kind* says which axis of a verdict it is (:func:`kind_of`): ``localisation`` (an
  estimator instead of the true state), ``plant model`` (a model no one here wrote:
  CommonRoad's), else ``condition``.
* ``replicates/``: the test blocks × starts, nominal plant, with the gains of every tuning
  replicate (``study.tuning.replicates`` optimiser seeds, ``seed``, ``seed + 1``, …);
  :mod:`pathbench.studies.robust` judges each replicate's cells apart.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import TYPE_CHECKING, Any

from pathbench.campaign.files import located
from pathbench.core.registry import suggest
from pathbench.core.yamlio import LocatedDict, error

if TYPE_CHECKING:
    from pathbench.campaign.schema import Campaign
    from pathbench.studies.study import Study

#: the campaign keys a condition may replace
CONDITION_KEYS = ("sim", "plant", "estimator", "sensors", "noise", "road", "seeds")
#: the kinds of condition, as the robustness table names its axes
KINDS = ("localisation", "plant model", "condition")


@dataclass(frozen=True)
class Condition:
    """One condition of the held-out test: a name, its kind, and the campaign keys it
    replaces (located, so a mistake in them points at the study file)."""

    name: str
    kind: str
    keys: LocatedDict

    @property
    def slug(self) -> str:
        """The folder name: ``EKF, 1 Hz GNSS`` → ``ekf-1-hz-gnss``."""
        return re.sub(r"[^a-z0-9]+", "-", self.name.lower()).strip("-") or "condition"


def kind_of(keys: dict[str, Any]) -> str:
    """The axis a condition is: ``localisation`` if it sets an estimator other than the
    true state, ``plant model`` if it simulates one of CommonRoad's models, else
    ``condition``.

    >>> kind_of({"estimator": "ekf", "seeds": 5}), kind_of({"sim": {"model": "commonroad_mb"}})
    ('localisation', 'plant model')
    >>> kind_of({"road": {"bank_deg": 2}})
    'condition'
    """
    if keys.get("estimator", "truth") != "truth":
        return "localisation"
    sim = keys.get("sim") or {}
    if isinstance(sim, dict) and str(sim.get("model", "")).startswith("commonroad"):
        return "plant model"
    return "condition"


def parse_conditions(node: LocatedDict) -> tuple[Condition, ...]:
    """``study.conditions`` read and checked (names unique, known keys, a kind from
    :data:`KINDS` where given)."""
    items = node.get("conditions") or []
    if not isinstance(items, list):
        raise error("expected a list of {name, …}", node, "conditions", key="study.conditions")
    out: list[Condition] = []
    for i, c in enumerate(items):
        key = f"study.conditions[{i}]"
        if not isinstance(c, dict) or "name" not in c:
            raise error("expected {name: …, <campaign keys>}", items, i, key=key)
        for k in c:
            if k not in ("name", "kind", *CONDITION_KEYS):
                raise error(
                    "unknown key",
                    c,
                    k,
                    key=f"{key}.{k}",
                    hint=suggest(str(k), ["name", "kind", *CONDITION_KEYS]),
                )
        name = str(c["name"])
        if name in [o.name for o in out] or name == "nominal":
            raise error(f"duplicate condition name '{name}'", c, "name", key=f"{key}.name")
        keys = located(c, {k: v for k, v in c.items() if k in CONDITION_KEYS})
        kind = str(c.get("kind", kind_of(keys)))
        if kind not in KINDS:
            raise error(
                f"unknown kind '{kind}'", c, "kind", key=f"{key}.kind", hint=suggest(kind, KINDS)
            )
        out.append(Condition(name, kind, keys))
    slugs = [c.slug for c in out]
    for c in out:
        if slugs.count(c.slug) > 1:
            raise error(
                f"two conditions share the folder name '{c.slug}'",
                items[slugs.index(c.slug)],
                "name",
                key="study.conditions",
                hint="give them names that differ in letters or digits",
            )
    return tuple(out)


def condition_campaign(
    study: Study, cond: Condition, gains: dict[str, dict[str, float]]
) -> Campaign:
    """The test blocks × starts under ``cond``, every tracker at its tuned ``gains``."""
    from pathbench.campaign.job import Job
    from pathbench.campaign.schema import contestant
    from pathbench.studies.optimiser import as_campaign, with_params

    camp = study.campaign(study.test, extra=cond.keys)
    jobs = [Job(j.spec, {**j.axes, "condition": cond.name}) for j in camp.jobs]
    out: list[Job] = []
    for trk, g in gains.items():
        out += with_params([j for j in jobs if contestant(j) == trk], trk, g)
    return as_campaign(camp, f"{study.name}-{cond.slug}", out)


def replicates_campaign(study: Study, replicate_gains: dict[str, list[dict[str, float]]]) -> Any:
    """The test blocks × starts on the nominal plant with every replicate's gains of every
    tracker (a replicate that found the same gains as another runs once)."""
    from pathbench.campaign.schema import contestant
    from pathbench.studies.optimiser import as_campaign, with_params

    camp = study.campaign(study.test)
    out = []
    for trk, reps in replicate_gains.items():
        mine = [j for j in camp.jobs if contestant(j) == trk]
        for g in reps:
            out += with_params(mine, trk, g)
    return as_campaign(camp, f"{study.name}-replicates", out)


def run_extra_stages(
    study: Study,
    dest: FsPath,
    gains: dict[str, dict[str, float]],
    replicate_gains: dict[str, list[dict[str, float]]],
    run: Any,
    on_stage: Any = None,
) -> dict[str, float]:
    """Run the replicates' and the conditions' folders (each resumable; jobs the main
    folder already ran are copied, not run again); returns each stage's wall time [s].
    ``run(campaign, folder)`` runs one campaign."""
    import time

    from pathbench.results.store import ResultsDir

    stages: dict[str, float] = {}
    if study.tuning.replicates > 1:
        camp = replicates_campaign(study, replicate_gains)
        folder = dest / "replicates"
        n = ResultsDir(folder).adopt(ResultsDir(dest), [j.job_id for j in camp.jobs])
        if on_stage:
            on_stage(
                f"the held-out test with each of {study.tuning.replicates} tuning replicates' "
                f"gains: {len(camp)} runs ({n} taken from the evaluation)"
            )
        t0 = time.perf_counter()
        run(camp, folder)
        stages["replicates"] = time.perf_counter() - t0
    for cond in study.conditions:
        camp = condition_campaign(study, cond, gains)
        if on_stage:
            on_stage(f"the held-out test under '{cond.name}' ({cond.kind}): {len(camp)} runs")
        t0 = time.perf_counter()
        run(camp, dest / "conditions" / cond.slug)
        stages[f"condition {cond.name}"] = time.perf_counter() - t0
    return stages
