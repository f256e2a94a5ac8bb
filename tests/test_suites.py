"""Suites: every shipped version frozen by its digest, the protocol they say they are, and
the names a user gives."""

from __future__ import annotations

import functools
from pathlib import Path

import pytest

from pathbench.core.errors import ConfigError
from pathbench.results import store
from pathbench.studies import suites
from pathbench.studies.study import load_study

ROOT = Path(__file__).resolve().parents[1]


@functools.cache
def shipped(version: str) -> suites.Suite:
    """A shipped suite, loaded once for this module (a load builds every campaign)."""
    return suites.load_suite(version)


@pytest.mark.parametrize("version", suites.shipped_versions())
def test_a_shipped_suite_is_the_version_its_digest_was_pinned_for(version: str) -> None:
    """A change to a suite's file is a new version (a new file, a new pinned digest), so
    two cards naming the same version were scored by the same protocol."""
    s = shipped(version)
    assert version in suites.PINNED, f"pin {version}: {s.digest}"
    assert s.digest == suites.PINNED[version], (
        f"suites/{version}.yaml changed (digest {s.digest}, pinned "
        f"{suites.PINNED[version]}): give the change a new version instead"
    )
    assert s.shipped and s.version == version


def test_every_pinned_version_is_shipped() -> None:
    assert sorted(suites.PINNED) == suites.shipped_versions() == ["quick-v1", "standard-v1"]


def _protocol(study) -> dict:
    keep = ("vehicle", "sim", "trackers", "speed_controller", "study", "job_timeout_s")
    return {k: v for k, v in study.resolved.items() if k in keep}


@pytest.mark.parametrize(
    ("version", "study"), [("standard-v1", "compare_bmw320i"), ("quick-v1", "compare_quick")]
)
def test_a_suite_is_the_comparison_study_it_says_it_is(version: str, study: str) -> None:
    """standard-v1 is the protocol of the full comparison on CommonRoad's vehicle 2, quick-v1
    make run's brief one (every setting but the name, the description and the claims)."""
    ours = _protocol(shipped(version).study)
    theirs = _protocol(load_study(ROOT / "campaigns" / f"{study}.yaml"))
    assert ours == theirs


def test_names_resolve_to_the_newest_version_and_files_to_their_digest(tmp_path) -> None:
    assert suites.load_suite("standard").version == "standard-v1"
    assert suites.load_suite("quick").version == "quick-v1"
    f = ROOT / "examples" / "starter" / "tiny_suite.yaml"
    s = suites.load_suite(f)
    assert s.version == f"tiny_suite-{s.digest[:8]}" and not s.shipped
    copy = tmp_path / "tiny_suite.yaml"
    copy.write_text(f.read_text().replace("budget: 10", "budget: 15"))
    assert suites.load_suite(copy).digest != s.digest  # any change: another suite


def test_a_budget_is_a_derived_suite_for_every_tracker() -> None:
    s = suites.load_suite("quick", budget=20)
    assert s.version == "quick-v1+budget20" and not s.shipped
    assert s.study.tuning.budget == 20 and s.digest != suites.PINNED["quick-v1"]
    with pytest.raises(ConfigError, match="--budget: must be a whole number of generations"):
        suites.load_suite("quick", budget=12)


def test_unknown_suites_are_named_with_the_known_ones(tmp_path) -> None:
    with pytest.raises(ConfigError, match=r"unknown suite 'standrad' \(did you mean 'standard'"):
        suites.load_suite("standrad")
    with pytest.raises(ConfigError, match="suite file not found"):
        suites.load_suite(tmp_path / "none.yaml")


def test_the_cache_folder_changes_with_the_code(monkeypatch, tmp_path) -> None:
    """A cached result is never stale: another code digest is another folder."""
    s = shipped("quick-v1")
    a = suites.cache_folder(s, tmp_path)
    monkeypatch.setattr(store, "code_digest", lambda root=None: "0123456789ab")
    b = suites.cache_folder(s, tmp_path)
    assert a != b and b.name == f"{s.digest[:12]}-{s.jobs_digest[:8]}-0123456789ab"
    assert a.parent == b.parent == tmp_path / "quick-v1"


def test_a_course_file_edited_under_its_name_is_another_cache_folder(tmp_path) -> None:
    """The suite file names a course file; its content changes, its name does not: the
    suite digest stays, the jobs digest (the runs' ids) and so the cache folder change."""
    tiny = (ROOT / "examples" / "starter" / "tiny_suite.yaml").read_text()
    course = tmp_path / "my_arc.yaml"
    course.write_text("kind: circle\nname: my_arc\nradius: 18\nlaps: 0.15\n")
    f = tmp_path / "suite.yaml"
    f.write_text(
        tiny.replace("{kind: circle, name: arc_18m, radius: 18, laps: 0.6}", "my_arc.yaml")
    )
    a = suites.load_suite(f)
    course.write_text("kind: circle\nname: my_arc\nradius: 60\nlaps: 0.15\n")
    b = suites.load_suite(f)
    assert a.digest == b.digest and a.jobs_digest != b.jobs_digest
    assert suites.cache_folder(a, tmp_path) != suites.cache_folder(b, tmp_path)
