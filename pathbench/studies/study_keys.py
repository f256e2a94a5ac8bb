"""The keys of a study file's own sections, as tables: what the loader
(:mod:`pathbench.studies.study`) accepts and the study YAML reference
(:mod:`pathbench.studies.reference`) lists, from one source."""

from __future__ import annotations

from typing import NamedTuple


class Key(NamedTuple):
    """One key of a study file's own sections: its type, default and meaning (the study
    YAML reference is generated from these tables, :mod:`pathbench.studies.reference`)."""

    type: str
    default: str
    meaning: str


#: the keys of the ``study`` section
STUDY_SECTION = {
    "starts": Key("mapping", "`{on_path: {}}`",
                  "named starts (each a mapping of the start keys below); a run that starts on "
                  "the path is a tracking run, any other a recovery run"),
    "train": Key("list of blocks", "(required)", "the blocks every tracker is tuned on"),
    "test": Key("list of blocks", "(required)",
                "the held-out blocks the tuned gains run on (with the train blocks)"),
    "tuning": Key("mapping", "`{}`",
                  "the optimiser's settings and `objective` (tables below): the same for "
                  "every tracker"),
    "uncertainty": Key("list", "`[]`",
                       "plant variants every tuned gain also runs on: `{name: …, plant: {…}}`, "
                       "`plant` takes the campaign's plant keys, one value each"),
    "conditions": Key("list", "`[]`",
                      "conditions the held-out test also runs under, each in its own folder: "
                      "`{name: …, kind: …, <campaign keys>}` with `sim`, `plant`, `estimator`, "
                      "`sensors`, `noise`, `road` or `seeds` (e.g. `{name: EKF, estimator: ekf, "
                      "seeds: 5}`); `kind` (localisation, plant model, condition) is read from "
                      "the keys when not given"),
    "margin": Key("float", "0.05", "relative margin below which two trackers tie, in [0, 1)"),
    "rank_by": Key("mapping", "`{tracking: rms_cte, recovery: recovery_distance}`",
                   "the metric each scenario's ranking uses"),
}  # fmt: skip
#: the keys of one block of ``train`` or ``test``
BLOCK_SECTION = {
    "courses": Key("list", "(required)", "courses, as in a campaign (names, files, mappings)"),
    "speeds_kmh": Key("list", "(required)", "reference speeds [km/h]"),
    "starts": Key("list of names", "every start", "which of `study.starts` the block runs"),
    "speed_profile": Key("mapping", "the file's", "a speed profile for this block's runs"),
}  # fmt: skip
STUDY_KEYS = tuple(STUDY_SECTION)
BLOCK_KEYS = tuple(BLOCK_SECTION)
#: the keys of a start (the sim settings a start may set)
START_KEYS = ("initial_offset", "initial_heading_deg")

#: the metric each scenario is ranked by, unless a study says otherwise
RANK_BY = {"tracking": "rms_cte", "recovery": "recovery_distance"}
