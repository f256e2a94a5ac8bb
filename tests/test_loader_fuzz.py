"""The campaign and study loaders never print a traceback (issue 31): random YAML documents,
random text, and random mutations of every shipped campaign and study give either a valid
campaign (or study) or one located line — a :class:`ConfigError` naming the file, the line
and, where there is one, the key — and nothing else.

Hypothesis draws the inputs from a fixed seed (``derandomize``), so a failure here is the
same failure on every machine; its shrunk example is printed with it.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pathbench.campaign.schema import load_campaign
from pathbench.core.errors import ConfigError
from pathbench.studies.study import load_study

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "campaigns").glob("*.yaml"))
#: the words the loaders know, so that random documents reach past the first key check
WORDS = [
    "name", "courses", "speeds_kmh", "trackers", "sim", "vehicle", "vehicles", "plugins",
    "seeds", "job_timeout_s", "traces", "study", "tuning", "budget", "objective", "train",
    "test", "split", "variants", "conditions", "stanley", "pure_pursuit", "lqr", "mpc", "pid",
    "k", "k_soft", "lookahead", "dt", "control_hz", "initial_offset", "model", "kind", "radius",
    "laps", "circle", "straight", "lane_change", "sinusoid", "linspace", "grid", "e2o",
    "estimator", "ekf", "include", "speed_controller", "profile", "road", "claims",
]  # fmt: skip
FUZZ = settings(
    max_examples=120,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(WORDS),
    st.text(max_size=12),
)
keys = st.one_of(st.sampled_from(WORDS), st.text(min_size=1, max_size=8))
documents = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(keys, inner, max_size=5)),
    max_leaves=25,
)


def check(path: Path, study: bool = False) -> None:
    """Load ``path``: a valid result, or a located one-line ConfigError; anything else fails."""
    try:
        (load_study if study else load_campaign)(path)
    except ConfigError as exc:
        text = str(exc)
        assert "\n" not in text, text
        assert exc.file, f"no file named: {text}"
        assert exc.line is not None and exc.line >= 1, f"no line: {text}"


@FUZZ
@given(doc=st.dictionaries(keys, documents, max_size=8))
def test_random_documents_load_or_give_one_located_line(tmp_path_factory, doc):
    path = tmp_path_factory.mktemp("doc") / "c.yaml"
    path.write_text(yaml.safe_dump(doc, allow_unicode=True), encoding="utf-8")
    check(path)
    check(path, study=True)


@FUZZ
@given(text=st.text(max_size=200))
def test_random_text_loads_or_gives_one_located_line(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("txt") / "c.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    check(path)


def _paths(node: Any, here: tuple = ()) -> list[tuple]:
    """Every path to a value in a YAML tree (keys and list indices)."""
    out = [here]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*here, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*here, i))
    return out


def _mutate(doc: Any, path: tuple, how: str, value: Any) -> Any:
    """``doc`` with the node at ``path`` deleted, replaced, misspelt or emptied."""
    doc = copy.deepcopy(doc)
    if not path:
        return value if how == "replace" else doc
    parent = doc
    for p in path[:-1]:
        parent = parent[p]
    last = path[-1]
    if how == "delete":
        del parent[last]
    elif how == "replace":
        parent[last] = value
    elif how == "misspell" and isinstance(parent, dict) and isinstance(last, str):
        parent[last[:-1] + last[-1].swapcase() + "x" if last else "x"] = parent.pop(last)
    elif how == "empty":
        parent[last] = type(parent[last])() if isinstance(parent[last], dict | list) else None
    return doc


@pytest.mark.parametrize("shipped", SHIPPED, ids=[p.stem for p in SHIPPED])
@settings(
    max_examples=20,  # × 11 files (a hunt of 300 each found nothing more)
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(data=st.data())
def test_mutations_of_every_shipped_campaign_load_or_give_one_located_line(
    tmp_path_factory, shipped, data
):
    doc = yaml.safe_load(shipped.read_text(encoding="utf-8"))
    where = data.draw(st.sampled_from(_paths(doc)), label="where")
    how = data.draw(st.sampled_from(["delete", "replace", "misspell", "empty"]), label="how")
    value = data.draw(documents, label="value")
    folder = tmp_path_factory.mktemp("mut")
    for src in (ROOT / "campaigns").iterdir():  # what the shipped files include, beside them
        if src.name != shipped.name and not src.name.startswith(("_", ".")):
            (folder / src.name).symlink_to(src, target_is_directory=src.is_dir())
    path = folder / shipped.name
    path.write_text(yaml.safe_dump(_mutate(doc, where, how, value)), encoding="utf-8")
    check(path, study="study" in doc)
