"""Two-stage comparison studies: tune every tracker the same way on a training set, then
run the tuned gains on a held-out test set, nominal and perturbed.

A study file is a campaign file (vehicle, sim, trackers with their fixed parameters,
speed controller, …) without ``courses``/``speeds_kmh`` and with a ``study`` section::

    study:
      starts:                         # how a run starts; the column ``scenario`` says
        on_path: {}                   #   tracking (on the path) or recovery (off it)
        offset: {initial_offset: 0.5, initial_heading_deg: 0}
      train:                          # blocks: courses × speeds × starts
        - {courses: [straight, lane_change, circle, sinusoid], speeds_kmh: [10, 20, 35],
           starts: [on_path]}
        - {courses: [straight], speeds_kmh: [10, 20, 35], starts: [offset]}
      test:
        - {courses: [figure_eight, u_turn, loop], speeds_kmh: [15, 30]}   # every start
      tuning: {budget: 40, population: 8, seed: 0,
               objective: {accuracy: rms_cte, comfort: rms_steer_rate, comfort_weight: 0.5}}
      uncertainty:                    # plant variants every tuned gain also runs on
        - {name: "Cα ×0.9", plant: {cornering_stiffness_scale: 0.9}}
        - {name: "mass +10 %", plant: {mass_delta_kg: 141}}
      conditions:                     # the held-out test again under each (own folder)
        - {name: "EKF, no GNSS", estimator: ekf, sensors: {gnss_hz: 0}, seeds: 5}
      margin: 0.05                    # relative margin below which two trackers tie
      rank_by: {tracking: rms_cte, recovery: recovery_distance}

``pathbench study FILE`` tunes each tracker (:mod:`pathbench.studies.optimiser`: same
optimiser, budget, seeds and objective for all; every evaluation an ordinary job in
``<out>/tune/<tracker>/``, replicate *k* of ``tuning.replicates`` in
``<out>/tune/<tracker>.seed<s>/``; the tuned gains are the replicate with the lowest J),
then runs the tuned gains on every train and test block × start × (nominal + each
variant) into ``<out>`` itself — an ordinary results folder whose ``metrics.parquet``
has the columns ``split`` (train | test) and ``variant`` — and writes ``study.json``
(tuned gains, budgets, objective) and ``tune.parquet`` (every evaluation); then the
held-out test with every replicate's gains (``<out>/replicates/``) and under each
condition (``<out>/conditions/<name>/``; :mod:`pathbench.studies.conditions`). Every
stage resumes: a rerun runs only what is missing. Running it is
:mod:`pathbench.studies.study_run`.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

from pathbench.campaign.files import campaign_file, load_with_includes, located, merge, plain
from pathbench.campaign.job import Job
from pathbench.campaign.schema import Campaign, build_campaign, contestant
from pathbench.core.config import build
from pathbench.core.errors import ConfigError
from pathbench.core.registry import suggest
from pathbench.core.yamlio import LocatedDict, LocatedList, error
from pathbench.studies.conditions import Condition, parse_conditions
from pathbench.studies.optimiser import Objective, TuneSettings, as_campaign
from pathbench.studies.study_keys import (
    BLOCK_KEYS,
    RANK_BY,
    START_KEYS,
    STUDY_KEYS,
)

NOMINAL = "nominal"


@dataclass(frozen=True)
class Block:
    """One block of a split: courses × speeds × starts, as located campaign nodes, and the
    block's own ``speed_profile`` (``None``: the campaign's)."""

    split: str
    courses: Any
    speeds: Any
    starts: tuple[str, ...]
    profile: Any = None


@dataclass(frozen=True)
class Study:
    """A loaded study file.

    Attributes
    ----------
    name : str
    base : LocatedDict
        The campaign part of the file (everything but ``study``).
    blocks : list of Block
        Train blocks first.
    starts : dict
        Start name → sim settings (located).
    tuning : TuneSettings
    objective : Objective
    variants : list of (name, plant mapping)
        The plant variants (the nominal plant first, as ``nominal``).
    margin : float
    rank_by : dict
        Scenario → metric the ranking tables use.
    trackers : tuple of str
        The contestants (campaign labels), in the file's order.
    resolved : dict
        The whole study file as plain data (includes merged): the ``campaign.yaml`` of its
        results folder.
    conditions : tuple of Condition
        The conditions the held-out test also runs under (:mod:`pathbench.studies.conditions`).
    """

    name: str
    file: str
    base: LocatedDict
    blocks: tuple[Block, ...]
    starts: dict[str, LocatedDict]
    tuning: TuneSettings
    objective: Objective
    variants: tuple[tuple[str, Any], ...]
    margin: float
    rank_by: dict[str, str]
    trackers: tuple[str, ...] = field(default=())
    resolved: dict[str, Any] = field(default_factory=dict, repr=False)
    conditions: tuple[Condition, ...] = field(default=())

    def campaign(
        self,
        blocks: list[Block],
        variant: tuple[str, Any] | None = None,
        extra: LocatedDict | None = None,
    ) -> Campaign:
        """The jobs of ``blocks`` (each with ``split``, ``variant`` and ``start`` columns);
        ``extra``: campaign keys that replace the file's (a condition's; its ``sim`` keys
        on top of the start's)."""
        jobs: list[Job] = []
        first: Campaign | None = None
        vname, plant = variant or (NOMINAL, None)
        extra = extra or located(self.base, {})
        for b in blocks:
            for s in b.starts:
                sim = self.starts[s]
                if isinstance(extra.get("sim"), dict):
                    sim = merge(located(self.base, {"sim": sim}), extra)["sim"]
                over = located(
                    self.base, {"courses": b.courses, "speeds_kmh": b.speeds, "sim": sim}
                )
                for k, v in extra.items():
                    if k != "sim":
                        over[k] = v
                        over.lines[k] = extra.line_of(k) or 0
                if plant is not None:
                    over["plant"] = plant
                if b.profile is not None:
                    over["speed_profile"] = b.profile
                camp = build_campaign(merge(self.base, over), self.file)
                first = first or camp
                jobs += [
                    Job(j.spec, {**j.axes, "split": b.split, "start": s, "variant": vname})
                    for j in camp.jobs
                ]
        assert first is not None
        # the folder's campaign.yaml holds the whole study (every block), not one block's
        return dataclasses.replace(
            as_campaign(first, self.name, jobs), resolved=self.resolved or first.resolved
        )

    @property
    def train(self) -> list[Block]:
        return [b for b in self.blocks if b.split == "train"]

    @property
    def test(self) -> list[Block]:
        return [b for b in self.blocks if b.split == "test"]


def load_study(path: str | FsPath) -> Study:
    """Load and validate a study file, or a built-in study by name (every mistake as
    ``file:line: key: message``)."""
    path = campaign_file(path)
    return study_from(load_with_includes(path), path)


def study_from(raw: LocatedDict, path: FsPath) -> Study:
    """A study from its file's mapping (includes merged), checked as :func:`load_study`
    checks a file; ``path``: the file it came from (its name is the study's default)."""
    file = str(path)
    if "study" not in raw:
        raise error(
            "missing required key 'study' (a study file is a campaign with a study section)",
            file=raw.file or file,
            line=1,
        )
    node = raw["study"]
    if not isinstance(node, dict):
        raise error("expected a mapping", raw, "study", key="study")
    for k in node:
        if k not in STUDY_KEYS:
            raise error("unknown key", node, k, key=f"study.{k}", hint=suggest(str(k), STUDY_KEYS))
    for k in ("courses", "speeds_kmh"):
        if k in raw:
            raise error(f"a study gives '{k}' per block (study.train, study.test)", raw, k, key=k)
    base = located(raw, {k: v for k, v in raw.items() if k != "study"})
    if "name" not in base:
        base["name"] = path.stem
    starts = _starts(node)
    blocks = [*_blocks(node, "train", starts), *_blocks(node, "test", starts)]
    tuning_node = node.get("tuning") or located(node, {})
    if not isinstance(tuning_node, dict):
        raise error("expected a mapping", node, "tuning", key="study.tuning")
    obj_node = tuning_node.get("objective") or located(tuning_node, {})
    settings_node = located(tuning_node, {k: v for k, v in tuning_node.items() if k != "objective"})
    tuning = build(TuneSettings, settings_node, prefix="study.tuning")
    objective = build(Objective, obj_node, prefix="study.tuning.objective")
    margin = node.get("margin", 0.05)
    if isinstance(margin, bool) or not isinstance(margin, int | float) or not 0 <= margin < 1:
        raise error(
            f"expected a fraction in [0, 1), got {margin!r}", node, "margin", key="study.margin"
        )
    study = Study(
        str(base["name"]),
        file,
        base,
        tuple(blocks),
        starts,
        tuning,
        objective,
        ((NOMINAL, None), *_variants(node)),
        float(margin),
        _rank_by(node),
    )
    # build every campaign once now, so that any mistake in them shows before a run
    camp = study.campaign(study.train)
    trackers = tuple(dict.fromkeys(contestant(j) for j in camp.jobs))
    registered = {contestant(j): j.spec["tracker"]["name"] for j in camp.jobs}
    from pathbench.studies.optimiser import bounds_of

    for t in trackers:
        try:
            bounds_of(registered[t])
        except ConfigError as exc:
            raise error(
                exc.message, base["trackers"], t, key=f"trackers.{t}", hint=exc.hint
            ) from None
    study.campaign(study.test)
    for i, v in enumerate(study.variants[1:]):
        with _under(f"study.uncertainty[{i}]"):
            study.campaign(study.blocks[:1], v)
    conditions = parse_conditions(node)
    for i, c in enumerate(conditions):
        with _under(f"study.conditions[{i}]"):
            study.campaign(study.test, extra=c.keys)
    return dataclasses.replace(study, trackers=trackers, resolved=plain(raw), conditions=conditions)


@contextlib.contextmanager
def _under(prefix: str) -> Iterator[None]:
    """A mistake found while building a variant's or a condition's campaign, its key put
    under the study entry that set it (``study.conditions[0].estimator``)."""
    try:
        yield
    except ConfigError as exc:
        if exc.key and not exc.key.startswith("study."):
            exc.key = f"{prefix}.{exc.key}"
        raise


def _starts(node: LocatedDict) -> dict[str, LocatedDict]:
    st = node.get("starts")
    if st is None:
        st = located(node, {"on_path": located(node, {})})
    if not isinstance(st, dict) or not st:
        raise error(
            "expected a mapping of start names to sim settings", node, "starts", key="study.starts"
        )
    out = {}
    for name, val in st.items():
        val = located(st, {}) if val is None else val
        if not isinstance(val, dict):
            raise error(
                "expected a mapping (initial_offset, initial_heading_deg)",
                st,
                name,
                key=f"study.starts.{name}",
            )
        for k, v in val.items():
            if k not in START_KEYS:
                raise error(
                    "unknown start setting",
                    val,
                    k,
                    key=f"study.starts.{name}.{k}",
                    hint=suggest(str(k), START_KEYS),
                )
            if isinstance(v, list | dict):
                raise error(
                    "a start is one value (give several starts instead)",
                    val,
                    k,
                    key=f"study.starts.{name}.{k}",
                )
        full = located(val, {"initial_offset": 0.0, "initial_heading_deg": 0.0, **val})
        out[str(name)] = full
    return out


def _blocks(node: LocatedDict, split: str, starts: dict[str, Any]) -> list[Block]:
    items = node.get(split)
    if items is None:
        raise error(f"missing required key '{split}'", node, None, key=f"study.{split}")
    items = items if isinstance(items, list) else [items]
    out = []
    for i, b in enumerate(items):
        key = f"study.{split}[{i}]"
        at = (node[split], i) if isinstance(node[split], LocatedList) else (node, split)
        if not isinstance(b, dict):
            raise error("expected a mapping (courses, speeds_kmh, starts)", *at, key=key)
        for k in b:
            if k not in BLOCK_KEYS:
                raise error("unknown key", b, k, key=f"{key}.{k}", hint=suggest(str(k), BLOCK_KEYS))
        for need in ("courses", "speeds_kmh"):
            if need not in b:
                raise error(f"missing required key '{need}'", *at, key=key)
        names = b.get("starts", list(starts))
        names = names if isinstance(names, list) else [names]
        if not names or not all(isinstance(n, str) for n in names):
            raise error(
                "expected a start name or a list of them",
                b,
                "starts",
                key=f"{key}.starts",
                hint=f"the study's starts: {', '.join(starts)}",
            )
        for n in names:
            if n not in starts:
                raise error(
                    f"unknown start '{n}'",
                    b,
                    "starts",
                    key=f"{key}.starts",
                    hint=suggest(str(n), list(starts)),
                )
        out.append(
            Block(
                split, b["courses"], b["speeds_kmh"], tuple(map(str, names)), b.get("speed_profile")
            )
        )
    if not out:
        raise error("give at least one block", node, split, key=f"study.{split}")
    return out


def _variants(node: LocatedDict) -> list[tuple[str, Any]]:
    items = node.get("uncertainty") or []
    if not isinstance(items, list):
        raise error(
            "expected a list of {name, plant}", node, "uncertainty", key="study.uncertainty"
        )
    out = []
    for i, v in enumerate(items):
        key = f"study.uncertainty[{i}]"
        if not isinstance(v, dict) or set(v) != {"name", "plant"}:
            raise error("expected {name: ..., plant: {...}}", items, i, key=key)
        if not isinstance(v["plant"], dict) or any(
            isinstance(x, list | dict) for x in v["plant"].values()
        ):
            raise error("a variant is one plant (scalar values)", v, "plant", key=f"{key}.plant")
        if str(v["name"]) == NOMINAL or str(v["name"]) in [n for n, _ in out]:
            raise error(f"duplicate variant name '{v['name']}'", v, "name", key=f"{key}.name")
        out.append((str(v["name"]), v["plant"]))
    return out


def _rank_by(node: LocatedDict) -> dict[str, str]:
    from pathbench.sim.metrics import METRICS

    out = dict(RANK_BY)
    rb = node.get("rank_by")
    if rb is None:
        return out
    if not isinstance(rb, dict):
        raise error(
            "expected {tracking: METRIC, recovery: METRIC}", node, "rank_by", key="study.rank_by"
        )
    for k, v in rb.items():
        if k not in out:
            raise error(
                "unknown scenario", rb, k, key=f"study.rank_by.{k}", hint=suggest(str(k), list(out))
            )
        if v not in METRICS:
            raise error(
                f"unknown metric '{v}'",
                rb,
                k,
                key=f"study.rank_by.{k}",
                hint=suggest(str(v), METRICS.names()),
            )
        out[str(k)] = str(v)
    return out
