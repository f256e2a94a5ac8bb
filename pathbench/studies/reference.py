"""The study YAML reference, generated from the code (``docs/reference/study.md``).

A study file is a campaign file without ``courses`` and ``speeds_kmh`` and with a ``study``
section. The section's keys and a block's keys are the tables
:data:`~pathbench.studies.study_keys.STUDY_SECTION` and
:data:`~pathbench.studies.study_keys.BLOCK_SECTION` (the loader accepts exactly those keys);
a start's keys are :class:`~pathbench.sim.settings.SimSettings` fields; the tuning settings
and the objective are the fields of :class:`~pathbench.studies.optimiser.TuneSettings` and
:class:`~pathbench.studies.optimiser.Objective`. ``tools/make_docs.py`` writes the page;
``tests/test_docs.py`` checks that the committed page equals it.
"""

from __future__ import annotations

from pathbench.campaign.reference import fields_table


def _keys_table(keys: dict) -> list[str]:
    rows = ["| key | type | default | meaning |", "|---|---|---|---|"]
    for name, k in keys.items():
        rows.append(f"| `{name}` | {k.type} | {k.default} | {k.meaning} |")
    return rows


def study_reference() -> str:
    """The page: the ``study`` section, a block, a start, the tuning and the objective."""

    from pathbench.campaign.sections import SIM_DEG_KEYS
    from pathbench.core.config import field_unit
    from pathbench.sim.settings import SimSettings
    from pathbench.studies.optimiser import Objective, TuneSettings
    from pathbench.studies.study_keys import BLOCK_SECTION, RANK_BY, START_KEYS, STUDY_SECTION

    starts = ["| key | unit | meaning |", "|---|---|---|"]
    docs = {f.name: f.metadata.get("doc", "") for f in SimSettings.__dataclass_fields__.values()}
    for key in START_KEYS:
        field = SIM_DEG_KEYS.get(key, key)
        unit = "deg" if key in SIM_DEG_KEYS else field_unit(SimSettings, field)
        starts.append(f"| `{key}` | {unit} | {docs.get(field, '')} (default 0) |")
    out = [
        "# Study YAML reference",
        "",
        "Generated from the code by `tools/make_docs.py` (do not edit). A study file is a "
        "campaign file (vehicle, sim, trackers with their fixed parameters, speed "
        "controller, …; see the campaign reference) without `courses` and `speeds_kmh`, "
        "which each block gives, and with a `study` section. The tuning guide shows a "
        "whole study and what `pathbench study` does with it.",
        "",
        "## The `study` section",
        "",
        *_keys_table(STUDY_SECTION),
        "",
        "## A block (an item of `train` or `test`)",
        "",
        "A block runs every course × speed × start it names, for every tracker.",
        "",
        *_keys_table(BLOCK_SECTION),
        "",
        "## A start (an entry of `starts`)",
        "",
        "One value each (several starts, not a sweep):",
        "",
        *starts,
        "",
        "## `tuning`",
        "",
        *fields_table(TuneSettings),
        "",
        "## `tuning.objective`",
        "",
        "J of a point = mean over scenarios of the mean over its runs of "
        "log(max(accuracy, accuracy_floor)) + comfort_weight · log(max(comfort, "
        "comfort_floor)); a point with a run that did not finish scores +∞.",
        "",
        *fields_table(Objective),
        "",
        "## `rank_by`",
        "",
        "Scenarios and the metric each is ranked by unless the study says otherwise: "
        + ", ".join(f"`{k}`: `{v}`" for k, v in RANK_BY.items())
        + ".",
    ]
    return "\n".join(out).rstrip() + "\n"
